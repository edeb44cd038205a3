// A run of control periods with no Python in between (the loop of simulation.simulate for the
// kernel controller and the rigid or elastic kernel plant with exact encoders); run.hpp.
#include "run.hpp"

#include "robot.hpp"

namespace pctc {

std::tuple<int, int, int> run_periods(Controller& ctl, Plant& pl, double dtc, int k0, int k1, const Vec& limit,
                                      bool last_is_final, RunLog& log) {
  const Robot& R = *pl.robot;
  const int n = R.n, nq = R.nq, rows = std::max(0, k1 - k0);
  const int nlam = int(pl.lam.size());
  log.q.resize(rows, nq);
  log.q_est.resize(rows, nq);
  log.lam.resize(rows, nlam);
  for (Mat* M : {&log.q_a, &log.qd_a, &log.q_a_d, &log.qd_a_d, &log.tau_c, &log.tau_a}) M->resize(rows, n);
  for (Vec* v : {&log.sigma, &log.delta_est, &log.est_res, &log.res}) v->resize(rows);
  log.mode_est.resize(rows);
  log.sat.resize(rows);
  Vec q_a(n), qd_a(n), tau_a(n);
  const bool clip = limit.size() == n;
  for (int k = k0; k < k1; ++k) {
    const int r = k - k0;
    const double t = k * dtc;
    for (int i = 0; i < n; ++i) {
      q_a[i] = pl.q[R.spec.idx_qa[i]];
      qd_a[i] = pl.v[R.spec.idx_a[i]];
    }
    if (!(q_a.allFinite() && qd_a.allFinite())) return {r, NONFINITE_MEASUREMENT, 0};
    log.q.row(r) = pl.q.transpose();
    const int status = ctl.step(t, q_a, qd_a);
    if (status) return {r, status, 0};
    bool sat = false;
    for (int i = 0; i < n; ++i) {
      const double x = ctl.tau[i];
      if (clip) {
        const double lo = -limit[i], hi = limit[i];
        tau_a[i] = x < lo ? lo : (x > hi ? hi : x);
        sat = sat || std::abs(x) > hi;
      } else {
        tau_a[i] = x;
      }
    }
    const Estimator& est = *ctl.estimator;
    log.q_a.row(r) = q_a.transpose();
    log.qd_a.row(r) = qd_a.transpose();
    log.q_a_d.row(r) = ctl.q_d.transpose();
    log.qd_a_d.row(r) = ctl.qd_d.transpose();
    log.tau_c.row(r) = ctl.tau.transpose();
    log.tau_a.row(r) = tau_a.transpose();
    log.sigma[r] = ctl.sigma;
    log.delta_est[r] = ctl.delta;
    log.mode_est[r] = est.assembly_mode;
    log.est_res[r] = est.residual;
    log.q_est.row(r) = est.q.transpose();
    log.lam.row(r) = pl.lam.transpose();
    log.res[r] = pl.max_residual;
    log.sat[r] = sat ? 1 : 0;
    if (last_is_final && k == k1 - 1) break;
    const int ps = pl.period(tau_a);
    if (ps) return {r + 1, 0, ps};
  }
  return {rows, 0, 0};
}

}  // namespace pctc
