// Dynamic models (hotpath/python/models.py; dynamics.py's notes): tree terms, the general model
// (17) tau = M qdd_a + c with M = W^T M_t W, c = W^T (M_t a_0 + h); the simplified model (21)
// tau' = M_q u + c_q; G of section 3.3; w_b, w_p (eqs. 4, 5) and tau (6) = w_b - B^T A^-T w_p;
// the platform wrench w_p(u) = M_p u + c_p at the accelerations of (21) and the attenuated
// pseudo-inverse J^{T+}_g of J_inv^T (eq. 13's term of the platform_wrench="keep" laws).
#include "robot.hpp"
#include "small.hpp"

namespace pctc {

double transition(double abs_delta, double eps, double alpha) {
  const double t = (abs_delta - eps) / ((alpha - 1.0) * eps);
  if (t <= 0.0) return 0.0;
  if (t >= 1.0) return 1.0;
  const double a = std::exp(-1.0 / t);
  const double b = std::exp(-1.0 / (1.0 - t));
  return a / (a + b);
}

void svd2(double a, double b, double c, double d, VecB& s, MatC& V) {
  const double p = a * a + c * c, r = a * b + c * d, ss = b * b + d * d;  // A^T A = [[p, r], [r, ss]]
  const double tr = p + ss;
  const double disc = std::sqrt(std::max(0.25 * (p - ss) * (p - ss) + r * r, 0.0));
  const double l1 = tr / 2 + disc;
  const double dm = a * d - b * c;
  const double l2 = l1 > 0 ? dm * dm / l1 : 0.0;
  double x, y;
  if (std::abs(r) > 1e-300 * std::max(tr, 1e-300)) {
    if (std::abs(l2 - p) > std::abs(l2 - ss)) { x = r; y = l2 - p; }
    else { x = l2 - ss; y = r; }
  } else if (p <= ss) { x = 1.0; y = 0.0; }
  else { x = 0.0; y = 1.0; }
  const double nv2 = std::sqrt(x * x + y * y);
  x /= nv2;
  y /= nv2;
  s.resize(2);
  V.resize(2, 2);
  s << std::sqrt(l1), std::sqrt(l2);
  V << -y, x, x, y;
}

void friction_into(const Robot& r, const CVec& v, Vec& out) {
  for (const auto& f : r.fric) {
    const double vi = v[f.i];
    const double sg = vi > 0 ? 1.0 : (vi < 0 ? -1.0 : (vi == 0 ? 0.0 : vi));
    out[f.i] = out[f.i] + (f.fs * sg + f.fv * vi);
  }
}

namespace {

// drift of the rotation rows log3(R2^T R1) of a frame closure (dynamics._rotation_drift)
Eigen::Vector3d rotation_drift(const Robot& R, pin::Data& d, int f1, int f2, const Eigen::Vector3d& dalpha) {
  const pin::SE3 M1 = pin::updateFramePlacement(R.model, d, (pin::FrameIndex)f1);
  const pin::SE3 M2 = pin::updateFramePlacement(R.model, d, (pin::FrameIndex)f2);
  const Eigen::Matrix3d R1 = M1.rotation();
  const Eigen::Matrix3d Rr = M2.rotation().transpose() * R1;
  const Eigen::Vector3d w1 = pin::getFrameVelocity(R.model, d, (pin::FrameIndex)f1, pin::LOCAL_WORLD_ALIGNED).angular();
  const Eigen::Vector3d w2 = pin::getFrameVelocity(R.model, d, (pin::FrameIndex)f2, pin::LOCAL_WORLD_ALIGNED).angular();
  const Eigen::Vector3d dw = w1 - w2;
  const Eigen::Vector3d delta = R1.transpose() * dw;
  Eigen::Matrix3d Jl;
  pin::Jlog3(Rr, Jl);
  const Eigen::Vector3d inner = R1.transpose() * (dalpha - w1.cross(dw));
  Eigen::Vector3d out = Jl * inner;
  const double nd = delta.norm();
  if (nd > 0.0) {
    const double h = 1e-5 / nd;
    const Eigen::Vector3d hp = h * delta, hm = -h * delta;
    const Eigen::Matrix3d Rp = Rr * pin::exp3(hp);
    const Eigen::Matrix3d Rm = Rr * pin::exp3(hm);
    Eigen::Matrix3d Jp, Jm;
    pin::Jlog3(Rp, Jp);
    pin::Jlog3(Rm, Jm);
    const Eigen::Matrix3d dJ = (Jp - Jm) / (2 * h);
    out = out + dJ * delta;
  }
  return out;
}

}  // namespace

void closure_drift(Workspace& ws, const CVec& q, const CVec& v) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  const VecB zero = VecB::Zero(R.nv);
  pin::forwardKinematics(R.model, d, q, v, CRef(zero));
  const size_t nf = R.frames.size();
  std::array<Eigen::Matrix<double, 6, 1>, 2 * MAXD> acc;  // (frames: two per closure, nc >= closures)
  for (size_t k = 0; k < nf; ++k)
    acc[k] = pin::getFrameClassicalAcceleration(R.model, d, (pin::FrameIndex)R.frames[k], pin::LOCAL_WORLD_ALIGNED)
               .toVector();
  if (R.point_only) {
    int i = 0;
    for (const auto& rp : R.rowplan) ws.gamma[i++] = acc[rp.a][rp.r] - acc[rp.b][rp.r];
    return;
  }
  for (const auto& b : R.blocks) {
    Eigen::Matrix<double, 6, 1> g = acc[b.a] - acc[b.b];
    if (b.rot) g.tail<3>() = rotation_drift(R, d, R.frames[b.a], R.frames[b.b], g.tail<3>());
    for (int i = 0; i < b.count; ++i) ws.gamma[b.offset + i] = g[b.sel[i]];
  }
}

void tree_terms(Workspace& ws, const CVec& q, const CVec& v) {
  closure_drift(ws, q, v);
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  const int nv = R.nv;
  pin::crba(R.model, d, q, pin::Convention::LOCAL);
  for (int i = 0; i < nv; ++i)
    for (int j = 0; j < nv; ++j) ws.Mt(i, j) = i > j ? d.M(j, i) : d.M(i, j);
  const VecB zero = VecB::Zero(nv);
  ws.h = pin::rnea(R.model, d, q, v, CRef(zero));
  friction_into(R, v, ws.h);
}

int general_model(Workspace& ws) {
  const Robot& R = *ws.robot;
  const int n = R.n, m = R.m, nc = R.nc;
  MatC H(nc, m + n), rhs(nc, n + 1);
  H << ws.Kd, ws.Kx;
  rhs.leftCols(n) = ws.Ka;
  rhs.col(n) = ws.gamma;
  MatC sol(m + n, n + 1);
  if (!lu_solve(H, rhs, sol)) return SINGULAR;
  ws.W.setZero();
  ws.a0.setZero();
  for (int i = 0; i < n; ++i) ws.W(R.adx[i], i) = 1.0;
  for (int k = 0; k < m + n; ++k) {
    const int row = R.adx[n + k];
    ws.W.row(row) = -sol.row(k).head(n);
    ws.a0[row] = -sol(k, n);
  }
  const MatC MtW = ws.Mt * ws.W;
  const MatC M = ws.W.transpose() * MtW;
  ws.M = 0.5 * (M + M.transpose());
  VecB fa;
  mul_add(fa, ws.Mt, ws.a0, ws.h);
  ws.c.noalias() = ws.W.transpose() * fa;
  return OK;
}

void simplified_model(Workspace& ws, const CVec& xdd, bool platform) {
  const Robot& R = *ws.robot;
  const int n = R.n, m = R.m;
  const auto& ia = R.spec.idx_a;
  const auto& id = R.spec.idx_d;
  for (int i = 0; i < n; ++i) ws.a_c[R.spec.idx_x[i]] = xdd[i];
  MatC P_d(n, m), P_x(n, m);
  if (m) {
    const MatC KtK = ws.Kd.transpose() * ws.Kd;
    const MatC Kt = ws.Kd.transpose();
    MatC Kd_pinv(m, R.nc);
    lu_solve(KtK, Kt, Kd_pinv);  // (m, nc) left inverse
    MatC Ed;
    Ed.noalias() = Kd_pinv * ws.Ka;
    Ed = -Ed;
    for (int i = 0; i < m; ++i) ws.E.row(id[i]) = Ed.row(i);
    VecB rhs;
    mul_add(rhs, ws.Kx, xdd, ws.gamma);
    const VecB ad = -(Kd_pinv * rhs);
    for (int i = 0; i < m; ++i) ws.a_c[id[i]] = ad[i];
    P_d.noalias() = ws.Ka.transpose() * Kd_pinv.transpose();  // w_b = f_a + P_d f_d
    P_d = -P_d;
    if (platform) {
      P_x.noalias() = ws.Kx.transpose() * Kd_pinv.transpose();  // w_p = f_x + P_x f_d
      P_x = -P_x;
    }
  }
  const MatC MtE = ws.Mt * ws.E;
  VecB f_c;
  mul_add(f_c, ws.Mt, ws.a_c, ws.h);
  MatC MtE_a(n, n), MtE_d(m, n);
  VecB fa(n), fd(m);
  for (int i = 0; i < n; ++i) {
    MtE_a.row(i) = MtE.row(ia[i]);
    fa[i] = f_c[ia[i]];
  }
  for (int i = 0; i < m; ++i) {
    MtE_d.row(i) = MtE.row(id[i]);
    fd[i] = f_c[id[i]];
  }
  if (m) {
    ws.Mq.noalias() = P_d * MtE_d;
    ws.Mq += MtE_a;
    ws.cq.noalias() = P_d * fd;
    ws.cq += fa;
  } else {
    ws.Mq = MtE_a;
    ws.cq = fa;
  }
  if (platform) {
    MatC MtE_x(n, n);
    VecB fx(n);
    for (int i = 0; i < n; ++i) {
      MtE_x.row(i) = MtE.row(R.spec.idx_x[i]);
      fx[i] = f_c[R.spec.idx_x[i]];
    }
    if (m) {
      ws.Mp.noalias() = P_x * MtE_d;
      ws.Mp += MtE_x;
      ws.cp.noalias() = P_x * fd;
      ws.cp += fx;
    } else {
      ws.Mp = MtE_x;
      ws.cp = fx;
    }
  }
}

namespace {

// the SVD of section 3.3 into ws.s_G, ws.U_G, ws.g_G: s, U the singular values and right singular
// vectors of J_h^T (J_h = S_a J_inv S_x^-1), g_i = transition(s_i / s_max, eps, alpha)
void homogenised_svd(Workspace& ws, double eps, double alpha) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  const MatC J_h = R.spec.s_a.asDiagonal() * ws.J_inv * R.spec.s_x_inv.asDiagonal();
  const MatC JT = J_h.transpose();
  VecB s(n);
  MatC U(n, n);
  if (n == 2) {
    svd2(JT(0, 0), JT(0, 1), JT(1, 0), JT(1, 1), s, U);  // the right singular vectors of J_h^T
  } else {
    jacobi_svd(JT, s, &U);
  }
  const double smax = s[0];
  for (int i = 0; i < n; ++i) ws.g_G[i] = transition(smax > 0 ? s[i] / smax : 0.0, eps, alpha);
  ws.s_G = s;
  ws.U_G = U;
  ws.svd_G = true;
}

}  // namespace

bool projector_G(Workspace& ws, double delta, double eps, double alpha) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  if (std::abs(delta) >= alpha * eps && eps > 0 && alpha > 1) {
    ws.svd_G = false;
    ws.G.setIdentity();
    return true;
  }
  homogenised_svd(ws, eps, alpha);
  const VecB g = ws.g_G;
  bool all_one = true;
  for (int i = 0; i < n; ++i)
    if (g[i] != 1.0) all_one = false;
  if (all_one) {
    ws.G.setIdentity();
    return true;
  }
  const MatC U = ws.U_G;
  const MatC G_h = U * g.asDiagonal() * U.transpose();  // (bounded: no heap)
  if (R.s_a_uniform) {
    ws.G = G_h;
  } else {
    for (int i = 0; i < n; ++i)
      for (int j = 0; j < n; ++j) ws.G(i, j) = G_h(i, j) / R.spec.s_a[j] * R.spec.s_a[i];
  }
  return false;
}

// J^{T+}_g y = S_a U diag(g_i / s_i^2) U^T J_h S_x^-1 y (hotpath/python/models.py platform_pinv);
// J_inv^-T y where |delta| >= alpha eps (every g_i = 1, G = I)
void platform_pinv(Workspace& ws, const CVec& y, double delta, double eps, double alpha, bool reuse, Vec& out) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  if (std::abs(delta) >= alpha * eps && eps > 0 && alpha > 1) {
    const MatC JT = ws.J_inv.transpose();
    out.resize(n);
    lu_solve(JT, y, out);
    return;
  }
  if (!(reuse && ws.svd_G)) homogenised_svd(ws, eps, alpha);
  const MatC J_h = R.spec.s_a.asDiagonal() * ws.J_inv * R.spec.s_x_inv.asDiagonal();
  VecB coef(n);
  for (int i = 0; i < n; ++i) coef[i] = ws.s_G[i] > 0 ? ws.g_G[i] / (ws.s_G[i] * ws.s_G[i]) : 0.0;
  const MatC U = ws.U_G;
  const VecB ys = R.spec.s_x_inv.cwiseProduct(y);
  const VecB t = J_h * ys;
  const VecB Ut = U.transpose() * t;
  const VecB cu = coef.cwiseProduct(Ut);
  const VecB r = U * cu;
  out = R.spec.s_a.cwiseProduct(r);
}

void wrenches(Workspace& ws, const CVec& q, const CVec& v, const CVec& a) {
  const Robot& R = *ws.robot;
  const int n = R.n, m = R.m;
  ws.f = pin::rnea(R.model, ws.pd->data, q, v, a);
  friction_into(R, v, ws.f);
  VecB f_d(m);
  bool any = false;
  for (int i = 0; i < m; ++i) {
    f_d[i] = ws.f[R.spec.idx_d[i]];
    if (f_d[i] != 0.0) any = true;
  }
  if (m && any) {
    const MatC KtK = ws.Kd.transpose() * ws.Kd;
    VecB y;
    lu_solve(KtK, f_d, y);
    ws.lam.noalias() = ws.Kd * y;
  } else {
    ws.lam.setZero();
  }
  const VecB ka = ws.Ka.transpose() * ws.lam;
  const VecB kx = ws.Kx.transpose() * ws.lam;
  for (int i = 0; i < n; ++i) {
    ws.w_b[i] = ws.f[R.spec.idx_a[i]] - ka[i];
    ws.w_p[i] = ws.f[R.spec.idx_x[i]] - kx[i];
  }
}

int inverse_dynamics(Workspace& ws, const CVec& q, const CVec& v, const CVec& a) {
  wrenches(ws, q, v, a);
  const MatC AT = ws.A.transpose();
  VecB mu;
  if (!lu_solve(AT, ws.w_p, mu)) return SINGULAR;
  const VecB Btmu = ws.B.transpose() * mu;
  ws.tau = ws.w_b - Btmu;
  return OK;
}

}  // namespace pctc
