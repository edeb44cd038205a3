// rt_thread: parallel_ctc's controller in a periodic SCHED_FIFO thread, the loop of a PREEMPT_RT
// machine (docs/hardware.md, "In a plain PREEMPT_RT thread"), with the package's C++ plant standing
// in for the drives behind read_encoders() and write_torques().
//
//   parallel-ctc export fivebar --native fivebar.pctc
//   cmake -S examples/cpp -B build -DCMAKE_PREFIX_PATH=$(parallel-ctc native-prefix) && cmake --build build
//   build/rt_thread --robot fivebar.pctc --controller overconstraint_free --seconds 2 [--priority 80] [--cpu 1]
//
// What a real-time thread needs, in the order it is done: the memory locked (mlockall), everything
// constructed before the loop, a thread created with its own stack (8 MB) and explicit scheduling
// (SCHED_FIFO at --priority; refused without root or CAP_SYS_NICE: the thread then runs as an
// ordinary one and the output says so), optionally pinned to a core (--cpu), its stack touched
// before the first period, absolute deadlines (clock_nanosleep TIMER_ABSTIME) and a late period
// restarting the schedule from now (counted as an overrun) rather than a burst of catch-up periods.
// Prints one JSON object: periods, overruns, the period's work (read, step, saturate, write) as
// median_us and max_us, scheduler, memory_locked, status (the controller's last status name) and
// plant_modes, the assembly modes the simulated robot went through (the sign of its delta).
// Exit status 0 (ran), 1 (the controller stopped: status names why), 2 (bad arguments).
#include <parallel_ctc/realtime.hpp>

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

namespace pc = parallel_ctc;

namespace {

// the robot's drives: here the package's simulated plant (on a robot, the fieldbus's process data)
struct Drives {
  pc::Plant* plant;
  std::vector<double> tau;
  void read_encoders(double* q_a, double* qd_a) const { plant->measure(q_a, qd_a); }
  void write_torques(const double* t) { std::copy(t, t + tau.size(), tau.begin()); }
};

struct Loop {
  pc::Controller* ctl;
  Drives* drives;
  long periods;
  long period_ns;
  // results
  long done = 0, overruns = 0;
  std::vector<double> work_us;
  std::vector<int> modes;  // the plant's assembly modes in the order visited (reserved: no allocation)
  pc::Status status = pc::Status::ok;
};

double seconds(const timespec& a, const timespec& b) { return double(b.tv_sec - a.tv_sec) + 1e-9 * double(b.tv_nsec - a.tv_nsec); }

void* run(void* arg) {
  Loop& L = *static_cast<Loop*>(arg);
  volatile char touch[1 << 20];  // the stack a step uses, faulted in now (not in the first periods)
  for (size_t i = 0; i < sizeof(touch); i += 4096) touch[i] = 0;
  const int n = L.ctl->n();
  std::vector<double> q_a(n), qd_a(n), tau(n), tau_out(n);  // every buffer before the loop
  timespec start{}, next{}, now{}, t0{}, t1{};
  clock_gettime(CLOCK_MONOTONIC, &start);
  next = start;
  for (long k = 0; k < L.periods; ++k) {
    clock_gettime(CLOCK_MONOTONIC, &t0);
    L.drives->read_encoders(q_a.data(), qd_a.data());
    // the time of the reading (a late period reads the reference at the instant it really runs)
    const pc::Status s = L.ctl->step(seconds(start, t0), q_a, qd_a, tau);  // tau: the safe output unless ok
    L.ctl->saturate(tau.data(), tau_out.data());
    L.drives->write_torques(tau_out.data());
    clock_gettime(CLOCK_MONOTONIC, &t1);
    L.work_us[size_t(k)] = 1e6 * seconds(t0, t1);
    L.done = k + 1;
    L.status = s;
    if (s != pc::Status::ok) break;  // the drives hold the safe output; stopping is the caller's decision
    L.drives->plant->period(L.drives->tau.data(), L.drives->tau.size());  // (the simulated robot moves)
    const double d = L.drives->plant->delta();
    const int mode = d > 0 ? 1 : (d < 0 ? -1 : 0);
    if (mode && (L.modes.empty() || L.modes.back() != mode) && L.modes.size() < L.modes.capacity())
      L.modes.push_back(mode);
    next.tv_nsec += L.period_ns;
    while (next.tv_nsec >= 1000000000L) {
      next.tv_nsec -= 1000000000L;
      ++next.tv_sec;
    }
    clock_gettime(CLOCK_MONOTONIC, &now);
    if (seconds(next, now) > 0) {
      ++L.overruns;
      next = now;
    } else {
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
    }
  }
  return nullptr;
}

[[noreturn]] void usage(const std::string& why) {
  std::fprintf(stderr, "rt_thread: error: %s\nusage: rt_thread --robot FILE --controller NAME [--seconds S] "
                       "[--priority P] [--cpu C]\n", why.c_str());
  std::exit(2);
}

double number(const char* v, const char* flag, double lo, double hi, const char* unit) {
  char* end = nullptr;
  const double x = std::strtod(v, &end);
  if (end == v || *end || !(x >= lo && x <= hi)) {
    char why[160];
    std::snprintf(why, sizeof(why), "%s '%s': expected a number in [%g, %g] %s", flag, v, lo, hi, unit);
    usage(why);
  }
  return x;
}

int integer(const char* v, const char* flag, long lo, long hi, const char* what) {
  char* end = nullptr;
  const long x = std::strtol(v, &end, 10);
  if (end == v || *end || x < lo || x > hi) {
    char why[160];
    std::snprintf(why, sizeof(why), "%s '%s': expected an integer %s from %ld to %ld", flag, v, what, lo, hi);
    usage(why);
  }
  return int(x);
}

}  // namespace

int main(int argc, char** argv) {
  std::string robot_file, law;
  double secs = 1.0;
  int priority = 80, cpu = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) usage(k + " needs a value");
    const char* v = argv[++i];
    if (k == "--robot") robot_file = v;
    else if (k == "--controller") law = v;
    else if (k == "--seconds") secs = number(v, "--seconds", 1e-3, 86400.0, "s");
    else if (k == "--priority") priority = integer(v, "--priority", 1, 99, "(SCHED_FIFO priority)");
    else if (k == "--cpu") cpu = integer(v, "--cpu", 0, std::max(0L, sysconf(_SC_NPROCESSORS_ONLN) - 1), "(a core of this machine)");
    else usage("unknown argument '" + k + "'");
  }
  if (robot_file.empty() || law.empty()) usage("--robot FILE and --controller NAME are required");
  // 1. the memory locked: no page fault in the loop (refused without CAP_IPC_LOCK: said in the output)
  const bool locked = mlockall(MCL_CURRENT | MCL_FUTURE) == 0;
  // 2. everything constructed before the loop
  std::string err;
  auto robot = pc::Robot::load(robot_file, &err);
  if (!robot) usage(err);
  auto ctl = pc::Controller::create(robot, law, &err);
  auto plant = pc::Plant::create(robot, &err);
  if (!ctl || !plant) usage(err);
  ctl->reset();
  plant->reset();
  Drives drives{plant.get(), std::vector<double>(size_t(robot->n()), 0.0)};
  const double dt = robot->has_experiment() ? robot->experiment().control_period : 1e-3;
  Loop loop{ctl.get(), &drives, std::max(1L, long(secs / dt + 0.5)), long(dt * 1e9 + 0.5)};
  loop.work_us.assign(size_t(loop.periods), 0.0);
  loop.modes.reserve(64);
  const double d0 = plant->delta();
  if (d0 != 0) loop.modes.push_back(d0 > 0 ? 1 : -1);
  // 3. the thread: its own stack, explicit SCHED_FIFO at the priority, optionally one core
  pthread_attr_t attr;
  pthread_attr_init(&attr);
  pthread_attr_setstacksize(&attr, 8u << 20);  // 8 MB: well above the ~1.1 MB a step of the built-in robots needs
  pthread_attr_setinheritsched(&attr, PTHREAD_EXPLICIT_SCHED);
  pthread_attr_setschedpolicy(&attr, SCHED_FIFO);
  sched_param prio{};
  prio.sched_priority = priority;
  pthread_attr_setschedparam(&attr, &prio);
  if (cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(cpu, &set);
    pthread_attr_setaffinity_np(&attr, sizeof(set), &set);
  }
  std::string scheduler = "SCHED_FIFO " + std::to_string(priority);
  pthread_t th;
  int rc = pthread_create(&th, &attr, run, &loop);
  if (rc == EPERM) {  // not allowed to raise the priority: an ordinary thread (not for a robot)
    scheduler = "SCHED_OTHER (SCHED_FIFO refused: run as root or with CAP_SYS_NICE)";
    pthread_attr_setinheritsched(&attr, PTHREAD_INHERIT_SCHED);
    rc = pthread_create(&th, &attr, run, &loop);
  }
  if (rc != 0) usage(std::string("pthread_create: ") + std::strerror(rc));
  pthread_join(th, nullptr);
  pthread_attr_destroy(&attr);
  std::vector<double> w(loop.work_us.begin(), loop.work_us.begin() + loop.done);
  std::sort(w.begin(), w.end());
  const double median = w.empty() ? 0.0 : w[w.size() / 2], worst = w.empty() ? 0.0 : w.back();
  std::string modes;
  for (int m : loop.modes) modes += (modes.empty() ? "" : ", ") + std::to_string(m);
  std::printf("{\"robot\": \"%s\", \"controller\": \"%s\", \"periods\": %ld, \"overruns\": %ld, \"median_us\": %.3f, "
              "\"max_us\": %.3f, \"scheduler\": \"%s\", \"memory_locked\": %s, \"status\": \"%s\", "
              "\"plant_modes\": [%s]}\n",
              robot->name().c_str(), law.c_str(), loop.done, loop.overruns, median, worst, scheduler.c_str(),
              locked ? "true" : "false", pc::status_name(loop.status), modes.c_str());
  return loop.status == pc::Status::ok ? 0 : 1;
}
