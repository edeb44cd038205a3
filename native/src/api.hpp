// The native hot-path kernels: the interface seen by the bindings (no Pinocchio header here,
// so that bindings.cpp compiles in seconds). The algorithms are those of the Python kernels
// (parallel_ctc/hotpath/python), ported one to one; see each .cpp for the equations.
#pragma once

#include <Eigen/Core>

#include <memory>
#include <optional>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

namespace pctc {

using Vec = Eigen::VectorXd;
// row-major so that numpy views of the workspace buffers are C-contiguous
using Mat = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>;
using CVec = Eigen::Ref<const Eigen::VectorXd>;
using CMat = Eigen::Ref<const Mat>;
using IVec = std::vector<int>;

// ------------------------------------------------------------------ return codes (hotpath/codes.py)
enum Flags : int {
  F_OPEN = 1, F_LEG = 2, F_TYPE1_EXACT = 4, F_TYPE2 = 8, F_TYPE1 = 16, F_NEAR = 32,
  F_COORDINATES = 64, F_NEAR_COORDINATES = 128
};
enum Status : int {
  OK = 0, NOT_CONVERGED = 1, SINGULAR = 1, EST_INCONSISTENT = 1, EST_TYPE1 = 2, STOP_COORDINATES = 3,
  STOP_NEAR_COORDINATES = 4, STOP_TYPE1 = 5, MODEL_SINGULAR = 6, NONFINITE_TORQUE = 7, NONFINITE_STATE = 1
};

constexpr double RANK_TOL = 1e-9;
constexpr double TYPE1_TOL = 1e-3;
constexpr double RIGID_TOL = 1e-6;
constexpr double COORDINATE_WEAKNESS_TOL = 0.5;

// ------------------------------------------------------------------ the robot as plain data
struct ClosureIn {
  int frame1_id = 0, frame2_id = 0;
  bool frame = false;  // kind "frame" (else "point")
  IVec rows;           // kept rows of [p1 - p2, log3(R2^T R1)] (0-5)
  IVec leg_joints;     // v-indices of the leg joints
  int offset = 0;      // first row in the stacked residual
};

struct SpecIn {
  std::string model;  // pin.Model.saveToString()
  int n = 0, m = 0, nc = 0, nq = 0, nv = 0;
  IVec idx_a, idx_d, idx_x, idx_qa;
  double L = 1.0, eps = 0.02, alpha = 4.0;
  std::vector<ClosureIn> closures;
  Vec row_scale;  // empty when every kept row is a translation row
  bool point_only = true, has_angle_chain = false, b_monomial = false;
  bool has_blocks = false;               // K_d block diagonal by closure (closed-form null space)
  std::vector<std::pair<IVec, IVec>> kd_blocks;  // per closure (rows, passive cols)
  Vec s_a, s_x_inv, friction, damping;
  IVec body_joint_ids;
};

struct Robot;    // model + plan (robot.hpp)
struct PinData;  // pinocchio::Data (robot.hpp)

std::shared_ptr<const Robot> make_robot(const SpecIn& spec);
const SpecIn& robot_spec(const Robot& r);
// the joint Coulomb friction fs and viscous damping fv (nv,) used from now on by every kernel
void set_friction(const Robot& r, const CVec& fs, const CVec& fv);

// ------------------------------------------------------------------ workspace
struct Workspace {
  // Kp = [K_a K_d K_x] (the columns of K permuted), as the Python workspace
  std::shared_ptr<const Robot> robot;
  std::shared_ptr<PinData> pd;
  Vec q, phi, dv, t_s, sv, t_1, gamma, h, v, a0, c, cq, f, lam, w_b, w_p, tau, a_c;
  Mat K, Kp, Ka, Kd, Kx, N, A, B, J_inv, Mt, W, M, Mq, G, E;
  // w_p(u) = Mp u + cp at the accelerations of (21) (simplified_model with platform)
  Mat Mp;
  Vec cp;
  // the SVD of the homogenised J_inv^T of the last projector_G / platform_pinv (s_G, U_G, g_G)
  bool svd_G = false;
  Vec s_G, g_G;
  Mat U_G;
  // the singular values sv and right singular vectors V_h of J_h from the last analyze (n > 2, J_inv
  // defined), for the J_inv they were computed from (J_inv_h): the estimator's attenuation reuses them
  bool svd_h = false;
  Mat V_h, J_inv_h;
  // scratch configurations (nq,) of the closure solves (VectorXd: Pinocchio's integrate is instantiated for it)
  Vec s_q, s_qn;
  explicit Workspace(std::shared_ptr<const Robot> r);
};

struct AnalyzeOut {
  int flags = 0;
  double delta = 0.0;
  int rank_loss = 0;
  double beta = 0.0, cond_A = 0.0, cond_B = 0.0, cond_J = 0.0, r_closure = -1.0;
};

// closure.cpp
std::pair<double, double> closure(Workspace& ws, const CVec& q, bool jacobian);
double closure_error_scaled(const Workspace& ws, double r_inf);
std::tuple<int, int, double> solve_closure(Workspace& ws, const CVec& q0, int free, double tol, int max_iter,
                                           double max_step, bool jac_at_solution);
double least_squares_closure(Workspace& ws, const CVec& q0, int free, int max_iter, double tol);
void integrate(const Robot& r, const CVec& q, const CVec& v, Vec& out);
void integrate(const Robot& r, const Vec& q, const Vec& v, Vec& out);  // out must not alias q or v
void difference(const Robot& r, const CVec& q0, const CVec& q1, Vec& out);
void difference(const Robot& r, const Vec& q0, const Vec& q1, Vec& out);  // out must not alias q0 or q1

// analyze.cpp
// conds = false (the estimator): cond_A and cond_B are NaN where a bound proves the flags (analyze.cpp)
AnalyzeOut analyze(Workspace& ws, const CVec& q, double closure_tol, bool use_K, const Mat* N = nullptr,
                   bool conds = true);
// whether ws.sv, ws.V_h are the SVD of the current J_h
inline bool svd_current(const Workspace& ws) { return ws.svd_h && ws.J_inv == ws.J_inv_h; }
double coordinate_weakness(Workspace& ws, const CVec& q);
// the small dense kernels (small.hpp) on plain matrices, for the tests: s descending and V of a square
// M (n <= 48); X = A^-1 B, false at a zero pivot or a non-finite X (std::invalid_argument on bad shapes)
void small_svd(const Mat& M, Vec& s, Mat& V);
bool small_lu_solve(const Mat& A, const Mat& B, Mat& X);

// models.cpp
double transition(double abs_delta, double eps, double alpha);
void closure_drift(Workspace& ws, const CVec& q, const CVec& v);
void tree_terms(Workspace& ws, const CVec& q, const CVec& v);
int general_model(Workspace& ws);
void simplified_model(Workspace& ws, const CVec& xdd, bool platform = false);
bool projector_G(Workspace& ws, double delta, double eps, double alpha);
// J^{T+}_g y (n,): the attenuated pseudo-inverse of J_inv^T of section 3.3 (eq. 13's term)
void platform_pinv(Workspace& ws, const CVec& y, double delta, double eps, double alpha, bool reuse, Vec& out);
void wrenches(Workspace& ws, const CVec& q, const CVec& v, const CVec& a);
int inverse_dynamics(Workspace& ws, const CVec& q, const CVec& v, const CVec& a);
void friction_into(const Robot& r, const CVec& v, Vec& out);

// control.cpp
struct EstimatorParams {
  double eps, alpha;
  bool attenuate;
  double accept_residual = 1e-3, tol = 1e-9, bias_time = 5e-3, band_scale = 3.0;
};

struct Estimator {
  std::shared_ptr<Workspace> ws;
  std::shared_ptr<Workspace> ws2;  // analyze at the tracked pose (beyond the fold)
  EstimatorParams p;
  Vec q, v, q_track, v_track, bias;
  std::optional<double> t_last;
  double observed = 1.0, residual = 0.0, delta = 0.0, beta = 0.0;
  int assembly_mode = 0, flags = 0, rank_loss = 0;
  double cond_A = 0.0, cond_B = 0.0, cond_J = 0.0;
  Estimator(std::shared_ptr<Workspace> ws, const EstimatorParams& p);
  void reset(const CVec& q0, const std::optional<Vec>& v0);
  std::tuple<int, double, int> estimate(const CVec& q_a, const CVec& qd_a, const CVec& xd_des,
                                        std::optional<double> t);
  // scratch
  Vec guess_, xd_c_, xd_att_, tmp_n_, v_pred_, corr_, dxfull_, dvt_, qq_;
};

struct Controller {
  std::shared_ptr<Estimator> estimator;
  std::shared_ptr<Workspace> ws;
  int law;
  bool uses_simplified, uses_G, uses_eta;
  bool keep_platform = false;  // (24)/(27) + J^{T+}_g w_p (eq. 13); set after construction, laws 1-3
  Vec kp, kv, eta;
  double eps, alpha;
  Vec T;
  Mat ref_q_a, ref_qd_a, ref_qdd_a, ref_xd, ref_xdd;  // (N, n)
  double inv_dt = 0.0;
  double ref_period = 0.0;  // > 0: the reference is read at t mod ref_period (a cyclic run; the C++ API)
  Vec tau, u, e, q_d, qd_d, qdd_d, xd_d, xdd_d;
  double sigma = 0.0, delta = 0.0;
  Controller(std::shared_ptr<Estimator> est, int law, const CVec& kp, const CVec& kv, double eps, double alpha,
             const CVec& eta, const CVec& time, const CMat& q_a, const CMat& qd_a, const CMat& qdd_a,
             const CMat& xd, const CMat& xdd);
  void reset(const CVec& q0, const std::optional<Vec>& v0);
  void reference_at(double t);
  int step(double t, const CVec& q_a, const CVec& qd_a);
  Vec tmp_, tt_, ed_, wp_, q_, v_;
};

// plant.cpp
struct ConstraintIn {
  bool six_d = false;
  int joint1 = 0, joint2 = 0;
  Eigen::Matrix4d placement1 = Eigen::Matrix4d::Identity(), placement2 = Eigen::Matrix4d::Identity();
  bool local = false;  // reference frame LOCAL (else LOCAL_WORLD_ALIGNED)
  double Kp = 0.0, Kd = 0.0;
};

struct PlantSettings {
  double dt = 1e-4;
  int nsub = 10;
  double coulomb_velocity = 1e-3, passive_friction = 0.0, pin_radius = 0.005;
  double closure_stiffness = -1.0;  // <= 0: rigid closures
  double closure_damping = 0.0;
  std::vector<std::pair<int, int>> lam_rows;  // per closure: (start, size) in lambda
  std::vector<IVec> leg_passive;              // per closure: v-indices of its passive joints
};

struct PlantImpl;
struct Plant {
  std::shared_ptr<const Robot> robot;
  std::shared_ptr<PlantImpl> impl;
  PlantSettings s;
  Vec q, v, lam;
  double t = 0.0, max_residual = 0.0;
  Plant(std::shared_ptr<const Robot> robot, const std::string& model, const std::vector<ConstraintIn>& cms,
        const PlantSettings& s);
  void reset(const CVec& q0, const std::optional<Vec>& v0);
  int period(const CVec& tau_applied);
  bool compliant() const { return s.closure_stiffness > 0.0; }
};

}  // namespace pctc
