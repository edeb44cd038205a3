// The C++ API's bad-input contract, printed as one JSON object per line for
// tests/test_native_realtime.py: check_api ROBOT_FILE OTHER_VERSION_FILE DAMAGED_FILE
#include <parallel_ctc/realtime.hpp>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

namespace pc = parallel_ctc;
#ifndef OFFSET
#define OFFSET 2.5
#endif

namespace {
void line(const std::string& what, pc::Status s, const std::vector<double>& tau) {
  std::printf("{\"case\": \"%s\", \"status\": \"%s\", \"code\": %d, \"tau\": [", what.c_str(), pc::status_name(s),
              int(s));
  for (size_t i = 0; i < tau.size(); ++i) std::printf("%s%.17g", i ? ", " : "", tau[i]);
  std::printf("]}\n");
}

void load_error(const std::string& what, const std::string& path) {
  std::string err;
  auto r = pc::Robot::load(path, &err);
  std::string e;
  for (char c : err) e += (c == '"' || c == '\\') ? '\'' : c;
  std::printf("{\"case\": \"%s\", \"loaded\": %s, \"error\": \"%s\"}\n", what.c_str(), r ? "true" : "false", e.c_str());
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 4) return 2;
  std::string err;
  auto robot = pc::Robot::load(argv[1], &err);
  if (!robot) {
    std::printf("{\"case\": \"load\", \"error\": \"%s\"}\n", err.c_str());
    return 1;
  }
  const int n = robot->n();
  const double nan = std::numeric_limits<double>::quiet_NaN();
  auto ctl = pc::Controller::create(robot, "overconstraint_free", &err);
  auto plant = pc::Plant::create(robot, &err);
  std::vector<double> qa(n), qda(n), tau(n, 0.0), sentinel(n, 123.0);
  plant->measure(qa.data(), qda.data());
  // a good step, then every bad input: the safe output (zero torque) and a status naming the argument
  pc::Status s = ctl->step(0.0, qa, qda, tau);
  line("good", s, tau);
  const std::vector<double> good = tau;
  std::vector<double> short_qa(n - 1, 0.0);
  tau = sentinel;
  line("short_q_a", ctl->step(0.001, short_qa, qda, tau), tau);
  tau = sentinel;
  line("short_qd_a", ctl->step(0.001, qa, short_qa, tau), tau);
  std::vector<double> short_tau(n - 1, 123.0);
  line("short_tau", ctl->step(0.001, qa, qda, short_tau), short_tau);
  std::vector<double> bad = qa;
  bad[0] = nan;
  tau = sentinel;
  line("nan_q_a", ctl->step(0.001, bad, qda, tau), tau);
  bad = qda;
  bad[n - 1] = std::numeric_limits<double>::infinity();
  tau = sentinel;
  line("inf_qd_a", ctl->step(0.001, qa, bad, tau), tau);
  tau = sentinel;
  line("nan_t", ctl->step(nan, qa, qda, tau), tau);
  tau = sentinel;
  line("time_backwards", ctl->step(-0.5, qa, qda, tau), tau);
  // the state was untouched: the next good step gives the same torque as a fresh controller's
  auto fresh = pc::Controller::create(robot, "overconstraint_free", &err);
  std::vector<double> t1(n), t2(n);
  fresh->step(0.0, qa, qda, t2);
  fresh->step(0.001, qa, qda, t2);
  line("after_bad", ctl->step(0.001, qa, qda, t1), t1);
  line("fresh", pc::Status::ok, t2);
  // SafeOutput::hold: the last good torque
  ctl->set_safe_output(pc::SafeOutput::hold);
  bad = qa;
  bad[0] = nan;
  tau = sentinel;
  line("hold_nan_q_a", ctl->step(0.002, bad, qda, tau), tau);
  // encoders that fit no closed configuration: the estimator's status, zero torque
  ctl->set_safe_output(pc::SafeOutput::zero);
  bad = qa;
  for (int j = 0; j < n; ++j) bad[j] += (j % 2 ? -1.0 : 1.0) * OFFSET;
  tau = sentinel;
  line("inconsistent", ctl->step(0.003, bad, qda, tau), tau);
  // the plant: a non-finite or wrongly sized torque
  std::vector<double> pt(n, 0.0);
  pt[0] = nan;
  line("plant_nan_tau", plant->period(pt.data(), pt.size()), {});
  line("plant_short_tau", plant->period(pt.data(), pt.size() - 1), {});
  // the estimator alone
  auto est = pc::Estimator::create(robot, &err);
  pc::Estimate e;
  s = est->estimate(0.0, qa, qda, &e);
  line("estimator_good", s, {e.delta});
  s = est->estimate(0.001, short_qa, qda, &e);
  line("estimator_short", s, {e.delta});
  // construction errors: one line each
  const bool created = pc::Controller::create(robot, "pid", &err) != nullptr;
  std::printf("{\"case\": \"unknown_law\", \"created\": %s, \"error\": \"%s\"}\n", created ? "true" : "false",
              err.c_str());
  load_error("missing_file", "/nonexistent/robot.pctc");
  load_error("other_version", argv[2]);
  load_error("damaged", argv[3]);
  return 0;
}
