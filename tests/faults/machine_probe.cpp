// vh-machine-probe: how late this machine wakes a thread that does nothing, beside the
// services of a soak run (tests/faults/README.md, "Soak"). It is part of no service.
//
// One probe thread per CPU the process may run on (pinned; --unpinned: one thread, free to
// migrate), each SCHED_FIFO --priority (default bus::kLoopThreadPriority, the physics
// loop's) and mlockall with --realtime when permitted (bus::EnableRealtime, as the services'
// --realtime), sleeping to absolute --period-us boundaries on CLOCK_MONOTONIC
// (clock_nanosleep TIMER_ABSTIME) and doing nothing else but note how late each wake-up
// is: a histogram (10 us bins), counts of 0.5 and 1 ms or later, the maximum, and every
// wake-up --record-us or later with its time. A boundary passed while stalled is skipped (and
// counted in periods), as bus::RateLoop does. A sampler thread (SCHED_OTHER) reads, at
// start, every second and at the end, the kernel's steal time (/proc/stat, per CPU and
// total) and each probe thread's involuntary context switches and run-queue delay
// (/proc/self/task/TID/status, .../schedstat), and prints
//
//   probe T periods P wakes W late_500us A late_1ms B max_late_us M steal_ticks S
//         run_delay_us R nivcsw V
//
// (T: CLOCK_MONOTONIC [s]; counts since the start, all threads). At the end (--seconds, or
// SIGINT/SIGTERM) it writes --json FILE (fields in tests/faults/README.md).
#include <pthread.h>
#include <sched.h>
#include <sys/syscall.h>
#include <time.h>
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "vh/bus/rate_loop.h"

namespace {

using vh::bus::MonotonicNs;

constexpr int kBinUs = 10;
constexpr int kBins = 10001;  // 0 .. 100 ms in 10 us bins, the last one: everything above

struct Stall {
  std::int64_t t_ns;     // the late wake-up, CLOCK_MONOTONIC
  std::int64_t late_ns;  // after its boundary
};

// One probe thread's record. Counters are atomics (the sampler reads them live); the
// histogram and the stalls are read after the thread is joined.
struct ProbeThread {
  int cpu = -1;  // pinned to; -1: not pinned
  std::atomic<long> tid{0};
  bool realtime_active = false;
  std::string realtime_error;
  std::atomic<std::uint64_t> periods{0}, wakes{0}, late_500us{0}, late_1ms{0}, max_late_us{0};
  std::atomic<std::uint64_t> stalls_n{0}, stalls_dropped{0};
  std::vector<std::uint64_t> histogram = std::vector<std::uint64_t>(kBins, 0);
  std::vector<Stall> stalls;
  std::thread thread;
};

struct Options {
  double seconds = 60.0;
  int period_us = 1000;
  int record_us = 500;
  bool realtime = false;
  int priority = vh::bus::kLoopThreadPriority;
  bool unpinned = false;
  std::size_t max_stalls = 200000;
};

// The probe loop: nothing but the sleep and the bookkeeping of how late it woke.
void RunProbe(ProbeThread& p, const Options& o, std::int64_t start_ns, std::int64_t end_ns,
              std::atomic<int>& ready) {
  p.tid.store(static_cast<long>(syscall(SYS_gettid)), std::memory_order_relaxed);
  if (p.cpu >= 0) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(p.cpu, &set);
    pthread_setaffinity_np(pthread_self(), sizeof(set), &set);
  }
  if (o.realtime) {
    const vh::bus::RealtimeResult r = vh::bus::EnableRealtime(o.priority);
    p.realtime_active = r.active;
    p.realtime_error = r.error;
  }
  ready.fetch_add(1);
  const std::int64_t period = std::int64_t(o.period_us) * 1000;
  std::int64_t next = start_ns + period;
  while (!vh::bus::StopRequested() && next <= end_ns) {
    timespec ts{time_t(next / 1000000000), long(next % 1000000000)};
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
      if (vh::bus::StopRequested()) return;
    }
    const std::int64_t now = MonotonicNs();
    const std::int64_t late = now - next;
    // Boundaries passed while this thread could not run: skipped, but periods of the run.
    const std::int64_t passed = late >= period ? late / period + 1 : 1;
    p.periods.fetch_add(std::uint64_t(passed), std::memory_order_relaxed);
    p.wakes.fetch_add(1, std::memory_order_relaxed);
    next += passed * period;
    const std::int64_t late_us = std::max<std::int64_t>(late, 0) / 1000;
    ++p.histogram[std::min<std::int64_t>(kBins - 1, late_us / kBinUs)];
    if (late_us >= 500) p.late_500us.fetch_add(1, std::memory_order_relaxed);
    if (late_us >= 1000) p.late_1ms.fetch_add(1, std::memory_order_relaxed);
    if (std::uint64_t(late_us) > p.max_late_us.load(std::memory_order_relaxed))
      p.max_late_us.store(std::uint64_t(late_us), std::memory_order_relaxed);
    if (late_us >= o.record_us) {
      const std::uint64_t n = p.stalls_n.load(std::memory_order_relaxed);
      if (n < p.stalls.size()) {
        p.stalls[n] = Stall{now, late};
        p.stalls_n.store(n + 1, std::memory_order_relaxed);
      } else {
        p.stalls_dropped.fetch_add(1, std::memory_order_relaxed);
      }
    }
  }
}

// /proc/stat: steal ticks (USER_HZ) of "cpu" (the total) and of each "cpuN".
std::vector<std::pair<std::string, std::uint64_t>> ReadSteal() {
  std::vector<std::pair<std::string, std::uint64_t>> out;
  std::ifstream f("/proc/stat");
  std::string line;
  while (std::getline(f, line)) {
    if (line.rfind("cpu", 0) != 0) break;
    std::istringstream in(line);
    std::string name;
    std::uint64_t v[8] = {};  // user nice system idle iowait irq softirq steal
    in >> name;
    for (auto& x : v) in >> x;
    out.emplace_back(name, v[7]);
  }
  return out;
}

std::uint64_t TotalSteal(const std::vector<std::pair<std::string, std::uint64_t>>& s) {
  return s.empty() ? 0 : s.front().second;  // the "cpu" line comes first
}

struct TaskStat {
  std::uint64_t nivcsw = 0, nvcsw = 0, run_delay_ns = 0;
};

// False when the thread is gone (then *t is left as it was: its last reading).
bool ReadTask(long tid, TaskStat* out) {
  TaskStat t;
  std::ifstream st("/proc/self/task/" + std::to_string(tid) + "/status");
  if (!st) return false;
  std::string line;
  while (std::getline(st, line)) {
    if (line.rfind("nonvoluntary_ctxt_switches:", 0) == 0)
      t.nivcsw = std::stoull(line.substr(line.find(':') + 1));
    else if (line.rfind("voluntary_ctxt_switches:", 0) == 0)
      t.nvcsw = std::stoull(line.substr(line.find(':') + 1));
  }
  // schedstat: time on the CPU, time waiting on a run queue [ns], timeslices
  std::ifstream ss("/proc/self/task/" + std::to_string(tid) + "/schedstat");
  std::uint64_t on_cpu = 0;
  ss >> on_cpu >> t.run_delay_ns;
  *out = t;
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "vh-machine-probe: how late this machine wakes an idle 1 kHz thread "
      "(tests/faults/README.md, Soak)"};
  Options o;
  std::string json_path;
  app.add_option("--seconds", o.seconds, "how long to probe [s]")->check(CLI::Range(0.1, 86400.0));
  app.add_option("--period-us", o.period_us, "probe period [us]")->check(CLI::Range(100, 100000));
  app.add_option("--record-us", o.record_us, "record every wake-up later than this [us]")
      ->check(CLI::Range(10, 1000000));
  app.add_flag("--realtime", o.realtime,
               "SCHED_FIFO --priority and mlockall when permitted (as the services' --realtime)");
  app.add_option("--priority", o.priority, "SCHED_FIFO priority with --realtime")
      ->check(CLI::Range(1, 99));
  app.add_flag("--unpinned", o.unpinned, "one probe thread, not pinned (default: one per CPU)");
  app.add_option("--max-stalls", o.max_stalls,
                 "recorded wake-ups kept per thread (the rest counted)")
      ->check(CLI::Range(1, 10000000));
  app.add_option("--json", json_path, "write the results here at the end");
  CLI11_PARSE(app, argc, argv);
  vh::bus::InstallStopSignalHandlers();

  std::vector<int> cpus;
  if (o.unpinned) {
    cpus.push_back(-1);
  } else {
    cpu_set_t set;
    CPU_ZERO(&set);
    sched_getaffinity(0, sizeof(set), &set);
    for (int c = 0; c < CPU_SETSIZE; ++c)
      if (CPU_ISSET(c, &set)) cpus.push_back(c);
  }
  std::vector<std::unique_ptr<ProbeThread>> probes;
  for (int c : cpus) {
    auto p = std::make_unique<ProbeThread>();
    p->cpu = c;
    p->stalls.resize(o.max_stalls);  // allocated (and touched) before the probe runs
    probes.push_back(std::move(p));
  }
  const long hz = sysconf(_SC_CLK_TCK);
  const auto steal_start = ReadSteal();
  // The first boundary a little after the threads exist, so every thread's periods count
  // from the same start.
  const std::int64_t start_ns = MonotonicNs() + 20'000'000;
  const std::int64_t end_ns = start_ns + std::int64_t(o.seconds * 1e9);
  std::atomic<int> ready{0};
  for (auto& p : probes)
    p->thread =
        std::thread(RunProbe, std::ref(*p), std::cref(o), start_ns, end_ns, std::ref(ready));
  while (ready.load() < int(probes.size()))
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::vector<TaskStat> task_start(probes.size()), task_now(probes.size());
  for (std::size_t i = 0; i < probes.size(); ++i) ReadTask(probes[i]->tid.load(), &task_start[i]);
  task_now = task_start;

  // Sampler: this (main) thread, SCHED_OTHER, once a second.
  nlohmann::json timeline = nlohmann::json::array();
  auto sample = [&] {
    std::uint64_t periods = 0, wakes = 0, a = 0, b = 0, mx = 0, delay = 0, nivcsw = 0;
    for (std::size_t i = 0; i < probes.size(); ++i) {
      const ProbeThread& p = *probes[i];
      periods += p.periods.load();
      wakes += p.wakes.load();
      a += p.late_500us.load();
      b += p.late_1ms.load();
      mx = std::max<std::uint64_t>(mx, p.max_late_us.load());
      ReadTask(p.tid.load(), &task_now[i]);
      const TaskStat& t = task_now[i];
      delay += (t.run_delay_ns - std::min(t.run_delay_ns, task_start[i].run_delay_ns)) / 1000;
      nivcsw += t.nivcsw - std::min(t.nivcsw, task_start[i].nivcsw);
    }
    const std::uint64_t steal = TotalSteal(ReadSteal()) - TotalSteal(steal_start);
    const double t = double(MonotonicNs()) * 1e-9;
    std::printf(
        "probe %.3f periods %llu wakes %llu late_500us %llu late_1ms %llu max_late_us %llu "
        "steal_ticks %llu run_delay_us %llu nivcsw %llu\n",
        t, (unsigned long long)periods, (unsigned long long)wakes, (unsigned long long)a,
        (unsigned long long)b, (unsigned long long)mx, (unsigned long long)steal,
        (unsigned long long)delay, (unsigned long long)nivcsw);
    std::fflush(stdout);
    timeline.push_back({t, periods, a, b, steal, delay, nivcsw});
  };
  sample();
  std::int64_t next_sample = start_ns + 1'000'000'000;
  while (!vh::bus::StopRequested() && MonotonicNs() < end_ns) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    if (MonotonicNs() >= next_sample) {
      next_sample += 1'000'000'000;
      sample();
    }
  }
  // The probes see the stop flag at their next wake-up; an end by --seconds stops them at
  // end_ns. Either way they are done within a period (or a stall) of now.
  const std::int64_t stop_ns = std::min(MonotonicNs(), end_ns);
  sample();  // the threads' last readings, while they still exist
  for (auto& p : probes) p->thread.join();
  const std::vector<TaskStat>& task_end = task_now;
  const auto steal_end = ReadSteal();

  nlohmann::json res;
  res["period_us"] = o.period_us;
  res["record_us"] = o.record_us;
  res["realtime_requested"] = o.realtime;
  res["priority"] = o.realtime ? o.priority : 0;
  res["pinned"] = !o.unpinned;
  res["t_start_s"] = double(start_ns) * 1e-9;
  res["t_end_s"] = double(stop_ns) * 1e-9;
  res["seconds"] = double(stop_ns - start_ns) * 1e-9;
  std::vector<std::uint64_t> hist(kBins, 0);
  nlohmann::json threads = nlohmann::json::array(), stalls = nlohmann::json::array();
  std::uint64_t periods = 0, wakes = 0, dropped = 0;
  for (std::size_t i = 0; i < probes.size(); ++i) {
    const ProbeThread& p = *probes[i];
    for (int b = 0; b < kBins; ++b) hist[b] += p.histogram[b];
    for (std::uint64_t k = 0; k < p.stalls_n.load(); ++k)
      stalls.push_back(
          {double(p.stalls[k].t_ns) * 1e-9, double(p.stalls[k].late_ns) * 1e-3, p.cpu});
    periods += p.periods.load();
    wakes += p.wakes.load();
    dropped += p.stalls_dropped.load();
    threads.push_back(
        {{"cpu", p.cpu},
         {"realtime_active", p.realtime_active},
         {"realtime_error", p.realtime_error},
         {"periods", p.periods.load()},
         {"wakes", p.wakes.load()},
         {"late_500us", p.late_500us.load()},
         {"late_1ms", p.late_1ms.load()},
         {"max_late_us", p.max_late_us.load()},
         {"stalls_recorded", p.stalls_n.load()},
         {"stalls_dropped", p.stalls_dropped.load()},
         {"nivcsw", task_end[i].nivcsw - task_start[i].nivcsw},
         {"nvcsw", task_end[i].nvcsw - task_start[i].nvcsw},
         {"run_delay_us", (task_end[i].run_delay_ns - task_start[i].run_delay_ns) / 1000}});
  }
  std::sort(stalls.begin(), stalls.end(),
            [](const nlohmann::json& a, const nlohmann::json& b) { return a[0] < b[0]; });
  res["threads"] = threads;
  res["periods"] = periods;
  res["wakes"] = wakes;
  res["stalls_dropped"] = dropped;
  // Wake-ups at least this late [us], from the histogram (10 us bins; the thresholds are
  // bin edges, so these are exact).
  nlohmann::json over;
  for (int thr_us : {500, 1000, 2000, 5000, 10000, 20000}) {
    std::uint64_t n = 0;
    for (int b = thr_us / kBinUs; b < kBins; ++b) n += hist[b];
    over[std::to_string(thr_us)] = n;
  }
  res["late_at_least_us"] = over;
  std::uint64_t mx = 0;
  for (auto& p : probes) mx = std::max<std::uint64_t>(mx, p->max_late_us.load());
  res["max_late_us"] = mx;
  nlohmann::json h = nlohmann::json::array();
  for (int b = 0; b < kBins; ++b)
    if (hist[b]) h.push_back({b * kBinUs, hist[b]});
  res["histogram"] = {{"bin_us", kBinUs}, {"bins", h}};
  nlohmann::json steal;
  steal["user_hz"] = hz;
  for (std::size_t i = 0; i < steal_start.size() && i < steal_end.size(); ++i)
    steal["ms"][steal_start[i].first] =
        1000.0 * double(steal_end[i].second - steal_start[i].second) / double(hz);
  res["steal"] = steal;
  res["stalls"] = stalls;
  res["timeline_columns"] = {"t_s",         "periods",      "late_500us", "late_1ms",
                             "steal_ticks", "run_delay_us", "nivcsw"};
  res["timeline"] = timeline;
  if (!json_path.empty()) {
    std::ofstream f(json_path);
    f << res.dump(1) << "\n";
    if (!f) {
      std::fprintf(stderr, "vh-machine-probe: cannot write %s\n", json_path.c_str());
      return 1;
    }
  }
  std::printf("done periods %llu wakes %llu late_500us %llu late_1ms %llu max_late_us %llu\n",
              (unsigned long long)periods, (unsigned long long)wakes,
              (unsigned long long)over["500"].get<std::uint64_t>(),
              (unsigned long long)over["1000"].get<std::uint64_t>(), (unsigned long long)mx);
  return 0;
}
