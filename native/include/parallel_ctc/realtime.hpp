// parallel_ctc's real-time C++ API: the controllers of the paper, eqs. (20), (24), (27) and
// (27) + (I - G) eta, with their platform estimator, in your own control loop, with no Python.
//
//   // once, in Python:   parallel-ctc export fivebar --native fivebar.pctc
//   std::string err;
//   auto robot = parallel_ctc::Robot::load("fivebar.pctc", &err);          // nullptr + err on failure
//   auto ctl = parallel_ctc::Controller::create(robot, "overconstraint_free", &err);
//   // every period (1 kHz): read the encoders, step, saturate, write the torques
//   parallel_ctc::Status s = ctl->step(t, q_a, qd_a, tau);                  // never throws, never allocates
//   if (s != parallel_ctc::Status::ok) { /* tau holds the safe output (zero torque by default) */ }
//
// This header includes only the C++17 standard library; link parallel_ctc::parallel_ctc
// (find_package(parallel_ctc) with CMAKE_PREFIX_PATH=$(parallel-ctc native-prefix)).
// The numbers are those of the package's Python kernels (the same algorithms, ported one to one:
// docs/native-backend.md, "The C++ API"). Units: SI, per actuator type (rad, rad/s, N m for
// revolute actuators; m, m/s, N for prismatic ones); time in s.
//
// Real-time rules: construction (load, create, reset) allocates and may take milliseconds; step(),
// estimate(), saturate() and the accessors allocate nothing and throw nothing (checked by a test
// with a counting allocator: 10,000 steps of each law on each built-in robot). Each object is for
// one thread at a time. The kernels' small matrices live on the stack: a thread running them needs
// under 0.5 MB of it (measured on the built-in robots, plant included); give it 2 MB (Linux: 8 MB default).
#pragma once

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

namespace parallel_ctc {

//: the version of the robot file this library reads (written by `parallel-ctc export --native`)
constexpr int ROBOT_FILE_VERSION = 1;

//: what a step, an estimate or a plant period returned. Every code but ok leaves the documented safe
//: output in the torque argument (see Controller::step) and the internal state as it was before the call
//: for the input checks (10-29); the estimator and controller codes (30-49) are those of the Python
//: kernels (parallel_ctc.hotpath.codes) and of the errors parallel_ctc raises for them.
enum class Status : int {
  ok = 0,
  // the arguments, checked before anything is computed (the state is untouched)
  bad_size_q_a = 10,       // q_a does not have n() values
  bad_size_qd_a = 11,      // qd_a does not have n() values
  bad_size_tau = 12,       // the torque output does not have n() values (nothing written)
  bad_size_q = 13,         // a configuration does not have nq() values
  nonfinite_t = 20,        // t is NaN or infinite
  nonfinite_q_a = 21,      // q_a holds a NaN or an infinity
  nonfinite_qd_a = 22,     // qd_a holds a NaN or an infinity
  nonfinite_tau = 23,      // the torques given to the plant hold a NaN or an infinity
  nonfinite_q = 24,        // a configuration holds a NaN or an infinity
  time_backwards = 25,     // t is earlier than the previous step's t (reset() to start again)
  // the estimator (the actuated positions fit no closed configuration, or a Type-1 singularity)
  estimator_inconsistent = 30,
  estimator_type1 = 31,
  // the controller's stops (control.py: the singularities where a law is undefined)
  stop_coordinates = 40,       // a coordinate singularity of the platform parametrisation
  stop_near_coordinates = 41,  // close to one, inside the switching band
  stop_type1 = 42,             // a Type-1 (serial) singularity
  model_singular = 43,         // the general model (17) is undefined (CTC at a Type-2 singularity)
  nonfinite_torque = 44,       // the law gave a NaN or an infinity
  // the simulated plant
  plant_nonfinite_state = 50,
  // a C++ exception inside the kernels (not expected: report it); the safe output is written
  internal_error = 60,
};

//: "ok", "bad_size_q_a", ...: the enumerator's name (a static string)
const char* status_name(Status s) noexcept;
//: one line saying what happened and what to do (a static string)
const char* status_message(Status s) noexcept;

//: the controllers' settings (eq. 19's PD gains; the switching of (24)/(27)), read from the robot file
struct ControllerSettings {
  std::vector<double> kp, kv;  // (n,) 1/s^2 and 1/s: u = qdd_d - kv (qd_a - qd_d) - kp (q_a - q_d)
  double eps = 0.0, alpha = 0.0;  // sigma goes from 1 to 0 as |delta| goes from eps to alpha eps
  std::vector<double> eta;     // (n,) N m or N: the overconstraint of (27) + (I - G) eta
  bool platform_wrench = false;  // laws (24)/(27): + J^{T+}_g w_p (eq. 13); false: the paper's (21)
  std::vector<double> torque_limit;  // (n,) N m or N, for saturate(); empty: no limit
};

//: the platform estimator's settings (FGM from the tracked pose, attenuation, dead reckoning)
struct EstimatorSettings {
  double accept_residual = 1e-3;  // largest closure residual (m) of a least-squares estimate
  double tol = 1e-9;              // Newton tolerance of the FGM (m)
  double bias_time = 5e-3;        // time constant (s) of the velocity bias inside the band
  double band_scale = 3.0;        // the tracking band is band_scale eps
};

//: a reference trajectory sampled on a time grid (the controller interpolates linearly and holds
//: the last sample); row-major (N, n) arrays of the actuated coordinates and platform velocities
struct Reference {
  std::vector<double> time;                // (N,) s, strictly increasing
  std::vector<double> q_a, qd_a, qdd_a;    // (N * n) rad or m, and their rates
  std::vector<double> xd, xdd;             // (N * n) platform velocities and accelerations (m or rad)
  double period = 0.0;  // > 0: the reference repeats, at t mod period (a cyclic run); 0: held at its end
};

//: the experiment the file carries (the paper's, or the robot's reference crossing; has_experiment())
struct Experiment {
  std::string name;                 // "paper" (the five-bar) or the reference crossing's title
  double control_period = 1e-3;     // s
  double duration = 0.0;            // s: the reference's last time
  std::vector<double> q0;           // (nq,) the start configuration (at rest)
  std::vector<double> x_desired;    // (N * n) the desired platform coordinates on the reference grid
  std::vector<int> desired_modes;   // the planned assembly-mode sequence (signs of the planned delta)
  std::vector<double> target_t;     // (K,) s: the rest waypoints' times
  std::vector<double> target_x;     // (K * n) their platform coordinates
  double tolerance = 2e-3, angle_tolerance = 2e-3;  // m and rad: "reached" (SimulationResult.summary)
};

struct RobotData;       // the loaded file (private)
struct ControllerData;  // (private)
struct EstimatorData;   // (private)
struct PlantData;       // (private)

//: a robot loaded from a file written by `parallel-ctc export ROBOT --native FILE` (read-only; share it)
class Robot {
 public:
  //: the robot of ``path``, or nullptr with the reason (one line) in *error: a missing or damaged
  //: file, another format version, a file written for another Pinocchio
  static std::shared_ptr<const Robot> load(const std::string& path, std::string* error = nullptr) noexcept;
  const std::string& name() const noexcept;
  int n() const noexcept;   // actuated coordinates (= platform coordinates)
  int nq() const noexcept;  // configuration size of the tree
  int nv() const noexcept;
  const std::vector<std::string>& actuated_joints() const noexcept;  // (n,) names, in robot order
  const std::vector<bool>& actuated_is_prismatic() const noexcept;   // (n,) true: m, m/s, N
  const std::vector<bool>& platform_is_rotation() const noexcept;    // (n,) true: rad
  const std::vector<double>& q_ref() const noexcept;                 // (nq,) the reference configuration
  //: the file's settings (the experiment's) for the law ``law`` (platform_wrench differs by law)
  ControllerSettings controller_settings(const std::string& law) const;
  const EstimatorSettings& estimator_settings() const noexcept;
  bool has_experiment() const noexcept;
  const Experiment& experiment() const noexcept;  // empty when !has_experiment()
  const Reference& reference() const noexcept;    // the experiment's reference (empty without one)
  //: the law's name as the file and parallel_ctc call it: "ctc" (20), "multi_model" (24),
  //: "overconstraint_free" (27), "overconstraint_eta" ((27) + (I - G) eta)
  static const std::vector<std::string>& laws() noexcept;
  ~Robot();
  Robot(const Robot&) = delete;
  Robot& operator=(const Robot&) = delete;
  std::shared_ptr<RobotData> data_;  // (private)

 private:
  Robot() = default;
};

//: what the controller writes into the torque argument when a step fails
enum class SafeOutput {
  zero,  // zero torque on every actuator (the default: the motors go limp)
  hold,  // the last torque of a successful step (zero before the first one)
};

//: the estimate of one period (estimator.estimate or the controller's step)
struct Estimate {
  double delta = 0.0;          // the proximity to the Type-2 singularity, in [-1, 1] (eq. 7)
  int assembly_mode = 0;       // sign of delta (the tracked one inside the band), 0 at delta = 0
  double residual = 0.0;       // closure residual of the estimated configuration (m), 0 when exact
  double observed = 1.0;       // 1: the encoders observe the platform; < 1 inside the band (attenuation)
  const double* q = nullptr;   // (nq,) the estimated configuration (valid until the next call)
  const double* v = nullptr;   // (nv,) its velocity
};

//: the estimator alone (a streaming estimator for logged or live encoder readings)
class Estimator {
 public:
  //: nullptr with the reason in *error for bad settings; settings default to the file's
  static std::unique_ptr<Estimator> create(std::shared_ptr<const Robot> robot, std::string* error = nullptr,
                                           const EstimatorSettings* settings = nullptr,
                                           bool attenuate = true) noexcept;
  //: start from the configuration q0 (nq,) at rest; the file's experiment start (or q_ref) when null
  Status reset(const double* q0 = nullptr, std::size_t q0_size = 0) noexcept;
  //: one estimate from the encoders at t (s); xd_des (n,) the expected platform velocity used inside
  //: the band (the plan's, when there is one; null: the last prediction's velocity is held, as
  //: parallel_ctc.StreamingEstimator does). On a failure *out keeps the previous estimate.
  Status estimate(double t, const double* q_a, std::size_t q_a_size, const double* qd_a, std::size_t qd_a_size,
                  Estimate* out, const double* xd_des = nullptr) noexcept;
  template <class A, class B>
  Status estimate(double t, const A& q_a, const B& qd_a, Estimate* out) noexcept {
    return estimate(t, q_a.data(), q_a.size(), qd_a.data(), qd_a.size(), out);
  }
  ~Estimator();
  Estimator(const Estimator&) = delete;
  Estimator& operator=(const Estimator&) = delete;
  std::unique_ptr<EstimatorData> data_;  // (private)

 private:
  Estimator() = default;
};

//: a controller of one law with its estimator (the step of parallel_ctc's Controller.step)
class Controller {
 public:
  //: law: one of Robot::laws(); settings default to the file's; reference to the file's experiment.
  //: nullptr with the reason in *error (an unknown law, wrongly sized settings or reference).
  static std::unique_ptr<Controller> create(std::shared_ptr<const Robot> robot, const std::string& law,
                                            std::string* error = nullptr, const ControllerSettings* settings = nullptr,
                                            const Reference* reference = nullptr,
                                            const EstimatorSettings* estimator = nullptr) noexcept;
  //: the estimator at q0 (nq,) at rest (the experiment's start, or q_ref, when null); forgets the last t
  Status reset(const double* q0 = nullptr, std::size_t q0_size = 0) noexcept;
  //: one control period at t (s): the estimate from the encoders q_a, qd_a (n,), then the law's
  //: torques into tau (n,). On any status but ok, tau holds the safe output (SafeOutput::zero unless
  //: set otherwise; nothing is written when tau itself is wrongly sized: bad_size_tau).
  Status step(double t, const double* q_a, std::size_t q_a_size, const double* qd_a, std::size_t qd_a_size,
              double* tau, std::size_t tau_size) noexcept;
  //: the same with any contiguous containers (std::vector, std::array, Eigen vectors: data(), size())
  template <class A, class B, class C>
  Status step(double t, const A& q_a, const B& qd_a, C& tau) noexcept {
    return step(t, q_a.data(), q_a.size(), qd_a.data(), qd_a.size(), tau.data(), tau.size());
  }
  //: tau_out = tau clipped to +-torque_limit (n,) (a copy when no limit); true when any was clipped
  bool saturate(const double* tau, double* tau_out) const noexcept;
  void set_safe_output(SafeOutput s) noexcept;
  SafeOutput safe_output() const noexcept;
  int n() const noexcept;
  const std::string& law() const noexcept;
  double sigma() const noexcept;       // the switching value of the last step (0: general model)
  const Estimate& estimate() const noexcept;  // the last step's estimate
  const double* q_a_desired() const noexcept;   // (n,) the reference at the last step's t
  const double* qd_a_desired() const noexcept;  // (n,)
  Status last_status() const noexcept;
  ~Controller();
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;
  std::unique_ptr<ControllerData> data_;  // (private)

 private:
  Controller() = default;
};

//: the file's simulated true robot (the experiment's plant: model errors, friction, rigid or elastic
//: closures; parallel_ctc.simulation.Plant): for examples, tests and hardware-in-the-loop rehearsals
class Plant {
 public:
  static std::unique_ptr<Plant> create(std::shared_ptr<const Robot> robot, std::string* error = nullptr) noexcept;
  //: at q0 (nq,) at rest (the experiment's start, or q_ref, when null)
  Status reset(const double* q0 = nullptr, std::size_t q0_size = 0) noexcept;
  //: one control period with the torques tau (n,) held (the file's control period)
  Status period(const double* tau, std::size_t tau_size) noexcept;
  //: the exact encoder readings: q_a, qd_a (n,) each
  void measure(double* q_a, double* qd_a) const noexcept;
  double t() const noexcept;
  const double* q() const noexcept;  // (nq,)
  //: the true proximity delta of the current configuration (eq. 7; the plant keeps its closures)
  double delta() noexcept;
  //: the platform coordinates x (n,) of the current configuration (m, rad: roll-pitch-yaw for a free flyer)
  void platform(double* x) const noexcept;
  ~Plant();
  Plant(const Plant&) = delete;
  Plant& operator=(const Plant&) = delete;
  std::unique_ptr<PlantData> data_;  // (private)

 private:
  Plant() = default;
};

}  // namespace parallel_ctc
