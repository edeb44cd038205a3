// Closure residual Phi(q) (nc,) and Jacobian K = dPhi/dv (nc, nv); Newton (FGM / IGM) and
// Levenberg-Marquardt solves (hotpath/python/closure.py, geometry.py's module notes):
// translation rows p1 - p2 (world) with J1 - J2 of the LOCAL_WORLD_ALIGNED frame Jacobians;
// rotation rows log3(R2^T R1) with Jlog3(R) R1^T (J1 - J2)_angular.
#include "robot.hpp"
#include "small.hpp"

namespace pctc {

namespace {

// Phi into ws.phi from the joint placements of the last kinematics pass; returns max|Phi|
double residual(Workspace& ws) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  const size_t nf = R.frames.size();
  if (R.point_only) {
    // the closure frames placed one by one (oMf[f] set, as the Python kernels' updateFramePlacement)
    for (size_t k = 0; k < nf; ++k) pin::updateFramePlacement(R.model, d, R.frames[k]);
    int i = 0;
    for (const auto& rp : R.rowplan) {
      ws.phi[i++] = d.oMf[R.frames[rp.a]].translation()[rp.r] - d.oMf[R.frames[rp.b]].translation()[rp.r];
    }
    return inf_norm(ws.phi);
  }
  for (size_t k = 0; k < nf; ++k) pin::updateFramePlacement(R.model, d, R.frames[k]);
  Eigen::Matrix<double, 6, 1> full;
  for (const auto& b : R.blocks) {
    const pin::SE3& M1 = d.oMf[R.frames[b.a]];
    const pin::SE3& M2 = d.oMf[R.frames[b.b]];
    full.head<3>() = M1.translation() - M2.translation();
    if (b.rot) {
      const Eigen::Matrix3d Rr = M2.rotation().transpose() * M1.rotation();
      full.tail<3>() = pin::log3(Rr);
    } else {
      full.tail<3>().setZero();
    }
    for (int i = 0; i < b.count; ++i) ws.phi[b.offset + i] = full[b.sel[i]];
  }
  return inf_norm(ws.phi);
}

// K of point closures: each row one coordinate of the difference of two LOCAL_WORLD_ALIGNED frame
// Jacobians' linear rows, J_lin - p x J_ang on the frame's support (Pinocchio's getFrameJacobian with
// translateJointJacobian, the same arithmetic; only the linear rows, only the support's columns)
void jacobian_points(Workspace& ws) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  auto& Jf = ws.pd->Jf;
  for (size_t k = 0; k < R.frames.size(); ++k) {
    const pin::Frame& fr = R.model.frames[R.frames[k]];
    const pin::SE3 oMf = d.oMi[fr.parentJoint] * fr.placement;
    const Eigen::Vector3d p = oMf.translation();
    for (int c : R.frame_vs[k]) {
      const auto col = d.J.col(c);
      Jf[k].col(c).head<3>() = col.head<3>() - p.cross(col.tail<3>());
    }
  }
  int i = 0;
  for (const auto& rp : R.rowplan) {
    auto row = ws.K.row(i++);
    row.setZero();
    for (int c : R.frame_vs[rp.a]) row[c] = Jf[rp.a](rp.r, c);
    for (int c : R.frame_vs[rp.b]) row[c] -= Jf[rp.b](rp.r, c);
  }
}

// K into ws.K from the joint Jacobians of the last computeJointJacobians
void jacobian(Workspace& ws) {
  const Robot& R = *ws.robot;
  if (R.point_only && R.model.nvExtended == R.model.nv) {  // (no mimic joints: supports are v-indices)
    jacobian_points(ws);
    return;
  }
  pin::Data& d = ws.pd->data;
  auto& Jf = ws.pd->Jf;
  for (size_t k = 0; k < R.frames.size(); ++k) {
    Jf[k].setZero();
    pin::getFrameJacobian(R.model, d, (pin::FrameIndex)R.frames[k], pin::LOCAL_WORLD_ALIGNED, Jf[k]);
  }
  for (const auto& b : R.blocks) {
    const auto& J1 = Jf[b.a];
    const auto& J2 = Jf[b.b];
    if (!b.rot) {
      for (int i = 0; i < b.count; ++i) ws.K.row(b.offset + i) = J1.row(b.sel[i]) - J2.row(b.sel[i]);
      continue;
    }
    pin::Data::Matrix6x& full = ws.pd->Jtmp;
    full = J1 - J2;
    const Eigen::Matrix3d R1 = d.oMf[R.frames[b.a]].rotation();
    const Eigen::Matrix3d Rr = d.oMf[R.frames[b.b]].rotation().transpose() * R1;
    Eigen::Matrix3d Jl;
    pin::Jlog3(Rr, Jl);
    const Mat3B ang = R1.transpose() * full.bottomRows<3>();
    full.bottomRows<3>() = Jl * ang;
    for (int i = 0; i < b.count; ++i) ws.K.row(b.offset + i) = full.row(b.sel[i]);
  }
}

}  // namespace

double closure_error_scaled(const Workspace& ws, double r_inf) {
  const Robot& R = *ws.robot;
  if (!R.has_row_scale) return r_inf;
  if (R.nc == 0) return 0.0;
  double m = 0.0;
  for (int i = 0; i < R.nc; ++i) {
    const double a = std::abs(ws.phi[i] * R.spec.row_scale[i]);
    if (a != a) return NaN;
    if (a > m) m = a;
  }
  return m;
}

std::pair<double, double> closure(Workspace& ws, const CVec& q, bool jac) {
  const Robot& R = *ws.robot;
  double r;
  if (jac) {
    cjj(R, ws.pd->data, q);
    r = residual(ws);
    jacobian(ws);
  } else {
    fk(R, ws.pd->data, q);
    r = residual(ws);
  }
  return {r, closure_error_scaled(ws, r)};
}

std::tuple<int, int, double> solve_closure(Workspace& ws, const CVec& q0, int free, double tol, int max_iter,
                                           double max_step, bool jac_at_solution) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  const IVec& idx = R.free_idx[free];
  const int nf = int(idx.size());
  const bool square = nf == R.nc;
  Vec& q = ws.s_q;
  Vec& qn = ws.s_qn;
  q = q0;
  double r = INF;
  MatC J(R.nc, nf);
  VecB x(nf);
  for (int it = 0; it < max_iter; ++it) {
    cjj(R, d, q);  // the one kinematics pass of the iteration
    r = residual(ws);
    if (jac_at_solution) jacobian(ws);
    if (r < tol) {
      ws.q = q;
      return {OK, it, r};
    }
    if (!jac_at_solution) jacobian(ws);
    for (int j = 0; j < nf; ++j) J.col(j) = ws.K.col(idx[j]);
    double s = NaN;
    if (square) {
      const SmallLU lu(J);
      x = ws.phi;
      lu.solve_in_place(x);  // the step is -x
      s = inf_norm(x);
    }
    if (!std::isfinite(s)) {
      // least squares, minimum norm, singular values <= 1e-12 s_max dropped (numpy's lstsq, rcond=1e-12)
      Eigen::JacobiSVD<MatC> svd(J, Eigen::ComputeThinU | Eigen::ComputeThinV);
      svd.setThreshold(1e-12);
      x = svd.solve(ws.phi);
      s = inf_norm(x);
    }
    if (s > max_step) x *= max_step / s;
    ws.dv.setZero();
    for (int j = 0; j < nf; ++j) ws.dv[idx[j]] = -x[j];
    integrate(R, q, ws.dv, qn);
    q = qn;
  }
  ws.q = q;
  return {NOT_CONVERGED, max_iter, r};
}

double least_squares_closure(Workspace& ws, const CVec& q0, int free, int max_iter, double tol) {
  const Robot& R = *ws.robot;
  pin::Data& d = ws.pd->data;
  const IVec& idx = R.free_idx[free];
  const int nf = int(idx.size());
  Vec& q = ws.s_q;
  Vec& q_try = ws.s_qn;
  Vec& dv = ws.dv;
  q = q0;
  dv.setZero();
  auto evaluate = [&](const Vec& qq) {
    cjj(R, d, qq);
    residual(ws);
    jacobian(ws);
    return double(ws.phi.dot(ws.phi));
  };
  double cost = evaluate(q);
  double lam = 1e-9;
  MatC J(R.nc, nf), H(nf, nf);
  VecB g(nf), step(nf);
  for (int k = 0; k < max_iter; ++k) {
    if (cost <= tol * tol) break;
    for (int j = 0; j < nf; ++j) J.col(j) = ws.K.col(idx[j]);
    g = J.transpose() * ws.phi;
    H = J.transpose() * J;
    double scale = H.trace() / nf;
    if (scale == 0.0) scale = 1.0;
    bool improved = false;
    for (int inner = 0; inner < 12; ++inner) {
      MatC Hl = H;
      Hl.diagonal().array() += lam * scale;
      Eigen::PartialPivLU<MatC> lu(Hl);
      step = -lu.solve(g);
      for (int j = 0; j < nf; ++j) dv[idx[j]] = step[j];
      integrate(R, q, dv, q_try);
      const double c_try = evaluate(q_try);
      if (c_try < cost) {
        q = q_try;
        cost = c_try;
        lam = std::max(lam / 10.0, 1e-12);
        improved = true;
        break;
      }
      lam *= 10.0;
    }
    if (!improved) break;
  }
  evaluate(q);  // Phi and K at q
  ws.q = q;
  return ws.phi.size() ? ws.phi.cwiseAbs().maxCoeff() : 0.0;
}

}  // namespace pctc
