// The C++ Estimator alone over a run log, for tests/test_native_realtime.py:
//   stream_estimate ROBOT_FILE LOG_CSV Q0_CSV
// LOG_CSV: a header line, then t, q_a (n values), qd_a (n values) per line; Q0_CSV: one line of nq
// values, the closed configuration to start from. Prints per sample: t, assembly mode, delta,
// observed, then the estimated configuration q (nq), comma-separated, 17 digits.
#include <parallel_ctc/realtime.hpp>

#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace pc = parallel_ctc;

static std::vector<double> numbers(const std::string& line) {
  std::vector<double> out;
  std::stringstream ss(line);
  std::string cell;
  while (std::getline(ss, cell, ',')) out.push_back(std::stod(cell));
  return out;
}

int main(int argc, char** argv) {
  if (argc != 4) return 2;
  std::string err;
  auto robot = pc::Robot::load(argv[1], &err);
  if (!robot) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  auto est = pc::Estimator::create(robot, &err);
  if (!est) {
    std::fprintf(stderr, "%s\n", err.c_str());
    return 1;
  }
  std::ifstream q0f(argv[3]);
  std::string line;
  std::getline(q0f, line);
  const std::vector<double> q0 = numbers(line);
  if (est->reset(q0.data(), q0.size()) != pc::Status::ok) return 3;
  std::ifstream log(argv[2]);
  std::getline(log, line);  // header
  const int n = robot->n(), nq = int(q0.size());
  pc::Estimate e;
  while (std::getline(log, line)) {
    const std::vector<double> row = numbers(line);
    if (int(row.size()) != 1 + 2 * n) return 4;
    const pc::Status s = est->estimate(row[0], row.data() + 1, n, row.data() + 1 + n, n, &e);
    if (s != pc::Status::ok) {
      std::fprintf(stderr, "t = %.9g: %s\n", row[0], pc::status_name(s));
      return 5;
    }
    std::printf("%.17g,%d,%.17g,%.17g", row[0], e.assembly_mode, e.delta, e.observed);
    for (int i = 0; i < nq; ++i) std::printf(",%.17g", e.q[i]);
    std::printf("\n");
  }
  return 0;
}
