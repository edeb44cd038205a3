// A 1 kHz control loop on parallel_ctc's C++ API, against the package's simulated plant (C++), with
// no Python: read the encoders, step (estimate + law), saturate, write the torques (docs/native-backend.md).
//
//   parallel-ctc export fivebar --native fivebar.pctc
//   cmake -S examples/cpp -B build -DCMAKE_PREFIX_PATH=$(parallel-ctc native-prefix) && cmake --build build
//   build/realtime_loop --robot fivebar.pctc --controller overconstraint_free --seconds 60
//   build/realtime_loop --robot fivebar.pctc --controller overconstraint_free --paper
//
// Prints one JSON object: the step times of controller + estimator (median_us, p99_us, p999_us,
// max_us), the heap allocations made inside the steps after construction (counted by the allocator
// replaced below: operator new/delete and malloc/free), the periods run and, with --paper, the outcome
// of the paper's experiment as parallel_ctc's simulate reports it (crossed, returned, max_error).
// With --paper, --seconds is optional (default the experiment's duration; a longer run holds the
// reference's end, as simulate's duration=). Without --paper the file's reference repeats (a cyclic
// run of S s). The loop keeps real time (clock_nanosleep to each period's start) unless --free-run;
// --log FILE writes the run as a CSV log
// (t [s], q:<joint>, tau:<joint> applied, qd:<joint>), the format `parallel-ctc replay` reads;
// --rt-priority P locks the memory and runs the loop at SCHED_FIFO priority P (root or CAP_SYS_NICE).
#include <parallel_ctc/realtime.hpp>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <new>
#include <string>
#include <sched.h>
#include <sys/mman.h>
#include <time.h>
#include <vector>

// ------------------------------------------------------------------ the counting allocator
// Every heap allocation of the process goes through these: the global operator new / delete (C++)
// and, with glibc, malloc and its family (C, and Eigen's aligned_malloc), forwarded to glibc's own
// allocator. They count while `counting` is set (around the steps only).
namespace {
std::atomic<bool> counting{false};
std::atomic<long> allocations{0};
inline void count() {
  if (counting.load(std::memory_order_relaxed)) allocations.fetch_add(1, std::memory_order_relaxed);
}
}  // namespace

#if defined(__GLIBC__)
extern "C" {
void* __libc_malloc(size_t);
void* __libc_calloc(size_t, size_t);
void* __libc_realloc(void*, size_t);
void* __libc_memalign(size_t, size_t);
void __libc_free(void*);
void* malloc(size_t n) { count(); return __libc_malloc(n); }
void* calloc(size_t k, size_t n) { count(); return __libc_calloc(k, n); }
void* realloc(void* p, size_t n) { count(); return __libc_realloc(p, n); }
void free(void* p) { __libc_free(p); }
void* memalign(size_t a, size_t n) { count(); return __libc_memalign(a, n); }
void* aligned_alloc(size_t a, size_t n) { count(); return __libc_memalign(a, n); }
int posix_memalign(void** out, size_t a, size_t n) {
  count();
  *out = __libc_memalign(a, n);
  return *out ? 0 : ENOMEM;
}
}
#define PCTC_RAW_MALLOC __libc_malloc
#define PCTC_RAW_MEMALIGN __libc_memalign
#define PCTC_RAW_FREE __libc_free
#else
#define PCTC_RAW_MALLOC std::malloc
#define PCTC_RAW_MEMALIGN(a, n) std::aligned_alloc(a, ((n) + (a) - 1) / (a) * (a))
#define PCTC_RAW_FREE std::free
#endif

void* operator new(std::size_t n) {
  count();
  if (void* p = PCTC_RAW_MALLOC(n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n) { return operator new(n); }
void* operator new(std::size_t n, const std::nothrow_t&) noexcept { count(); return PCTC_RAW_MALLOC(n ? n : 1); }
void* operator new[](std::size_t n, const std::nothrow_t&) noexcept { count(); return PCTC_RAW_MALLOC(n ? n : 1); }
void* operator new(std::size_t n, std::align_val_t a) {
  count();
  if (void* p = PCTC_RAW_MEMALIGN(std::size_t(a), n ? n : 1)) return p;
  throw std::bad_alloc();
}
void* operator new[](std::size_t n, std::align_val_t a) { return operator new(n, a); }
void operator delete(void* p) noexcept { PCTC_RAW_FREE(p); }
void operator delete[](void* p) noexcept { PCTC_RAW_FREE(p); }
void operator delete(void* p, std::size_t) noexcept { PCTC_RAW_FREE(p); }
void operator delete[](void* p, std::size_t) noexcept { PCTC_RAW_FREE(p); }
void operator delete(void* p, std::align_val_t) noexcept { PCTC_RAW_FREE(p); }
void operator delete[](void* p, std::align_val_t) noexcept { PCTC_RAW_FREE(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { PCTC_RAW_FREE(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { PCTC_RAW_FREE(p); }

namespace {

namespace pc = parallel_ctc;

struct Args {
  std::string robot, controller, log;
  double seconds = -1.0;
  int rt_priority = 0;  // > 0: SCHED_FIFO at this priority, memory locked (a real-time thread)
  bool paper = false, free_run = false;
};

[[noreturn]] void usage_error(const std::string& what) {
  std::fprintf(stderr, "realtime_loop: error: %s\n", what.c_str());
  std::fprintf(stderr, "usage: realtime_loop --robot FILE --controller NAME --seconds S [--paper] [--free-run] "
                       "[--log FILE] [--rt-priority P]\n");
  std::exit(2);
}

Args parse(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= argc) usage_error(k + " needs a value");
      return argv[++i];
    };
    if (k == "--robot") a.robot = value();
    else if (k == "--controller") a.controller = value();
    else if (k == "--log") a.log = value();
    else if (k == "--paper") a.paper = true;
    else if (k == "--free-run") a.free_run = true;
    else if (k == "--rt-priority") {
      const std::string v = value();
      char* end = nullptr;
      const long p = std::strtol(v.c_str(), &end, 10);
      if (end == v.c_str() || *end || p < 1 || p > 99) usage_error("--rt-priority '" + v + "': expected 1 to 99");
      a.rt_priority = int(p);
    }
    else if (k == "--seconds") {
      const std::string v = value();
      char* end = nullptr;
      a.seconds = std::strtod(v.c_str(), &end);
      if (end == v.c_str() || *end || !(a.seconds > 0 && a.seconds <= 86400))
        usage_error("--seconds '" + v + "': expected a duration in s, 0 < S <= 86400");
    } else usage_error("unknown argument '" + k + "'");
  }
  if (a.robot.empty()) usage_error("--robot FILE is required (parallel-ctc export ROBOT --native FILE)");
  if (a.controller.empty()) usage_error("--controller NAME is required (ctc, multi_model, overconstraint_free, overconstraint_eta)");
  if (!a.paper && a.seconds < 0) usage_error("--seconds S is required without --paper");
  return a;
}

double percentile(const std::vector<double>& sorted, double p) {
  const size_t k = std::min(sorted.size() - 1, size_t(std::ceil(p * double(sorted.size())) - 1));
  return sorted[k];
}

// the outcome of --paper as SimulationResult.summary computes it (crossed, returned, max_error)
struct Outcome {
  bool plant_crossed = false, crossed = false, returned = false;
  std::vector<int> modes;
  long mismatch = 0;
};

Outcome outcome(const pc::Robot& robot, const pc::Controller& ctl, int rows, bool failed, double dtc,
                const std::vector<double>& delta, const std::vector<int>& mode_est, const std::vector<double>& x) {
  const pc::Experiment& ex = robot.experiment();
  const int n = robot.n();
  const auto settings = robot.controller_settings(ctl.law());
  const double band = settings.alpha * settings.eps;
  Outcome o;
  for (int k = 0; k < rows; ++k) {
    const int m = delta[k] > 0 ? 1 : (delta[k] < 0 ? -1 : 0);
    if (m != 0 && (o.modes.empty() || o.modes.back() != m)) o.modes.push_back(m);
    if (std::abs(delta[k]) >= band && m != mode_est[k]) ++o.mismatch;
  }
  o.plant_crossed = !failed && o.modes == ex.desired_modes && o.modes.size() > 1;
  o.crossed = o.plant_crossed && o.mismatch == 0;
  const auto& rot = robot.platform_is_rotation();
  auto within = [&](const double* xa, const double* xb) {
    double em = 0.0, er = 0.0;
    for (int j = 0; j < n; ++j) (rot[j] ? er : em) += (xa[j] - xb[j]) * (xa[j] - xb[j]);
    return std::sqrt(em) <= ex.tolerance && std::sqrt(er) <= ex.angle_tolerance;
  };
  bool reached = true;
  for (size_t i = 0; i < ex.target_t.size(); ++i) {
    bool any = false;
    for (int k = 0; k < rows; ++k)
      if (std::abs(k * dtc - ex.target_t[i]) <= 0.02 && within(&x[size_t(k) * n], &ex.target_x[i * n])) any = true;
    reached = reached && any;
  }
  bool end_ok = false;
  if (rows > 0) {
    const auto& T = robot.reference().time;
    const double scale = 1.0 / (T[1] - T[0]);
    const long last = long(T.size()) - 1;
    const long ki = std::min(long(std::lround((rows - 1) * dtc * scale)), last);
    end_ok = within(&x[size_t(rows - 1) * n], &ex.x_desired[size_t(ki) * n]);
  }
  o.returned = o.crossed && reached && end_ok;
  return o;
}

void write_log(const std::string& path, const pc::Robot& robot, int rows, double dtc, const std::vector<double>& qa,
               const std::vector<double>& tau, const std::vector<double>& qda) {
  FILE* f = std::fopen(path.c_str(), "w");
  if (!f) {
    std::fprintf(stderr, "realtime_loop: error: cannot write --log '%s'\n", path.c_str());
    std::exit(2);
  }
  const int n = robot.n();
  const auto& pri = robot.actuated_is_prismatic();
  std::fprintf(f, "t [s]");
  for (int j = 0; j < n; ++j) std::fprintf(f, ",q:%s [%s]", robot.actuated_joints()[j].c_str(), pri[j] ? "m" : "rad");
  for (int j = 0; j < n; ++j) std::fprintf(f, ",tau:%s [%s]", robot.actuated_joints()[j].c_str(), pri[j] ? "N" : "N m");
  for (int j = 0; j < n; ++j)
    std::fprintf(f, ",qd:%s [%s]", robot.actuated_joints()[j].c_str(), pri[j] ? "m/s" : "rad/s");
  std::fprintf(f, "\n");
  for (int k = 0; k < rows; ++k) {
    std::fprintf(f, "%.17g", k * dtc);
    for (const auto* a : {&qa, &tau, &qda})
      for (int j = 0; j < n; ++j) std::fprintf(f, ",%.17g", (*a)[size_t(k) * n + j]);
    std::fprintf(f, "\n");
  }
  std::fclose(f);
}

// what a real-time thread does before its loop: lock the memory, take a SCHED_FIFO priority, touch
// the stack it will use (the steps' small matrices live there) so that no page fault comes later
void go_real_time(int priority) {
  if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0)
    usage_error(std::string("--rt-priority: mlockall failed (") + std::strerror(errno) + "): run with CAP_IPC_LOCK or as root");
  sched_param sp{};
  sp.sched_priority = priority;
  if (sched_setscheduler(0, SCHED_FIFO, &sp) != 0)
    usage_error(std::string("--rt-priority: SCHED_FIFO refused (") + std::strerror(errno) + "): run with CAP_SYS_NICE or as root");
}

void touch_stack() {
  volatile char buffer[1 << 20];
  for (size_t i = 0; i < sizeof(buffer); i += 4096) buffer[i] = 0;
}

// the loop's record: every buffer made before it starts
struct Run {
  explicit Run(int n, int rows)
      : qa(n), qda(n), tau(n), tau_a(n), step_us(rows), delta(rows), x(size_t(rows) * n), log_qa(size_t(rows) * n),
        log_tau(size_t(rows) * n), log_qda(size_t(rows) * n), mode_est(rows) {}
  std::vector<double> qa, qda, tau, tau_a, step_us, delta, x, log_qa, log_tau, log_qda;
  std::vector<int> mode_est;
  double max_error = 0.0;
  long overruns = 0, plant_allocations = 0;
  int done = 0;
  std::string failure;
};

// sleep to the next period's start (absolute); a late period restarts the schedule from now
void wait_next(timespec& next, long period_ns, long& overruns) {
  next.tv_nsec += period_ns;
  while (next.tv_nsec >= 1000000000L) {
    next.tv_nsec -= 1000000000L;
    ++next.tv_sec;
  }
  timespec now{};
  clock_gettime(CLOCK_MONOTONIC, &now);
  if (now.tv_sec > next.tv_sec || (now.tv_sec == next.tv_sec && now.tv_nsec > next.tv_nsec)) {
    ++overruns;  // the period's work (or the wake-up) was late
    next = now;
  } else {
    clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &next, nullptr);
  }
}

// the loop: read the encoders, step (timed, allocations counted), saturate, log, the plant's period
void loop(const Args& a, pc::Plant& plant, pc::Controller& ctl, int rows, double dtc, Run& r) {
  const int n = ctl.n();
  using clock = std::chrono::steady_clock;
  timespec next{};
  clock_gettime(CLOCK_MONOTONIC, &next);
  const long period_ns = long(std::lround(dtc * 1e9));
  for (int k = 0; k < rows; ++k) {
    const double t = k * dtc;
    plant.measure(r.qa.data(), r.qda.data());
    if (a.paper) {
      r.delta[k] = plant.delta();
      plant.platform(&r.x[size_t(k) * n]);
    }
    counting = true;
    const auto t0 = clock::now();
    const pc::Status s = ctl.step(t, r.qa, r.qda, r.tau);
    const auto t1 = clock::now();
    counting = false;
    r.step_us[k] = std::chrono::duration<double, std::micro>(t1 - t0).count();
    if (s != pc::Status::ok) {
      r.failure = std::string("controller stopped at t=") + std::to_string(t) + " s: " + pc::status_name(s) + ": " +
                  pc::status_message(s);
      return;
    }
    r.mode_est[k] = ctl.estimate().assembly_mode;
    for (int j = 0; j < n; ++j) r.max_error = std::max(r.max_error, std::abs(r.qa[j] - ctl.q_a_desired()[j]));
    ctl.saturate(r.tau.data(), r.tau_a.data());
    std::copy(r.qa.begin(), r.qa.end(), r.log_qa.begin() + long(k) * n);
    std::copy(r.tau_a.begin(), r.tau_a.end(), r.log_tau.begin() + long(k) * n);
    std::copy(r.qda.begin(), r.qda.end(), r.log_qda.begin() + long(k) * n);
    r.done = k + 1;
    if (a.paper && k == rows - 1) return;  // (the last row: no period after it, as simulate)
    const long before = allocations.load();
    counting = true;  // (the plant's allocations counted apart)
    const pc::Status ps = plant.period(r.tau_a.data(), r.tau_a.size());
    counting = false;
    r.plant_allocations += allocations.load() - before;
    allocations -= allocations.load() - before;
    if (ps != pc::Status::ok) {
      r.failure = std::string("plant stopped at t=") + std::to_string(t) + " s: " + pc::status_name(ps);
      return;
    }
    if (!a.free_run) wait_next(next, period_ns, r.overruns);
  }
}

void print_result(const Args& a, const pc::Robot& robot, const pc::Controller& ctl, double dtc, int rows, Run& r) {
  const int timed = std::min(rows, std::max(1, r.failure.empty() ? r.done : r.done + 1));
  std::vector<double> sorted(r.step_us.begin(), r.step_us.begin() + timed);
  std::sort(sorted.begin(), sorted.end());
  std::printf("{\"robot\": \"%s\", \"controller\": \"%s\", \"periods\": %d, \"control_period_s\": %g, "
              "\"median_us\": %.3f, \"p99_us\": %.3f, \"p999_us\": %.3f, \"max_us\": %.3f, \"allocations\": %ld, "
              "\"plant_allocations\": %ld, \"paced\": %s, \"overruns\": %ld, \"scheduler\": \"%s\"",
              robot.name().c_str(), a.controller.c_str(), r.done, dtc, percentile(sorted, 0.5), percentile(sorted, 0.99),
              percentile(sorted, 0.999), sorted.back(), allocations.load(), r.plant_allocations,
              a.free_run ? "false" : "true", r.overruns,
              a.rt_priority > 0 ? ("SCHED_FIFO " + std::to_string(a.rt_priority)).c_str() : "SCHED_OTHER");
  if (a.paper) {
    const Outcome o = outcome(robot, ctl, r.done, !r.failure.empty(), dtc, r.delta, r.mode_est, r.x);
    bool pri = robot.actuated_is_prismatic()[0], mixed = false;
    for (bool p : robot.actuated_is_prismatic()) mixed = mixed || p != pri;
    std::string modes;
    for (int m : o.modes) modes += (modes.empty() ? "" : ", ") + std::to_string(m);
    std::printf(", \"experiment\": \"%s\", \"crossed\": %s, \"plant_crossed\": %s, \"returned\": %s, "
                "\"assembly_modes\": [%s], \"estimator_mode_mismatch_steps\": %ld, \"max_error\": %.17g, "
                "\"max_error_unit\": \"%s\"",
                robot.experiment().name.c_str(), o.crossed ? "true" : "false", o.plant_crossed ? "true" : "false",
                o.returned ? "true" : "false", modes.c_str(), o.mismatch, r.max_error,
                mixed ? "rad|m" : (pri ? "m" : "rad"));
  }
  if (r.failure.empty()) std::printf(", \"failure\": null}\n");
  else std::printf(", \"failure\": \"%s\"}\n", r.failure.c_str());
}

}  // namespace

int main(int argc, char** argv) {
  const Args a = parse(argc, argv);
  std::string err;
  auto robot = pc::Robot::load(a.robot, &err);
  if (!robot) usage_error(err);
  if (a.paper && !robot->has_experiment()) usage_error("--paper: robot file '" + a.robot + "' holds no experiment");
  const double dtc = robot->experiment().control_period;
  pc::Reference ref = robot->reference();
  if (!a.paper) ref.period = ref.time.back() + dtc;  // the reference repeats
  auto ctl = pc::Controller::create(robot, a.controller, &err, nullptr, &ref);
  auto plant = pc::Plant::create(robot, &err);
  if (!ctl || !plant) usage_error(err);
  const double T = a.seconds > 0 ? a.seconds : robot->experiment().duration;
  const int rows = a.paper ? int(std::lround(T / dtc)) + 1 : int(std::lround(T / dtc));
  Run r(robot->n(), rows);
  if (a.rt_priority > 0) go_real_time(a.rt_priority);
  touch_stack();
  loop(a, *plant, *ctl, rows, dtc, r);
  print_result(a, *robot, *ctl, dtc, rows, r);
  if (!a.log.empty()) write_log(a.log, *robot, r.done, dtc, r.log_qa, r.log_tau, r.log_qda);
  return 0;
}
