// Platform estimator and the controller step (eqs. 19, 20, 24, 27, 12; hotpath/python/control.py,
// control.py's notes): FGM from the tracked pose, the attenuated pseudo-inverse of section 3.3 for
// the platform velocity, dead reckoning along t_s; the PD law in the stable convention and the
// four laws tau_f = (1 - sigma) (M u + c) + sigma ([G] (M_q u + c_q) [+ J^{T+}_g w_p]) [+ (I - G) eta]
// (the bracketed platform term with keep_platform: eq. 13, ControllerConfig.platform_wrench).
#include "robot.hpp"
#include "small.hpp"

#include <algorithm>
#include <cmath>

namespace pctc {

namespace {

struct Att {
  bool active = false;
  MatC J_h, V;
  VecB s, g;
};

// (J_h, s, V, g) of the homogenised J_inv, or inactive far from singularity (every g_i = 1)
void attenuated(const Workspace& ws, double delta, double eps, double alpha, Att& att) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  const Vec& sv = ws.sv;
  if (std::abs(delta) >= alpha * eps && sv[n - 1] >= alpha * eps * sv[0]) {
    att.active = false;
    return;
  }
  att.active = true;
  att.J_h = R.spec.s_a.asDiagonal() * ws.J_inv * R.spec.s_x_inv.asDiagonal();
  att.s.resize(n);
  att.V.resize(n, n);
  if (n == 2) {
    svd2(att.J_h(0, 0), att.J_h(0, 1), att.J_h(1, 0), att.J_h(1, 1), att.s, att.V);
  } else if (svd_current(ws)) {
    att.s = ws.sv;  // (analyze's SVD of this J_h)
    att.V = ws.V_h;
  } else {
    jacobi_svd(att.J_h, att.s, &att.V);
  }
  att.g.resize(n);
  for (int i = 0; i < n; ++i) att.g[i] = transition(att.s[i] / att.s[0], eps, alpha);
}

// xd = J_g^+ qd_a + (I - J_g^+ J_inv) xd_des (n,): attenuated pseudo-inverse (section 3.3)
template <typename Out>
void platform_velocity(const Workspace& ws, const Att& att, const CVec& qd_a, const VecB& xd_des, Out& out) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  if (!att.active) {
    lu_solve(MatC(ws.J_inv), qd_a, out);
    return;
  }
  // with J_g^+ = V diag(g_i / s_i^2) V^T J_h^T (homogenised): xd_h = xh + J_g^+ (sq - J_h xh), four
  // matrix-vector products (the Python kernel forms J_g^+ and I - J_g^+ J_h: the same to rounding)
  VecB coef(n);
  for (int i = 0; i < n; ++i) coef[i] = att.s[i] > 0 ? att.g[i] / (att.s[i] * att.s[i]) : 0.0;
  const VecB sq = R.spec.s_a.cwiseProduct(qd_a);
  const VecB xh = xd_des.cwiseQuotient(R.spec.s_x_inv);
  VecB r = sq;
  r.noalias() -= att.J_h * xh;
  VecB w, z, xd_h = xh;
  w.noalias() = att.J_h.transpose() * r;
  z.noalias() = att.V.transpose() * w;
  z = z.cwiseProduct(coef);
  xd_h.noalias() += att.V * z;
  out = xd_h.cwiseProduct(R.spec.s_x_inv);
}

// the tree velocity (nv,) of actuated rates qd_a and platform velocity xd, the passive rates from K v = 0
// (K_d^T K_d y = -K_d^T (K_a qd_a + K_x xd); ktk: the step's one LU of K_d^T K_d)
void tree_velocity(const Workspace& ws, const SmallLU& ktk, const CVec& qd_a, const VecB& xd, Vec& out) {
  const Robot& R = *ws.robot;
  out.setZero(R.nv);
  for (int i = 0; i < R.n; ++i) {
    out[R.spec.idx_a[i]] = qd_a[i];
    out[R.spec.idx_x[i]] = xd[i];
  }
  if (R.m) {
    VecB kv, kx;
    kv.noalias() = ws.Ka * qd_a;
    kx.noalias() = ws.Kx * xd;
    kv += kx;
    const VecB rhs = ws.Kd.transpose() * kv;
    const VecB y = ktk.solve(rhs);
    for (int i = 0; i < R.m; ++i) out[R.spec.idx_d[i]] = -y[i];
  }
}

}  // namespace

// ------------------------------------------------------------------ estimator
Estimator::Estimator(std::shared_ptr<Workspace> ws_, const EstimatorParams& p_) : ws(std::move(ws_)), p(p_) {
  const Robot& R = *ws->robot;
  q = ws->q;
  q_track = q;
  v = Vec::Zero(R.nv);
  v_track = Vec::Zero(R.nv);
  bias = Vec::Zero(R.n);
  cond_A = cond_B = cond_J = INF;
  // every buffer of estimate() made here, at its size (the C++ API: no allocation in the loop)
  ws2 = std::make_shared<Workspace>(ws->robot);
  guess_ = q;
  xd_c_ = xd_att_ = tmp_n_ = Vec::Zero(R.n);
  v_pred_ = corr_ = dxfull_ = dvt_ = Vec::Zero(R.nv);
  qq_ = q;
}

void Estimator::reset(const CVec& q0, const std::optional<Vec>& v0) {
  const Robot& R = *ws->robot;
  q = q0;
  q_track = q;
  // (assignments into the state copy: a move would swap the buffers away from their numpy views)
  if (v0) v_track = *v0;
  else v_track.setZero(R.nv);
  v.setZero(R.nv);
  t_last.reset();
  observed = 1.0;
  assembly_mode = 0;
  bias.setZero(R.n);
}

std::tuple<int, double, int> Estimator::estimate(const CVec& q_a, const CVec& qd_a, const CVec& xd_des_,
                                                 std::optional<double> t) {
  Workspace& W = *ws;
  const Robot& R = *W.robot;
  const int n = R.n;
  double dt = 0.0;
  if (t) {
    if (t_last && *t > *t_last) dt = *t - *t_last;
    t_last = *t;
  }
  Vec& guess = guess_;
  if (dt > 0) {
    dvt_ = dt * v_track;
    integrate(R, q_track, dvt_, guess);
  } else {
    guess = q_track;
  }
  for (int i = 0; i < n; ++i) guess[R.spec.idx_qa[i]] = q_a[i];
  const auto sc = solve_closure(W, guess, 0, p.tol, 25, 0.5, true);
  if (std::get<0>(sc) == OK) {
    residual = 0.0;
  } else {
    residual = least_squares_closure(W, guess, 0, 40, 1e-14);
    if (residual > p.accept_residual) return {EST_INCONSISTENT, residual, assembly_mode};
  }
  Vec& qq = qq_;
  qq = W.q;
  const AnalyzeOut a = analyze(W, qq, 0.0, true, nullptr, false);  // (conds: see report())
  flags = a.flags;
  delta = a.delta;
  beta = a.beta;
  rank_loss = a.rank_loss;
  cond_A = a.cond_A;
  cond_B = a.cond_B;
  cond_J = a.cond_J;
  if (flags & F_TYPE1_EXACT) return {EST_TYPE1, residual, assembly_mode};
  const VecB xd_des = xd_des_;
  SmallLU ktk;  // (K_d^T K_d, factorised once for the step's three passive-rate solves)
  if (R.m) ktk.compute(MatC(W.Kd.transpose() * W.Kd));
  // the velocity handed to the controller: attenuated in the controller's band (section 3.3)
  Att att_c, att;
  attenuated(W, delta, p.eps, p.alpha, att_c);
  platform_velocity(W, att_c, qd_a, xd_des, xd_c_);
  VecB xd(n);
  if (p.attenuate || !att_c.active) xd = xd_c_;
  else lu_solve(MatC(W.J_inv), qd_a, xd);
  Vec& vv = v;  // (v is the estimate's velocity: written here, read after the step)
  tree_velocity(W, ktk, qd_a, xd, vv);
  // the tracking (steps 3-4) uses the estimator's wider band (band_scale)
  attenuated(W, delta, p.band_scale * p.eps, p.alpha, att);
  platform_velocity(W, att, qd_a, xd_des, xd_att_);
  const double lam = dt > 0 ? std::min(1.0, dt / p.bias_time) : 0.0;
  VecB e = xd_att_ - xd_des - bias;
  const Vec& sx = R.spec.s_x_inv;
  if (att.active) {
    const VecB eh = e.cwiseQuotient(sx);
    const VecB Vte = att.V.transpose() * eh;
    e = (att.V * att.g.asDiagonal() * Vte).cwiseProduct(sx);
  }
  bias += lam * e;
  if (!att.active && !att_c.active) {
    v_pred_ = vv;
  } else {
    const VecB xdb = xd_des + bias;
    platform_velocity(W, att, qd_a, xdb, tmp_n_);
    const VecB xt = tmp_n_;
    tree_velocity(W, ktk, qd_a, xt, v_pred_);
  }
  if (!att.active) {
    q_track = qq;
    observed = 1.0;
  } else {
    difference(R, qq, guess, dxfull_);
    VecB dx_h(n);
    for (int i = 0; i < n; ++i) dx_h[i] = dxfull_[R.spec.idx_x[i]] / sx[i];
    const VecB one_g = VecB::Ones(n) - att.g;
    const VecB Vtd = att.V.transpose() * dx_h;
    const VecB dx = (att.V * one_g.asDiagonal() * Vtd).cwiseProduct(sx);
    corr_.setZero(R.nv);
    for (int i = 0; i < n; ++i) corr_[R.spec.idx_x[i]] = dx[i];
    if (R.m) {
      const VecB kx = W.Kx * dx;
      const VecB rhs = W.Kd.transpose() * kx;
      const VecB y = ktk.solve(rhs);
      for (int i = 0; i < R.m; ++i) corr_[R.spec.idx_d[i]] = -y[i];
    }
    integrate(R, qq, corr_, q_track);
    observed = att.g[n - 1];
  }
  v_track = v_pred_;
  q = qq;
  assembly_mode = delta > 0 ? 1 : (delta < 0 ? -1 : 0);
  if (residual > 0.0 && att.active) {
    const double d2 = analyze(*ws2, q_track, 0.0, false, nullptr, false).delta;
    const int mode_track = d2 > 0 ? 1 : (d2 < 0 ? -1 : 0);
    if (mode_track) assembly_mode = mode_track;
  }
  return {OK, residual, assembly_mode};
}

// ------------------------------------------------------------------ controller
Controller::Controller(std::shared_ptr<Estimator> est, int law_, const CVec& kp_, const CVec& kv_, double eps_,
                       double alpha_, const CVec& eta_, const CVec& time, const CMat& q_a, const CMat& qd_a,
                       const CMat& qdd_a, const CMat& xd, const CMat& xdd)
    : estimator(std::move(est)), law(law_), kp(kp_), kv(kv_), eta(eta_), eps(eps_), alpha(alpha_), T(time),
      ref_q_a(q_a), ref_qd_a(qd_a), ref_qdd_a(qdd_a), ref_xd(xd), ref_xdd(xdd) {
  ws = estimator->ws;
  uses_simplified = law >= 1;
  uses_G = law >= 2;
  uses_eta = law == 3;
  const int n = ws->robot->n;
  const Eigen::Index NT = T.size();
  inv_dt = (NT > 1 && T[NT - 1] > T[0]) ? double(NT - 1) / (T[NT - 1] - T[0]) : 0.0;
  tau = u = e = q_d = qd_d = qdd_d = xd_d = xdd_d = Vec::Zero(n);
  tmp_ = tt_ = ed_ = wp_ = Vec::Zero(n);
  q_ = Vec::Zero(ws->robot->nq);
  v_ = Vec::Zero(ws->robot->nv);
}

void Controller::reset(const CVec& q0, const std::optional<Vec>& v0) { estimator->reset(q0, v0); }

// (q_a, qd_a, qdd_a, xd, xdd) at t: linear interpolation, held at the ends (control.Reference.at)
void Controller::reference_at(double t) {
  const Eigen::Index NT = T.size();
  if (ref_period > 0.0) t = std::fmod(t, ref_period);
  if (t <= T[0]) {
    q_d = ref_q_a.row(0).transpose();
    qd_d = ref_qd_a.row(0).transpose();
    qdd_d = ref_qdd_a.row(0).transpose();
    xd_d = ref_xd.row(0).transpose();
    xdd_d = ref_xdd.row(0).transpose();
    return;
  }
  if (t >= T[NT - 1]) {
    q_d = ref_q_a.row(NT - 1).transpose();
    qd_d.setZero();
    qdd_d.setZero();
    xd_d.setZero();
    xdd_d.setZero();
    return;
  }
  Eigen::Index k = Eigen::Index((t - T[0]) * inv_dt);
  if (!(0 <= k && k < NT && T[k] <= t && (k + 1 >= NT || t < T[k + 1]))) {
    k = Eigen::Index(std::upper_bound(T.data(), T.data() + NT, t) - T.data()) - 1;  // searchsorted right - 1
  }
  k = std::min<Eigen::Index>(k, NT - 2);
  const double w = (t - T[k]) / (T[k + 1] - T[k]);
  if (w < 1e-9) {
    q_d = ref_q_a.row(k).transpose();
    qd_d = ref_qd_a.row(k).transpose();
    qdd_d = ref_qdd_a.row(k).transpose();
    xd_d = ref_xd.row(k).transpose();
    xdd_d = ref_xdd.row(k).transpose();
    return;
  }
  auto lerp = [&](const Mat& a, Vec& out) {
    out = a.row(k).transpose() + w * (a.row(k + 1).transpose() - a.row(k).transpose());
  };
  lerp(ref_q_a, q_d);
  lerp(ref_qd_a, qd_d);
  lerp(ref_qdd_a, qdd_d);
  lerp(ref_xd, xd_d);
  lerp(ref_xdd, xdd_d);
}

int Controller::step(double t, const CVec& q_a, const CVec& qd_a) {
  Estimator& est = *estimator;
  Workspace& W = *ws;
  const Robot& R = *W.robot;
  const int n = R.n;
  reference_at(t);
  const int status = std::get<0>(est.estimate(q_a, qd_a, xd_d, t));
  if (status) return status;
  const int flags = est.flags;
  delta = est.delta;
  Vec& q = q_;
  Vec& v = v_;
  q = est.q;
  v = est.v;
  // stops at a Type-1 or a coordinate singularity (control.Controller._stop_at_singularity)
  if (flags & F_COORDINATES) return STOP_COORDINATES;
  if (std::abs(delta) < alpha * eps && R.spec.has_angle_chain && coordinate_weakness(W, q) < COORDINATE_WEAKNESS_TOL)
    return STOP_NEAR_COORDINATES;
  if ((flags & F_TYPE1) && !(flags & F_TYPE2)) return STOP_TYPE1;
  e = q_a - q_d;
  ed_ = qd_a - qd_d;
  u = qdd_d - kv.cwiseProduct(ed_) - kp.cwiseProduct(e);
  const double sig = uses_simplified ? 1.0 - transition(std::abs(delta), eps, alpha) : 0.0;
  sigma = sig;
  Vec& tt = tt_;
  tt.setZero();
  bool G_done = false;
  tree_terms(W, q, v);  // shared by both models in the switching band
  if (sig < 1.0) {
    if (flags & (F_TYPE2 | F_COORDINATES | F_TYPE1)) return MODEL_SINGULAR;  // (17) is undefined there
    if (general_model(W)) return MODEL_SINGULAR;
    VecB Mu;
    mul_add(Mu, W.M, u, W.c);
    tt += (1.0 - sig) * Mu;
  }
  if (sig > 0.0) {
    simplified_model(W, xdd_d, keep_platform);
    VecB tau_s;
    mul_add(tau_s, W.Mq, u, W.cq);
    if (uses_G) {
      projector_G(W, delta, eps, alpha);
      G_done = true;
      const VecB Gt = W.G * tau_s;
      tau_s = Gt;
    }
    if (keep_platform) {  // (24)/(27) + J^{T+}_g w_p (eq. 13)
      wp_.noalias() = W.Mp * u;
      wp_ += W.cp;
      platform_pinv(W, wp_, delta, eps, alpha, G_done, tmp_);
      tau_s += tmp_;
    }
    tt += sig * tau_s;
  }
  if (uses_eta) {
    if (!G_done) projector_G(W, delta, eps, alpha);
    const MatC IG = MatC::Identity(n, n) - W.G;
    const VecB Ge = IG * eta;
    tt += Ge;
  }
  tau = tt;
  if (!tau.allFinite()) return NONFINITE_TORQUE;
  return OK;
}

}  // namespace pctc
