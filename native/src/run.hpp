// A whole run of control periods in C++ (run.cpp): measure, controller step, saturation, log, plant period.
#pragma once

#include "api.hpp"

namespace pctc {

struct RunLog {
  // one row per logged control period
  Mat q, q_a, qd_a, q_a_d, qd_a_d, tau_c, tau_a, q_est, lam;
  Vec sigma, delta_est, est_res, res;
  Eigen::VectorXi mode_est, sat;
};

constexpr int NONFINITE_MEASUREMENT = 100;

// Periods k0 <= k < k1 at t = k dtc: encoder readings q_a = q[idx_qa], qd_a = v[idx_a] (exact: no noise
// or quantisation), the controller step, the torques clipped to +-limit (no limit when empty), the log
// row, then the plant period (not after row k1 - 1 when last_is_final). Returns (rows logged, the
// controller's status at the row where it stopped (0 none), the plant's status (0 ok)).
std::tuple<int, int, int> run_periods(Controller& ctl, Plant& pl, double dtc, int k0, int k1, const Vec& limit,
                                      bool last_is_final, RunLog& log);

}  // namespace pctc
