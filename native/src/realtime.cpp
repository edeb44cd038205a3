// The real-time C++ API (include/parallel_ctc/realtime.hpp) over the kernels: the robot file
// loaded once, the controller, estimator and plant objects made with every buffer they use, and
// the loop's calls (step, estimate, period) that only check their arguments, copy them into those
// buffers and call the kernels: no allocation, no exception, a status code.
#include "parallel_ctc/realtime.hpp"

#include <pinocchio/math/rpy.hpp>

#include <cmath>
#include <exception>

#include "realtime_data.hpp"
#include "robot.hpp"

namespace parallel_ctc {

namespace {

using pctc::Vec;
using pctc::IVec;

struct StatusText {
  Status s;
  const char* name;
  const char* message;
};

const StatusText STATUS_TEXT[] = {
    {Status::ok, "ok", "ok"},
    {Status::bad_size_q_a, "bad_size_q_a", "q_a does not have n() values: pass one position per actuated joint"},
    {Status::bad_size_qd_a, "bad_size_qd_a", "qd_a does not have n() values: pass one rate per actuated joint"},
    {Status::bad_size_tau, "bad_size_tau", "the torque output does not have n() values (nothing was written)"},
    {Status::bad_size_q, "bad_size_q", "the configuration does not have nq() values"},
    {Status::nonfinite_t, "nonfinite_t", "t is NaN or infinite: pass the loop time in s"},
    {Status::nonfinite_q_a, "nonfinite_q_a", "q_a holds a NaN or an infinity: check the encoder reading"},
    {Status::nonfinite_qd_a, "nonfinite_qd_a", "qd_a holds a NaN or an infinity: check the velocity estimate"},
    {Status::nonfinite_tau, "nonfinite_tau", "the torques hold a NaN or an infinity"},
    {Status::nonfinite_q, "nonfinite_q", "the configuration holds a NaN or an infinity"},
    {Status::time_backwards, "time_backwards", "t is earlier than the previous call's t: reset() to start again"},
    {Status::estimator_inconsistent, "estimator_inconsistent",
     "the actuated positions fit no closed configuration (encoder fault or wrong robot file): stop the robot"},
    {Status::estimator_type1, "estimator_type1", "the estimate is at a Type-1 singularity: stop the robot"},
    {Status::stop_coordinates, "stop_coordinates", "a coordinate singularity of the platform parametrisation"},
    {Status::stop_near_coordinates, "stop_near_coordinates",
     "close to a coordinate singularity inside the switching band"},
    {Status::stop_type1, "stop_type1", "a Type-1 (serial) singularity: the law is undefined"},
    {Status::model_singular, "model_singular",
     "the general model (17) is undefined here (CTC at a Type-2 singularity): use a multi-model law"},
    {Status::nonfinite_torque, "nonfinite_torque", "the law gave a NaN or an infinite torque"},
    {Status::plant_nonfinite_state, "plant_nonfinite_state", "the simulated plant's state is not finite"},
    {Status::internal_error, "internal_error", "a C++ exception inside the kernels (please report it)"},
};

const StatusText* text_of(Status s) {
  for (const auto& t : STATUS_TEXT)
    if (t.s == s) return &t;
  return nullptr;
}

// the kernels' codes (hotpath/codes.py) as statuses
Status of_code(int code) {
  switch (code) {
    case pctc::OK: return Status::ok;
    case 1: return Status::estimator_inconsistent;
    case pctc::EST_TYPE1: return Status::estimator_type1;
    case pctc::STOP_COORDINATES: return Status::stop_coordinates;
    case pctc::STOP_NEAR_COORDINATES: return Status::stop_near_coordinates;
    case pctc::STOP_TYPE1: return Status::stop_type1;
    case pctc::MODEL_SINGULAR: return Status::model_singular;
    case pctc::NONFINITE_TORQUE: return Status::nonfinite_torque;
    default: return Status::internal_error;
  }
}

bool finite(const double* x, std::size_t n) {
  for (std::size_t i = 0; i < n; ++i)
    if (!std::isfinite(x[i])) return false;
  return true;
}

// the checks shared by step and estimate; Status::ok when q_a, qd_a and t may be used
Status check_inputs(int n, double t, std::optional<double> t_last, const double* q_a, std::size_t nqa,
                    const double* qd_a, std::size_t nqda) {
  if (q_a == nullptr || nqa != std::size_t(n)) return Status::bad_size_q_a;
  if (qd_a == nullptr || nqda != std::size_t(n)) return Status::bad_size_qd_a;
  if (!std::isfinite(t)) return Status::nonfinite_t;
  if (!finite(q_a, nqa)) return Status::nonfinite_q_a;
  if (!finite(qd_a, nqda)) return Status::nonfinite_qd_a;
  if (t_last && t < *t_last) return Status::time_backwards;
  return Status::ok;
}

void set_error(std::string* error, const std::string& what) {
  if (error) *error = what;
}

int law_index(const std::string& law) {
  const auto& names = Robot::laws();
  for (size_t k = 0; k < names.size(); ++k)
    if (names[k] == law) return int(k);
  return -1;
}

std::string law_list() {
  std::string out;
  for (const auto& l : Robot::laws()) out += (out.empty() ? "" : ", ") + l;
  return out;
}

}  // namespace

const char* status_name(Status s) noexcept {
  const StatusText* t = text_of(s);
  return t ? t->name : "unknown_status";
}

const char* status_message(Status s) noexcept {
  const StatusText* t = text_of(s);
  return t ? t->message : "an unknown status code";
}

// ------------------------------------------------------------------ the robot (realtime_data.hpp, robot_file.cpp)
std::shared_ptr<const Robot> Robot::load(const std::string& path, std::string* error) noexcept {
  try {
    auto r = std::shared_ptr<Robot>(new Robot());
    r->data_ = read_robot(path);
    return r;
  } catch (const std::exception& e) {
    set_error(error, e.what());
  } catch (...) {
    set_error(error, "robot file '" + path + "': cannot be read (an unknown error)");
  }
  return nullptr;
}

Robot::~Robot() = default;
const std::string& Robot::name() const noexcept { return data_->name; }
int Robot::n() const noexcept { return data_->n; }
int Robot::nq() const noexcept { return data_->nq; }
int Robot::nv() const noexcept { return data_->nv; }
const std::vector<std::string>& Robot::actuated_joints() const noexcept { return data_->joints; }
const std::vector<bool>& Robot::actuated_is_prismatic() const noexcept { return data_->prismatic; }
const std::vector<bool>& Robot::platform_is_rotation() const noexcept { return data_->rotation; }
const std::vector<double>& Robot::q_ref() const noexcept { return data_->q_ref; }
const EstimatorSettings& Robot::estimator_settings() const noexcept { return data_->estimator; }
bool Robot::has_experiment() const noexcept { return data_->has_experiment; }
const Experiment& Robot::experiment() const noexcept { return data_->experiment; }
const Reference& Robot::reference() const noexcept { return data_->reference; }

ControllerSettings Robot::controller_settings(const std::string& law) const {
  ControllerSettings c = data_->control;
  const int k = law_index(law);
  c.platform_wrench = k >= 0 && data_->keep_platform[size_t(k)] != 0;
  return c;
}

const std::vector<std::string>& Robot::laws() noexcept {
  static const std::vector<std::string> names{"ctc", "multi_model", "overconstraint_free", "overconstraint_eta"};
  return names;
}

// ------------------------------------------------------------------ shared by the three objects
namespace {

// q0 (nq,) checked, or the experiment's start
Status start_of(const RobotData& R, const double* q0, std::size_t nq0, Vec& out) {
  if (q0 == nullptr) {
    const auto& s = R.experiment.q0.empty() ? R.q_ref : R.experiment.q0;
    out = Eigen::Map<const Vec>(s.data(), Eigen::Index(s.size()));
    return Status::ok;
  }
  if (nq0 != std::size_t(R.nq)) return Status::bad_size_q;
  if (!finite(q0, nq0)) return Status::nonfinite_q;
  out = Eigen::Map<const Vec>(q0, Eigen::Index(nq0));
  return Status::ok;
}

std::string check_settings(const RobotData& R, const EstimatorSettings& e) {
  if (!(e.accept_residual > 0 && e.tol > 0 && e.bias_time > 0 && e.band_scale >= 1))
    return "estimator settings: need accept_residual > 0 (m), tol > 0 (m), bias_time > 0 (s), band_scale >= 1";
  (void)R;
  return "";
}

std::string check_settings(const RobotData& R, const ControllerSettings& c) {
  const size_t n = size_t(R.n);
  if (c.kp.size() != n || c.kv.size() != n || c.eta.size() != n)
    return "controller settings: kp, kv and eta need " + std::to_string(n) + " values each";
  if (!(c.eps > 0 && c.alpha > 1)) return "controller settings: need eps > 0 and alpha > 1";
  if (!c.torque_limit.empty() && c.torque_limit.size() != n)
    return "controller settings: torque_limit needs " + std::to_string(n) + " values (or none)";
  for (double x : c.torque_limit)
    if (!(x > 0)) return "controller settings: every torque limit must be > 0 (N m or N)";
  if (!finite(c.kp.data(), n) || !finite(c.kv.data(), n) || !finite(c.eta.data(), n))
    return "controller settings: kp, kv and eta must be finite";
  return "";
}

std::string check_reference(const RobotData& R, const Reference& r) {
  const size_t N = r.time.size(), n = size_t(R.n);
  if (N < 2) return "reference: at least two time samples are needed";
  for (const auto* a : {&r.q_a, &r.qd_a, &r.qdd_a, &r.xd, &r.xdd})
    if (a->size() != N * n) return "reference: q_a, qd_a, qdd_a, xd and xdd need N * n values each (row-major)";
  for (size_t k = 1; k < N; ++k)
    if (!(r.time[k] > r.time[k - 1])) return "reference: time must be strictly increasing";
  for (const auto* a : {&r.time, &r.q_a, &r.qd_a, &r.qdd_a, &r.xd, &r.xdd})
    if (!finite(a->data(), a->size())) return "reference: every value must be finite";
  if (!(r.period >= 0) || (r.period > 0 && r.period < r.time.back())) return "reference: period must be 0 or >= the last time";
  return "";
}

void fill_estimate(const pctc::Estimator& e, Estimate& out) {
  out.delta = e.delta;
  out.assembly_mode = e.assembly_mode;
  out.residual = e.residual;
  out.observed = e.observed;
  out.q = e.q.data();
  out.v = e.v.data();
}

}  // namespace

// ------------------------------------------------------------------ estimator
struct EstimatorData {
  std::shared_ptr<const Robot> owner;
  std::shared_ptr<pctc::Estimator> est;
  Vec qa, qda, xd, q0;
  Estimate last;
};

std::unique_ptr<Estimator> Estimator::create(std::shared_ptr<const Robot> robot, std::string* error,
                                             const EstimatorSettings* settings, bool attenuate) noexcept {
  try {
    if (!robot) {
      set_error(error, "Estimator::create: no robot (Robot::load failed?)");
      return nullptr;
    }
    const RobotData& R = *robot->data_;
    const EstimatorSettings es = settings ? *settings : R.estimator;
    const std::string bad = check_settings(R, es);
    if (!bad.empty()) {
      set_error(error, bad);
      return nullptr;
    }
    auto out = std::unique_ptr<Estimator>(new Estimator());
    auto D = std::make_unique<EstimatorData>();
    D->owner = robot;
    auto ws = std::make_shared<pctc::Workspace>(R.robot);
    D->est = std::make_shared<pctc::Estimator>(
        ws, pctc::EstimatorParams{R.control.eps, R.control.alpha, attenuate, es.accept_residual, es.tol, es.bias_time,
                                  es.band_scale});
    D->qa = Vec::Zero(R.n), D->qda = Vec::Zero(R.n), D->xd = Vec::Zero(R.n), D->q0 = Vec::Zero(R.nq);
    out->data_ = std::move(D);
    out->reset();
    return out;
  } catch (const std::exception& e) {
    set_error(error, std::string("Estimator::create: ") + e.what());
  }
  return nullptr;
}

Estimator::~Estimator() = default;

Status Estimator::reset(const double* q0, std::size_t nq0) noexcept {
  EstimatorData& D = *data_;
  const Status s = start_of(*D.owner->data_, q0, nq0, D.q0);
  if (s != Status::ok) return s;
  D.est->reset(D.q0, std::nullopt);
  fill_estimate(*D.est, D.last);
  return Status::ok;
}

Status Estimator::estimate(double t, const double* q_a, std::size_t nqa, const double* qd_a, std::size_t nqda,
                           Estimate* out, const double* xd_des) noexcept {
  EstimatorData& D = *data_;
  const int n = int(D.qa.size());
  Status s = check_inputs(n, t, D.est->t_last, q_a, nqa, qd_a, nqda);
  if (s == Status::ok && xd_des && !finite(xd_des, std::size_t(n))) s = Status::nonfinite_qd_a;
  if (s != Status::ok) {
    if (out) *out = D.last;
    return s;
  }
  try {
    // without a plan velocity the last prediction's is held, less the bias the kernel adds to it,
    // so that inside the band the pose coasts along t_s (parallel_ctc.streaming does the same)
    const pctc::IVec& ix = D.owner->data_->robot->spec.idx_x;
    for (int i = 0; i < n; ++i) {
      D.qa[i] = q_a[i];
      D.qda[i] = qd_a[i];
      D.xd[i] = xd_des ? xd_des[i] : D.est->v_track[ix[i]] - D.est->bias[i];
    }
    s = of_code(std::get<0>(D.est->estimate(D.qa, D.qda, D.xd, t)));
  } catch (...) {
    s = Status::internal_error;
  }
  if (s == Status::ok) fill_estimate(*D.est, D.last);
  if (out) *out = D.last;
  return s;
}

// ------------------------------------------------------------------ controller
struct ControllerData {
  std::shared_ptr<const Robot> owner;
  std::string law;
  std::shared_ptr<pctc::Controller> ctl;
  Vec qa, qda, q0, last_tau, limit;
  SafeOutput safe = SafeOutput::zero;
  Status last = Status::ok;
  Estimate estimate;
  int n = 0;

  void write_safe(double* tau) const {
    for (int i = 0; i < n; ++i) tau[i] = safe == SafeOutput::hold ? last_tau[i] : 0.0;
  }
};

std::unique_ptr<Controller> Controller::create(std::shared_ptr<const Robot> robot, const std::string& law,
                                               std::string* error, const ControllerSettings* settings,
                                               const Reference* reference, const EstimatorSettings* estimator) noexcept {
  try {
    if (!robot) {
      set_error(error, "Controller::create: no robot (Robot::load failed?)");
      return nullptr;
    }
    const RobotData& R = *robot->data_;
    const int k = law_index(law);
    if (k < 0) {
      set_error(error, "Controller::create: unknown law '" + law + "'; valid: " + law_list());
      return nullptr;
    }
    const ControllerSettings cs = settings ? *settings : robot->controller_settings(law);
    const EstimatorSettings es = estimator ? *estimator : R.estimator;
    const Reference& ref = reference ? *reference : R.reference;
    std::string bad = check_settings(R, cs);
    if (bad.empty()) bad = check_settings(R, es);
    if (bad.empty()) bad = check_reference(R, ref);
    if (!bad.empty()) {
      set_error(error, "Controller::create: " + bad);
      return nullptr;
    }
    const int n = R.n;
    const Eigen::Index N = Eigen::Index(ref.time.size());
    auto ws = std::make_shared<pctc::Workspace>(R.robot);
    auto est = std::make_shared<pctc::Estimator>(
        ws, pctc::EstimatorParams{cs.eps, cs.alpha, k >= 1, es.accept_residual, es.tol, es.bias_time, es.band_scale});
    using RM = Eigen::Map<const pctc::Mat>;
    using VM = Eigen::Map<const Vec>;
    auto D = std::make_unique<ControllerData>();
    D->owner = robot;
    D->law = law;
    D->n = n;
    D->ctl = std::make_shared<pctc::Controller>(
        est, k, VM(cs.kp.data(), n), VM(cs.kv.data(), n), cs.eps, cs.alpha, VM(cs.eta.data(), n),
        VM(ref.time.data(), N), RM(ref.q_a.data(), N, n), RM(ref.qd_a.data(), N, n), RM(ref.qdd_a.data(), N, n),
        RM(ref.xd.data(), N, n), RM(ref.xdd.data(), N, n));
    D->ctl->keep_platform = cs.platform_wrench && D->ctl->uses_simplified;
    D->ctl->ref_period = ref.period;
    D->qa = Vec::Zero(n), D->qda = Vec::Zero(n), D->q0 = Vec::Zero(R.nq), D->last_tau = Vec::Zero(n);
    D->limit = cs.torque_limit.empty() ? Vec() : Vec(VM(cs.torque_limit.data(), n));
    auto out = std::unique_ptr<Controller>(new Controller());
    out->data_ = std::move(D);
    out->reset();
    return out;
  } catch (const std::exception& e) {
    set_error(error, std::string("Controller::create: ") + e.what());
  }
  return nullptr;
}

Controller::~Controller() = default;

Status Controller::reset(const double* q0, std::size_t nq0) noexcept {
  ControllerData& D = *data_;
  const Status s = start_of(*D.owner->data_, q0, nq0, D.q0);
  if (s != Status::ok) return s;
  D.ctl->reset(D.q0, std::nullopt);
  D.last_tau.setZero();
  D.last = Status::ok;
  fill_estimate(*D.ctl->estimator, D.estimate);
  return Status::ok;
}

Status Controller::step(double t, const double* q_a, std::size_t nqa, const double* qd_a, std::size_t nqda,
                        double* tau, std::size_t ntau) noexcept {
  ControllerData& D = *data_;
  const int n = D.n;
  if (tau == nullptr || ntau != std::size_t(n)) return D.last = Status::bad_size_tau;
  Status s = check_inputs(n, t, D.ctl->estimator->t_last, q_a, nqa, qd_a, nqda);
  if (s == Status::ok) {
    try {
      for (int i = 0; i < n; ++i) {
        D.qa[i] = q_a[i];
        D.qda[i] = qd_a[i];
      }
      s = of_code(D.ctl->step(t, D.qa, D.qda));
    } catch (...) {
      s = Status::internal_error;
    }
  }
  if (s == Status::ok) {
    for (int i = 0; i < n; ++i) tau[i] = D.last_tau[i] = D.ctl->tau[i];
    fill_estimate(*D.ctl->estimator, D.estimate);
  } else {
    D.write_safe(tau);
  }
  return D.last = s;
}

bool Controller::saturate(const double* tau, double* tau_out) const noexcept {
  const ControllerData& D = *data_;
  bool sat = false;
  for (int i = 0; i < D.n; ++i) {
    const double x = tau[i];
    if (D.limit.size() == D.n) {
      const double hi = D.limit[i], lo = -hi;
      tau_out[i] = x < lo ? lo : (x > hi ? hi : x);
      sat = sat || std::abs(x) > hi;
    } else {
      tau_out[i] = x;
    }
  }
  return sat;
}

void Controller::set_safe_output(SafeOutput s) noexcept { data_->safe = s; }
SafeOutput Controller::safe_output() const noexcept { return data_->safe; }
int Controller::n() const noexcept { return data_->n; }
const std::string& Controller::law() const noexcept { return data_->law; }
double Controller::sigma() const noexcept { return data_->ctl->sigma; }
const Estimate& Controller::estimate() const noexcept { return data_->estimate; }
const double* Controller::q_a_desired() const noexcept { return data_->ctl->q_d.data(); }
const double* Controller::qd_a_desired() const noexcept { return data_->ctl->qd_d.data(); }
Status Controller::last_status() const noexcept { return data_->last; }

// ------------------------------------------------------------------ plant
struct PlantData {
  std::shared_ptr<const Robot> owner;
  std::shared_ptr<pctc::Plant> plant;
  std::shared_ptr<pctc::Workspace> ws;  // the true delta of the plant's configuration
  Vec tau, q0;
  int n = 0;
};

std::unique_ptr<Plant> Plant::create(std::shared_ptr<const Robot> robot, std::string* error) noexcept {
  try {
    if (!robot) {
      set_error(error, "Plant::create: no robot (Robot::load failed?)");
      return nullptr;
    }
    const RobotData& R = *robot->data_;
    auto D = std::make_unique<PlantData>();
    D->owner = robot;
    D->n = R.n;
    D->plant = std::make_shared<pctc::Plant>(R.robot, R.plant_model, R.constraints, R.plant);
    D->ws = std::make_shared<pctc::Workspace>(R.robot);
    D->tau = Vec::Zero(R.n), D->q0 = Vec::Zero(R.nq);
    auto out = std::unique_ptr<Plant>(new Plant());
    out->data_ = std::move(D);
    out->reset();
    return out;
  } catch (const std::exception& e) {
    set_error(error, std::string("Plant::create: ") + e.what());
  }
  return nullptr;
}

Plant::~Plant() = default;

Status Plant::reset(const double* q0, std::size_t nq0) noexcept {
  PlantData& D = *data_;
  const Status s = start_of(*D.owner->data_, q0, nq0, D.q0);
  if (s != Status::ok) return s;
  try {
    D.plant->reset(D.q0, std::nullopt);
  } catch (...) {
    return Status::internal_error;
  }
  return Status::ok;
}

Status Plant::period(const double* tau, std::size_t ntau) noexcept {
  PlantData& D = *data_;
  if (tau == nullptr || ntau != std::size_t(D.n)) return Status::bad_size_tau;
  if (!finite(tau, ntau)) return Status::nonfinite_tau;
  for (int i = 0; i < D.n; ++i) D.tau[i] = tau[i];
  try {
    return D.plant->period(D.tau) ? Status::plant_nonfinite_state : Status::ok;
  } catch (...) {
    return Status::internal_error;
  }
}

void Plant::measure(double* q_a, double* qd_a) const noexcept {
  const PlantData& D = *data_;
  const pctc::SpecIn& s = pctc::robot_spec(*D.plant->robot);
  for (int i = 0; i < D.n; ++i) {
    q_a[i] = D.plant->q[s.idx_qa[i]];
    qd_a[i] = D.plant->v[s.idx_a[i]];
  }
}

double Plant::t() const noexcept { return data_->plant->t; }
const double* Plant::q() const noexcept { return data_->plant->q.data(); }

double Plant::delta() noexcept {
  PlantData& D = *data_;
  try {
    return pctc::analyze(*D.ws, D.plant->q, 0.0, false, nullptr, false).delta;
  } catch (...) {
    return std::nan("");
  }
}

void Plant::platform(double* x) const noexcept {
  const RobotData& R = *data_->owner->data_;
  const Vec& q = data_->plant->q;
  int k = 0;
  for (size_t j = 0; j < R.platform_kind.size(); ++j) {
    const int iq = R.platform_idx_q[j];
    if (R.platform_kind[j] == 0) {
      x[k++] = q[iq];
      continue;
    }
    for (int a = 0; a < 3; ++a) x[k++] = q[iq + a];
    const Eigen::Quaterniond quat(q[iq + 6], q[iq + 3], q[iq + 4], q[iq + 5]);
    const Eigen::Vector3d rpy = pinocchio::rpy::matrixToRpy(quat.normalized().toRotationMatrix());
    for (int a = 0; a < 3; ++a) x[k++] = rpy[a];
  }
}

}  // namespace parallel_ctc
