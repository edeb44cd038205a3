// First-order kinematics and singularity classification (eqs. 3, 7; hotpath/python/analysis.py):
// K = [K_a K_d K_x], N (left null space of K_d, closed form by closure block or SVD),
// A = N K_x, B = N K_a, J_inv = -B^-1 A, delta = sign(det J_inv) s_min/s_max of the homogenised
// J_h = S_a J_inv S_x^-1, t_s (null direction of A), the Type-1 proximity beta, the flags.
#include "robot.hpp"
#include "small.hpp"

#include <stdexcept>

namespace pctc {

namespace {

// singular values (s_max, s_min) of [[a, b], [c, d]] (closed form; small.sv2)
inline void sv2(double a, double b, double c, double d, double& smax, double& smin) {
  const double p = a * a + c * c, r = a * b + c * d, t = b * b + d * d;
  const double half = 0.5 * (p + t);
  const double disc = std::sqrt(std::max(0.25 * (p - t) * (p - t) + r * r, 0.0));
  smax = std::sqrt(half + disc);
  const double det = std::abs(a * d - b * c);
  smin = smax > 0 ? det / smax : 0.0;
}

template <typename M_>
inline double col_norm(const M_& M, int j) {
  double s = 0.0;
  for (Eigen::Index i = 0; i < M.rows(); ++i) s += M(i, j) * M(i, j);
  return std::sqrt(s);
}

// orthonormal basis N (n, nc) of the left null space of K_d; returns whether K_d loses column rank
bool left_null_space(const Robot& R, const Mat& Kd, Mat& N) {
  const int n = R.n, nc = R.nc, m = R.m;
  N.setZero(n, nc);
  if (R.has_nplan && R.g2_only) {
    double scale = 1.0;
    if (m) {
      scale = -INF;
      for (int i = 0; i < nc; ++i) {
        double mx = -INF, mn = INF;
        for (int j = 0; j < m; ++j) {
          mx = std::max(mx, Kd(i, j));
          mn = std::min(mn, Kd(i, j));
        }
        scale = std::max(scale, std::max(mx, -mn));
      }
    }
    const double tol = RANK_TOL * std::max(scale, 1e-300);
    bool leg = false;
    for (const auto& g : R.g2) {
      const double u = -Kd(g.r1, g.c), w = Kd(g.r0, g.c);
      double nn = std::hypot(u, w);
      if (nn <= tol) {
        leg = true;
        nn = 1.0;
      }
      N(g.i, g.r0) = u / nn;
      N(g.i, g.r1) = w / nn;
    }
    return leg;
  }
  if (R.has_nplan) {
    const double scale = Kd.size() ? std::max(std::max(Kd.maxCoeff(), -Kd.minCoeff()), 1e-300) : 1.0;
    bool leg = false;
    for (const auto& g : R.g1) N(g.i, g.r0) = 1.0;
    if (!R.g2.empty()) {
      double mn = INF;
      std::array<double, MAXD> nn;  // (one per closure: at most nc <= MAXD)
      for (size_t k = 0; k < R.g2.size(); ++k) {
        const auto& g = R.g2[k];
        const double u = -Kd(g.r1, g.c), w = Kd(g.r0, g.c);
        nn[k] = std::sqrt(u * u + w * w);
        mn = std::min(mn, nn[k]);
      }
      if (mn <= RANK_TOL * scale) leg = true;
      for (size_t k = 0; k < R.g2.size(); ++k) {
        const auto& g = R.g2[k];
        const double d = nn[k] <= RANK_TOL * scale ? 1.0 : nn[k];
        N(g.i, g.r0) = -Kd(g.r1, g.c) / d;
        N(g.i, g.r1) = Kd(g.r0, g.c) / d;
      }
    }
    if (!R.g3.empty()) {
      std::array<std::array<double, 4>, MAXD> xyz;
      double mn = INF;
      for (size_t k = 0; k < R.g3.size(); ++k) {
        const auto& g = R.g3[k];
        const double a0 = Kd(g.r0, g.c0), a1 = Kd(g.r1, g.c0), a2 = Kd(g.r2, g.c0);
        const double b0 = Kd(g.r0, g.c1), b1 = Kd(g.r1, g.c1), b2 = Kd(g.r2, g.c1);
        const double x = a1 * b2 - a2 * b1, y = a2 * b0 - a0 * b2, z = a0 * b1 - a1 * b0;
        xyz[k] = {x, y, z, std::sqrt(x * x + y * y + z * z)};
        mn = std::min(mn, xyz[k][3]);
      }
      const double thr = RANK_TOL * scale * scale;
      if (mn <= thr) leg = true;
      for (size_t k = 0; k < R.g3.size(); ++k) {
        const auto& g = R.g3[k];
        const double d = xyz[k][3] <= thr ? 1.0 : xyz[k][3];
        N(g.i, g.r0) = xyz[k][0] / d;
        N(g.i, g.r1) = xyz[k][1] / d;
        N(g.i, g.r2) = xyz[k][2] / d;
      }
    }
    return leg;
  }
  if (m == 0) {
    N = Mat::Identity(nc, nc);
    return false;
  }
  Eigen::JacobiSVD<MatC> svd(Kd, Eigen::ComputeFullU);
  const auto& s = svd.singularValues();
  const bool leg = s.size() ? s[s.size() - 1] <= RANK_TOL * s[0] : false;
  N = svd.matrixU().rightCols(nc - m).transpose();
  return leg;
}

// out = N K for N of left_null_space's closed form: its rows are those of the groups g1, g2, g3, each
// nonzero in the group's closure rows only
void null_product(const Robot& R, const Mat& N, const Mat& K, Mat& out) {
  out.setZero();
  for (const auto& g : R.g1) out.row(g.i) += N(g.i, g.r0) * K.row(g.r0);
  for (const auto& g : R.g2) out.row(g.i) += N(g.i, g.r0) * K.row(g.r0) + N(g.i, g.r1) * K.row(g.r1);
  for (const auto& g : R.g3)
    out.row(g.i) += N(g.i, g.r0) * K.row(g.r0) + N(g.i, g.r1) * K.row(g.r1) + N(g.i, g.r2) * K.row(g.r2);
}

template <typename M>
MatC orthonormal_rows(const M& N) {
  const MatC Nt = N.transpose();
  Eigen::HouseholderQR<MatC> qr(Nt);
  const MatC Q = qr.householderQ() * MatC::Identity(Nt.rows(), Nt.cols());
  return Q.transpose();
}

// Type-1 proximity beta, B_n and D (analysis.type1_proximity; B_n and D always computed here)
double type1_proximity(const Robot& R, const Mat& Ka_, const Mat& N, bool orthonormal, const Mat& B, MatC& Bn,
                       VecB& D) {
  const int n = R.n;
  const bool r_none = !R.has_row_scale;
  if (r_none && orthonormal && n == 2) {
    const double d0 = col_norm(Ka_, 0), d1 = col_norm(Ka_, 1);
    if (std::min(d0, d1) > 1e-12 * std::max(d0, d1)) {
      double smax, beta;
      sv2(B(0, 0) / d0, B(0, 1) / d1, B(1, 0) / d0, B(1, 1) / d1, smax, beta);
      D.resize(2);
      D << d0, d1;
      Bn = B;
      Bn.col(0) /= d0;
      Bn.col(1) /= d1;
      return beta;
    }
  }
  MatC Ka, Nh;
  if (r_none) {
    Ka = Ka_;
    if (orthonormal) Nh = N;
    else Nh = orthonormal_rows(N);
  } else {
    const Vec& r = R.spec.row_scale;
    Ka = r.asDiagonal() * Ka_;
    MatC Ns = N;
    for (int j = 0; j < R.nc; ++j) Ns.col(j) /= r[j];
    Nh = orthonormal_rows(Ns);
  }
  D.resize(n);
  for (int j = 0; j < n; ++j) D[j] = col_norm(Ka, j);
  const double Dmax = n ? D.maxCoeff() : 0.0;
  if (n && D.minCoeff() > 1e-12 * Dmax) {
    if (r_none && orthonormal) Bn = B;
    else Bn = Nh * Ka;
    for (int j = 0; j < n; ++j) Bn.col(j) /= D[j];
  } else {
    Bn = Nh * Ka;
    for (int j = 0; j < n; ++j) {
      const bool keep = D[j] > 1e-12 * std::max(Dmax, 1e-300);
      Bn.col(j) *= keep ? 1.0 / D[j] : 0.0;
    }
  }
  if (n == 2) {
    double smax, beta;
    sv2(Bn(0, 0), Bn(0, 1), Bn(1, 0), Bn(1, 1), smax, beta);
    return beta;
  }
  if (orthonormal && r_none && R.spec.b_monomial) {
    double beta = INF;
    for (int j = 0; j < n; ++j) beta = std::min(beta, Bn.col(j).cwiseAbs().maxCoeff());
    return beta;
  }
  return singular_values(Bn)[n - 1];
}

// unit actuated-velocity direction t_1 with B t_1 ~ 0 (largest component positive)
void lost_direction(const MatC& Bn, const VecB& D, Vec& out) {
  const int n = int(Bn.rows());
  VecB sv;
  MatC V;
  jacobi_svd(Bn, sv, &V);
  VecB v = V.col(n - 1);
  const double Dmax = std::max(D.maxCoeff(), 1e-300);
  for (int j = 0; j < n; ++j)
    if (D[j] > 1e-12 * Dmax) v[j] /= D[j];
  v /= v.norm();
  int k = 0;
  for (int j = 1; j < n; ++j)
    if (std::abs(v[j]) > std::abs(v[k])) k = j;
  if (v[k] < 0) v = -v;
  out = v;  // a copy into the buffer (a move assignment would swap it away from its numpy view)
}

// the k locked motions (nv, k): right singular vectors of [K_d K_x] for its k smallest values
MatC locked_motions(const Workspace& ws, int k) {
  const Robot& R = *ws.robot;
  const int m = R.m, n = R.n;
  MatC Kdx(R.nc, m + n);
  Kdx << ws.Kd, ws.Kx;
  Eigen::JacobiSVD<MatC> svd(Kdx, Eigen::ComputeFullV);
  const MatC& V = svd.matrixV();
  MatC Z = MatC::Zero(R.nv, k);
  const int cols = m + n;
  for (int j = 0; j < k; ++j) {
    const int src = cols - k + j;
    for (int i = 0; i < m; ++i) Z(R.spec.idx_d[i], j) = V(i, src);
    for (int i = 0; i < n; ++i) Z(R.spec.idx_x[i], j) = V(m + i, src);
  }
  return Z;
}

bool moves_no_body(Workspace& ws, const CVec& q, const MatC& Z) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  cjj(R, d, q);
  const double L = R.spec.L;
  const int k = int(Z.cols());
  VecB zs(k);
  for (int j = 0; j < k; ++j) {
    double s = 0.0;
    for (int i : R.spec.idx_d) s += Z(i, j) * Z(i, j);
    double s2 = 0.0;
    for (int i : R.spec.idx_x) s2 += Z(i, j) * Z(i, j);
    zs[j] = std::sqrt(s + s2);
  }
  auto& J = ws.pd->Jtmp;
  for (int jid : R.spec.body_joint_ids) {
    J.setZero();
    pin::getJointJacobian(R.model, d, (pin::JointIndex)jid, pin::LOCAL_WORLD_ALIGNED, J);
    const MatC T = J * Z;
    for (int j = 0; j < k; ++j) {
      const double size = T.col(j).head<3>().norm() + L * T.col(j).tail<3>().norm();
      if (size > RIGID_TOL * L * std::max(zs[j], 1e-300)) return false;
    }
  }
  return true;
}

AnalyzeOut finish(Workspace& ws, const CVec& q, bool leg, bool orthonormal, bool type1_exact, bool type2,
                  double delta, int rank_loss, double cA, double cB, double cJ) {
  const Robot& R = *ws.robot;
  MatC Bn;
  VecB D;
  const double beta = type1_proximity(R, ws.Ka, ws.N, orthonormal, ws.B, Bn, D);
  const bool type1 = type1_exact || beta <= TYPE1_TOL;
  if (type1) lost_direction(Bn, D, ws.t_1);
  bool coordinates = false;
  if (type2 && !leg) {
    const MatC Z = locked_motions(ws, std::max(rank_loss, 1));
    if (moves_no_body(ws, q, Z)) {
      coordinates = true;
      type2 = false;
    }
  }
  bool near = false, near_coord = false;
  if (!(leg || type2 || coordinates || type1) && std::abs(delta) < R.spec.eps) {
    near = true;
    if (R.spec.has_angle_chain && coordinate_weakness(ws, q) < COORDINATE_WEAKNESS_TOL) {
      near = false;
      near_coord = true;
    }
  }
  AnalyzeOut o;
  o.flags = (leg ? F_LEG : 0) | (type1_exact ? F_TYPE1_EXACT : 0) | (type2 ? F_TYPE2 : 0) | (type1 ? F_TYPE1 : 0) |
            (near ? F_NEAR : 0) | (coordinates ? F_COORDINATES : 0) | (near_coord ? F_NEAR_COORDINATES : 0);
  o.delta = delta;
  o.rank_loss = rank_loss;
  o.beta = beta;
  o.cond_A = cA;
  o.cond_B = cB;
  o.cond_J = cJ;
  return o;
}

// (t0, t1) scaled to a unit vector whose largest component is positive
inline void unit_positive(double& t0, double& t1) {
  const double nt = std::sqrt(t0 * t0 + t1 * t1);
  t0 /= nt;
  t1 /= nt;
  const bool flip = std::abs(t1) > std::abs(t0) ? t1 < 0 : t0 < 0;
  if (flip) {
    t0 = -t0;
    t1 = -t1;
  }
}

AnalyzeOut analyze_2(Workspace& ws, const CVec& q, bool leg, bool orthonormal) {
  const Robot& R = *ws.robot;
  ws.svd_h = false;  // (the 2x2 SVDs are closed forms: nothing to keep)
  const Mat& A = ws.A;
  const Mat& B = ws.B;
  const double a11 = A(0, 0), a12 = A(0, 1), a21 = A(1, 0), a22 = A(1, 1);
  const double b11 = B(0, 0), b12 = B(0, 1), b21 = B(1, 0), b22 = B(1, 1);
  double sA0, sA1, sB0, sB1;
  sv2(a11, a12, a21, a22, sA0, sA1);
  sv2(b11, b12, b21, b22, sB0, sB1);
  const double cond_A = sA1 > 0 ? sA0 / sA1 : INF;
  const double cond_B = sB1 > 0 ? sB0 / sB1 : INF;
  const bool type1 = sB1 <= RANK_TOL * std::max(sB0, 1e-300);
  const bool typeA = sA1 <= RANK_TOL * std::max(sA0, 1e-300);
  double delta, cond_J, t0, t1;
  int rank_loss;
  if (type1) {
    delta = 0.0;
    ws.sv.setZero();
    Eigen::JacobiSVD<MatC> svd(MatC(A), Eigen::ComputeFullV);
    const auto& s = svd.singularValues();
    t0 = svd.matrixV()(0, 1);
    t1 = svd.matrixV()(1, 1);
    rank_loss = 0;
    for (int i = 0; i < 2; ++i) rank_loss += s[i] <= RANK_TOL * std::max(s[0], 1e-300);
    cond_J = INF;
  } else {
    const double detB = b11 * b22 - b12 * b21;
    const double j11 = -(b22 * a11 - b12 * a21) / detB;
    const double j12 = -(b22 * a12 - b12 * a22) / detB;
    const double j21 = -(-b21 * a11 + b11 * a21) / detB;
    const double j22 = -(-b21 * a12 + b11 * a22) / detB;
    ws.J_inv << j11, j12, j21, j22;
    const double sa0 = R.spec.s_a[0], sa1 = R.spec.s_a[1];
    const double sx0 = R.spec.s_x_inv[0], sx1 = R.spec.s_x_inv[1];
    VecB sj;
    MatC V;
    svd2(sa0 * j11 * sx0, sa0 * j12 * sx1, sa1 * j21 * sx0, sa1 * j22 * sx1, sj, V);
    const double s0 = sj[0], s1 = sj[1];
    ws.sv << s0, s1;
    rank_loss = s1 <= RANK_TOL * std::max(s0, 1e-300);
    t0 = sx0 * V(0, 1);
    t1 = sx1 * V(1, 1);
    const double det = j11 * j22 - j12 * j21;
    const double ratio = s0 > 0 ? s1 / s0 : 0.0;
    delta = det != 0 ? std::copysign(ratio, det) : 0.0;
    cond_J = s1 > 0 ? s0 / s1 : INF;
  }
  unit_positive(t0, t1);
  ws.t_s << t0, t1;
  const bool type2 = rank_loss > 0 || typeA;
  rank_loss = std::max(rank_loss, int(typeA));
  if (!(type1 || type2 || leg) && orthonormal && std::abs(delta) >= R.spec.eps && !R.has_row_scale) {
    // regular configuration (the hot path): beta in float arithmetic
    const double d0 = col_norm(ws.Ka, 0), d1 = col_norm(ws.Ka, 1);
    if (d0 > 1e-12 * d1 && d1 > 1e-12 * d0) {
      double smax, beta;
      sv2(b11 / d0, b12 / d1, b21 / d0, b22 / d1, smax, beta);
      if (beta > TYPE1_TOL) {
        AnalyzeOut o;
        o.delta = delta;
        o.rank_loss = rank_loss;
        o.beta = beta;
        o.cond_A = cond_A;
        o.cond_B = cond_B;
        o.cond_J = cond_J;
        return o;
      }
    }
  }
  return finish(ws, q, leg, orthonormal, type1, type2, delta, rank_loss, cond_A, cond_B, cond_J);
}

// the spectral condition numbers of the two diagonal scalings, max|d| / min|d| each (J_inv = S_a^-1 J_h S_x)
double scaling_cond(const Robot& R) {
  const auto& a = R.spec.s_a;
  const auto& x = R.spec.s_x_inv;
  return (a.cwiseAbs().maxCoeff() / a.cwiseAbs().minCoeff()) * (x.cwiseAbs().maxCoeff() / x.cwiseAbs().minCoeff());
}

// how many of s are at most RANK_TOL s_max (s: singular values, largest first)
inline int rank_loss_of(const VecB& s) {
  int k = 0;
  for (Eigen::Index i = 0; i < s.size(); ++i) k += s[i] <= RANK_TOL * std::max(s[0], 1e-300);
  return k;
}

// Without conds (the estimator), the SVDs of B and A are skipped where a bound proves their flags:
// cond_2(B) <= |B|_F |B^-1|_F and cond_2(A) <= cond_2(B) cond_2(J_inv) <= cond_2(B) c_S cond(J_h)
// (A = -B J_inv, J_inv = S_a^-1 J_h S_x), so that a bound below CERTIFIED / RANK_TOL proves the Type-1
// and rank-of-A flags false (a margin of 10 over the tolerance: the SVDs' own rounding is ~1e-16 cond).
// Where a bound cannot prove it, the SVD decides, as with conds; cond_A and cond_B are then NaN.
constexpr double CERTIFIED = 0.1;

AnalyzeOut analyze_n(Workspace& ws, const CVec& q, bool leg, bool orthonormal, bool conds) {
  const Robot& R = *ws.robot;
  const int n = R.n;
  const MatC A = ws.A, B = ws.B;
  const SmallLU lu(B);
  double kB = INF;  // a bound on cond_2(B)
  VecB sB, sA;
  if (conds) {
    sB = singular_values(B);
  } else {
    const MatC Bi = lu.solve(MatC::Identity(n, n));
    kB = B.norm() * Bi.norm();
    if (!(kB < CERTIFIED / RANK_TOL)) sB = singular_values(B);
  }
  const bool type1 = sB.size() ? sB[n - 1] <= RANK_TOL * std::max(sB[0], 1e-300) : false;
  double delta, cond_J;
  int rank_loss = 0;
  VecB t(n);
  ws.svd_h = false;
  if (type1) {
    delta = 0.0;
    ws.sv.setZero();
    VecB s;
    MatC V;
    jacobi_svd(A, s, &V);
    t = V.col(n - 1);
    rank_loss = rank_loss_of(s);
    cond_J = INF;
  } else {
    const MatC Ji = -lu.solve(A);
    ws.J_inv = Ji;
    const MatC J_h = R.spec.s_a.asDiagonal() * Ji * R.spec.s_x_inv.asDiagonal();
    VecB s;
    MatC V;
    jacobi_svd(J_h, s, &V);
    ws.sv = s;
    ws.V_h = V;  // (kept for the estimator's attenuation: one SVD of J_h a step)
    ws.J_inv_h = ws.J_inv;
    ws.svd_h = true;
    rank_loss = rank_loss_of(s);
    t = R.spec.s_x_inv.cwiseProduct(V.col(n - 1));
    const double det = n > 2 ? SmallLU(Ji).determinant() : Ji(0, 0);
    const double ratio = s[0] > 0 ? s[n - 1] / s[0] : 0.0;
    delta = det != 0 ? std::copysign(ratio, det) : 0.0;
    cond_J = s[n - 1] > 0 ? s[0] / s[n - 1] : INF;
  }
  t /= std::sqrt(t.dot(t));
  int k = 0;
  for (int j = 1; j < n; ++j)
    if (std::abs(t[j]) > std::abs(t[k])) k = j;
  if (t[k] < 0) t = -t;
  ws.t_s = t;
  if (conds || type1 || !(kB * scaling_cond(R) * cond_J < CERTIFIED / RANK_TOL)) sA = singular_values(A);
  const bool typeA = sA.size() ? sA[n - 1] <= RANK_TOL * std::max(sA[0], 1e-300) : false;
  const bool type2 = rank_loss > 0 || typeA;
  if (sA.size()) rank_loss = std::max(rank_loss, rank_loss_of(sA));
  const double cond_A = !sA.size() ? NaN : (sA[n - 1] > 0 ? sA[0] / sA[n - 1] : INF);
  const double cond_B = !sB.size() ? NaN : (sB[n - 1] > 0 ? sB[0] / sB[n - 1] : INF);
  return finish(ws, q, leg, orthonormal, type1, type2, delta, rank_loss, cond_A, cond_B, cond_J);
}

}  // namespace

double coordinate_weakness(Workspace& ws, const CVec& q) {
  const Robot& R = *ws.robot;
  const MatC Z = locked_motions(ws, 1);
  pin::Data& d = ws.pd->data;
  cjj(R, d, q);
  const double L = R.spec.L;
  double worst = 0.0;
  auto& J = ws.pd->Jtmp;
  for (int jid : R.spec.body_joint_ids) {
    J.setZero();
    pin::getJointJacobian(R.model, d, (pin::JointIndex)jid, pin::LOCAL_WORLD_ALIGNED, J);
    const Eigen::Matrix<double, 6, 1> T = J * Z.col(0);
    worst = std::max(worst, T.head<3>().norm() / L + T.tail<3>().norm());
  }
  return worst / std::max(Z.col(0).norm(), 1e-300);
}

void small_svd(const Mat& M, Vec& s, Mat& V) {
  if (M.rows() != M.cols() || M.rows() < 1 || M.rows() > MAXD)
    throw std::invalid_argument("small_svd: a square matrix of 1 to 48 rows");
  VecB sv;
  MatC W;
  jacobi_svd(MatC(M), sv, &W);
  s = sv;
  V = W;
}

bool small_lu_solve(const Mat& A, const Mat& B, Mat& X) {
  if (A.rows() != A.cols() || A.rows() < 1 || A.rows() > MAXD || B.rows() != A.rows() || B.cols() > MAXD)
    throw std::invalid_argument("small_lu_solve: A square of 1 to 48 rows, B with as many rows, at most 48 columns");
  MatC Y;
  const bool ok = lu_solve(MatC(A), MatC(B), Y);
  X = Y;
  return ok;
}

AnalyzeOut analyze(Workspace& ws, const CVec& q, double closure_tol, bool use_K, const Mat* N_in, bool conds) {
  const Robot& R = *ws.robot;
  double r_cl = -1.0;
  if (!use_K) {
    const auto rr = closure(ws, q, true);
    if (closure_tol > 0.0) r_cl = rr.second;
  } else if (closure_tol > 0.0) {
    r_cl = closure(ws, q, false).second;
  }
  if (closure_tol > 0.0 && !(r_cl <= closure_tol * R.spec.L)) {
    AnalyzeOut o;
    o.flags = F_OPEN;
    o.cond_A = o.cond_B = o.cond_J = INF;
    o.r_closure = r_cl;
    return o;
  }
  const int n = R.n, m = R.m;
  for (int j = 0; j < n; ++j) ws.Ka.col(j) = ws.K.col(R.adx[j]);
  for (int j = 0; j < m; ++j) ws.Kd.col(j) = ws.K.col(R.adx[n + j]);
  for (int j = 0; j < n; ++j) ws.Kx.col(j) = ws.K.col(R.adx[n + m + j]);
  ws.Kp << ws.Ka, ws.Kd, ws.Kx;
  const bool orthonormal = N_in == nullptr;
  bool leg = false;
  if (orthonormal) leg = left_null_space(R, ws.Kd, ws.N);
  else ws.N = *N_in;
  if (orthonormal && R.has_nplan) {  // (N's closed form has 1-3 entries a row: sparse products)
    null_product(R, ws.N, ws.Kx, ws.A);
    null_product(R, ws.N, ws.Ka, ws.B);
  } else {
    ws.A.noalias() = ws.N * ws.Kx;
    ws.B.noalias() = ws.N * ws.Ka;
  }
  AnalyzeOut o = n == 2 ? analyze_2(ws, q, leg, orthonormal) : analyze_n(ws, q, leg, orthonormal, conds);
  o.r_closure = r_cl;
  return o;
}

}  // namespace pctc
