// One control period of the simulated true robot (hotpath/python/plant.py, simulation.py's notes):
// semi-implicit Euler on Pinocchio's constrained dynamics with the torques held, the regularised
// joint friction integrated linearly implicitly (its velocity derivative times dt added to the
// armature), optional Coulomb friction in the passive and cut joints, the projection onto the
// closure manifold; or, with elastic closures, the linearly implicit spring-damper step.
#include "robot.hpp"
#include "small.hpp"

#include <pinocchio/algorithm/proximal.hpp>
#include <pinocchio/constraints.hpp>

// constraintDynamics / initConstraintDynamics are declared here, not included: their header
// defines them inline, and including it makes the compiler instantiate the whole algorithm again
// (about 40 s and 2 GB). The declarations below match the library's explicit instantiations
// (same template signature, so the same symbols), which the link then resolves.
namespace pinocchio {
template <typename Scalar, int Options, template <typename, int> class JointCollectionTpl, class ConstraintModel,
          class ConstraintModelAllocator, class ConstraintData, class ConstraintDataAllocator>
void initConstraintDynamics(const ModelTpl<Scalar, Options, JointCollectionTpl>& model,
                            DataTpl<Scalar, Options, JointCollectionTpl>& data,
                            const std::vector<ConstraintModel, ConstraintModelAllocator>& contact_models,
                            const std::vector<ConstraintData, ConstraintDataAllocator>& contact_datas);
template <typename Scalar, int Options, template <typename, int> class JointCollectionTpl, typename ConfigVectorType,
          typename TangentVectorType1, typename TangentVectorType2, class ConstraintModelAllocator,
          class ConstraintDataAllocator>
const typename DataTpl<Scalar, Options, JointCollectionTpl>::TangentVectorType& constraintDynamics(
    const ModelTpl<Scalar, Options, JointCollectionTpl>& model, DataTpl<Scalar, Options, JointCollectionTpl>& data,
    const Eigen::MatrixBase<ConfigVectorType>& q, const Eigen::MatrixBase<TangentVectorType1>& v,
    const Eigen::MatrixBase<TangentVectorType2>& tau,
    const std::vector<RigidConstraintModelTpl<Scalar, Options>, ConstraintModelAllocator>& contact_models,
    std::vector<RigidConstraintDataTpl<Scalar, Options>, ConstraintDataAllocator>& contact_datas,
    ProximalSettingsTpl<Scalar>& settings);
}  // namespace pinocchio

namespace pctc {

struct PlantImpl {
  pin::Model model;
  std::unique_ptr<pin::Data> data;
  pin::RigidConstraintModelVector cms;
  pin::RigidConstraintDataVector cds;
  pin::ProximalSettings prox{1e-12, 1e-10, 20};
  Vec arm0, fs, fv, arm;
  struct Fric { int i; double fs, fv, a0; };
  std::vector<Fric> fric;
  std::shared_ptr<Workspace> kws;  // the robot's kernels (nominal geometry) for the projection
  int nlam = 0;
};

namespace {

pin::SE3 se3_of(const Eigen::Matrix4d& T) {
  return pin::SE3(Eigen::Matrix3d(T.topLeftCorner<3, 3>()), Eigen::Vector3d(T.topRightCorner<3, 1>()));
}

// Coulomb friction mu r |F| in the passive and cut joints, opposing their rates
Vec passive_friction(Plant& P, const Vec& q, const Vec& v) {
  PlantImpl& I = *P.impl;
  const Robot& R = *P.robot;
  const int nv = R.nv;
  Vec f = Vec::Zero(nv);
  const double vs = P.s.coulomb_velocity;
  const double mu_r = P.s.passive_friction * P.s.pin_radius;
  pin::computeJointJacobians(I.model, *I.data, CRef(q));
  pin::Data::Matrix6x J1(6, nv), J2(6, nv);
  for (size_t k = 0; k < R.spec.closures.size(); ++k) {
    const auto& lr = P.s.lam_rows[k];
    const double F = P.lam.segment(lr.first, std::min(3, lr.second)).norm();
    const double mag = mu_r * F;
    if (mag == 0) continue;
    for (int j : P.s.leg_passive[k]) {
      const double w = v[j];
      f[j] -= mag * w / std::sqrt(w * w + vs * vs);
    }
    const auto& c = R.spec.closures[k];
    J1.setZero();
    J2.setZero();
    pin::getFrameJacobian(I.model, *I.data, (pin::FrameIndex)c.frame1_id, pin::LOCAL_WORLD_ALIGNED, J1);
    pin::getFrameJacobian(I.model, *I.data, (pin::FrameIndex)c.frame2_id, pin::LOCAL_WORLD_ALIGNED, J2);
    const MatC Jr = J1.bottomRows<3>() - J2.bottomRows<3>();
    const Eigen::Vector3d w = Jr * v;
    const Eigen::Vector3d mm = -mag * w / std::sqrt(w.dot(w) + vs * vs);
    f += Jr.transpose() * mm;
  }
  return f;
}

void project(Plant& P) {
  PlantImpl& I = *P.impl;
  Workspace& ws = *I.kws;
  const double r = closure(ws, P.q, true).first;
  P.max_residual = std::max(P.max_residual, r);
  if (r > 1e-13) {
    const MatC KKt = ws.K * ws.K.transpose();
    Vec y;
    lu_solve(KKt, ws.phi, y);
    const Vec dq = -(ws.K.transpose() * y);
    Vec qn;
    integrate(*P.robot, P.q, dq, qn);
    P.q = qn;
    closure(ws, P.q, true);
  }
  const MatC KKt = ws.K * ws.K.transpose();
  const Vec Kv = ws.K * P.v;
  Vec y;
  lu_solve(KKt, Kv, y);
  P.v = P.v - ws.K.transpose() * y;
}

int period_compliant(Plant& P, const CVec& tau_applied) {
  PlantImpl& I = *P.impl;
  const Robot& R = *P.robot;
  Workspace& ws = *I.kws;
  const int nv = R.nv;
  const double k = P.s.closure_stiffness, c = P.s.closure_damping, dt = P.s.dt;
  const double vs2 = P.s.coulomb_velocity * P.s.coulomb_velocity;
  Vec tau_motor = Vec::Zero(nv);
  for (int i = 0; i < R.n; ++i) tau_motor[R.spec.idx_a[i]] = tau_applied[i];
  const double kc = k * dt + c;
  const bool passive = P.s.passive_friction > 0;
  Vec q = P.q, v = P.v, qn;
  for (int sub = 0; sub < P.s.nsub; ++sub) {
    const Vec root = (v.array() * v.array() + vs2).sqrt();
    Vec tau = tau_motor.array() - I.fs.array() * v.array() / root.array() - I.fv.array() * v.array();
    if (passive) tau += passive_friction(P, q, v);
    const double r = closure(ws, q, true).first;
    P.max_residual = std::max(P.max_residual, r);
    I.model.armature = I.arm0.array() + dt * (I.fs.array() * vs2 / (root.array() * root.array() * root.array()) +
                                              I.fv.array());
    pin::crba(I.model, *I.data, CRef(q), pin::Convention::LOCAL);
    MatC M = I.data->M;
    M.triangularView<Eigen::StrictlyLower>() = M.transpose().triangularView<Eigen::StrictlyLower>();
    const Vec h = pin::nonLinearEffects(I.model, *I.data, CRef(q), CRef(v));
    const MatC K = ws.K;
    const Vec phi = ws.phi;
    const Vec Kv = K * v;
    const Vec rhs = dt * (tau - h - K.transpose() * (k * phi + kc * Kv));
    const MatC H = M + (dt * kc) * (K.transpose() * K);
    Vec dv;
    lu_solve(H, rhs, dv);
    v = v + dv;
    const Vec Kv2 = K * v;
    const Vec lam = -(k * (phi + dt * Kv2) + c * Kv2);
    for (size_t kk = 0; kk < R.spec.closures.size(); ++kk) {
      const auto& cl = R.spec.closures[kk];
      const auto& lr = P.s.lam_rows[kk];
      P.lam.segment(lr.first, lr.second).setZero();
      for (size_t i = 0; i < cl.rows.size(); ++i) P.lam[lr.first + cl.rows[i]] = lam[cl.offset + int(i)];
    }
    const Vec dq = dt * v;
    integrate(R, q, dq, qn);
    q = qn;
  }
  P.t += P.s.nsub * dt;
  if (!(v.allFinite() && q.allFinite())) return NONFINITE_STATE;
  P.q = q;
  P.v = v;
  return OK;
}

}  // namespace

Plant::Plant(std::shared_ptr<const Robot> robot_, const std::string& model_str, const std::vector<ConstraintIn>& cin,
             const PlantSettings& s_)
    : robot(std::move(robot_)), impl(std::make_shared<PlantImpl>()), s(s_) {
  PlantImpl& I = *impl;
  load_model(I.model, model_str);
  if (I.model.nq != robot->nq || I.model.nv != robot->nv)
    throw std::invalid_argument("native plant: the plant model does not match the robot (nq/nv)");
  I.data = std::make_unique<pin::Data>(I.model);
  for (const auto& c : cin) {
    pin::RigidConstraintModel cm(c.six_d ? pin::CONTACT_6D : pin::CONTACT_3D, I.model, (pin::JointIndex)c.joint1,
                                 se3_of(c.placement1), (pin::JointIndex)c.joint2, se3_of(c.placement2),
                                 c.local ? pin::LOCAL : pin::LOCAL_WORLD_ALIGNED);
    cm.m_baumgarte_parameters.Kp = c.Kp;
    cm.m_baumgarte_parameters.Kd = c.Kd;
    I.nlam += cm.residualSize();
    I.cms.push_back(cm);
  }
  for (const auto& cm : I.cms) I.cds.push_back(pin::RigidConstraintData(cm));
  pin::initConstraintDynamics(I.model, *I.data, I.cms, I.cds);
  I.arm0 = I.model.armature;
  I.fs = I.model.friction;
  I.fv = I.model.damping;
  I.arm = I.arm0;
  for (int i = 0; i < I.model.nv; ++i)
    if (I.fs[i] != 0.0 || I.fv[i] != 0.0) I.fric.push_back({i, I.fs[i], I.fv[i], I.arm0[i]});
  I.kws = std::make_shared<Workspace>(robot);
  q = pin::neutral(I.model);
  v = Vec::Zero(I.model.nv);
  lam = Vec::Zero(I.nlam);
}

void Plant::reset(const CVec& q0, const std::optional<Vec>& v0) {
  q = q0;
  if (v0) v = *v0;  // (a copy into the buffer, not a move: see control.cpp)
  else v.setZero(robot->nv);
  lam = Vec::Zero(impl->nlam);
  t = 0.0;
  max_residual = 0.0;
}

int Plant::period(const CVec& tau_applied) {
  if (compliant()) return period_compliant(*this, tau_applied);
  PlantImpl& I = *impl;
  const Robot& R = *robot;
  const int nv = R.nv;
  const double dt = s.dt, vs2 = s.coulomb_velocity * s.coulomb_velocity;
  Vec tau_motor = Vec::Zero(nv);
  for (int i = 0; i < R.n; ++i) tau_motor[R.spec.idx_a[i]] = tau_applied[i];
  const bool passive = s.passive_friction > 0;
  Vec qq = q, vv = v, tau(nv), qn(R.nq), dq(nv);
  for (int sub = 0; sub < s.nsub; ++sub) {
    // tau = tau_motor - fs v / sqrt(v^2 + vs^2) - fv v, and the armature of the implicit step
    tau = tau_motor;
    for (const auto& f : I.fric) {
      const double vi = vv[f.i];
      const double root = std::sqrt(vi * vi + vs2);
      tau[f.i] = tau_motor[f.i] - f.fs * vi / root - f.fv * vi;
      I.arm[f.i] = f.a0 + dt * (f.fs * vs2 / (root * root * root) + f.fv);
    }
    I.model.armature = I.arm;
    if (passive) tau = tau + passive_friction(*this, qq, vv);
    const Vec& a = pin::constraintDynamics(I.model, *I.data, qq, vv, tau, I.cms, I.cds, I.prox);
    if (passive) lam = I.data->lambda_c;
    vv += dt * a;
    dq = dt * vv;
    integrate(R, qq, dq, qn);
    qq.swap(qn);
  }
  if (!passive) lam = I.data->lambda_c;
  t += s.nsub * dt;
  if (!(vv.allFinite() && qq.allFinite())) return NONFINITE_STATE;
  q = qq;
  v = vv;
  project(*this);
  return OK;
}

}  // namespace pctc
