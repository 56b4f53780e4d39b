// Fixed-rate loop and the process-wide stop flag.
#include "vh/bus/rate_loop.h"

#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>
#include <time.h>

#include <spdlog/spdlog.h>

#include <cerrno>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>

namespace vh::bus {
namespace {

volatile sig_atomic_t g_stop = 0;
std::atomic<bool> g_stop_atomic{false};
volatile sig_atomic_t g_handlers_installed = 0;

void OnSignal(int sig) {
  if (g_stop) {
    // Second signal while stopping: fall back to the default action.
    signal(sig, SIG_DFL);
    raise(sig);
    return;
  }
  g_stop = 1;
  g_stop_atomic.store(true, std::memory_order_relaxed);
}

}  // namespace

void InstallStopSignalHandlers() {
  if (g_handlers_installed) return;
  struct sigaction sa;
  std::memset(&sa, 0, sizeof(sa));
  sa.sa_handler = OnSignal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: blocking calls return EINTR so loops can notice
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
  g_handlers_installed = 1;
}

bool StopRequested() noexcept { return g_stop != 0 || g_stop_atomic.load(std::memory_order_relaxed); }
void RequestStop() noexcept {
  g_stop_atomic.store(true, std::memory_order_relaxed);
  g_stop = 1;
}
void ResetStopFlag() noexcept {
  g_stop = 0;
  g_stop_atomic.store(false, std::memory_order_relaxed);
}

std::int64_t MonotonicNs() noexcept {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

std::int64_t WallNs() noexcept {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return std::int64_t(ts.tv_sec) * 1000000000 + ts.tv_nsec;
}

RealtimeResult EnableRealtime(int priority) {
  if (priority < 1 || priority > 99)
    throw std::invalid_argument("realtime: priority " + std::to_string(priority) +
                                " is outside [1, 99]");
  RealtimeResult r;
  sched_param sp{};
  sp.sched_priority = priority;
  const int rc = pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp);
  if (rc != 0) {
    r.error = std::string("SCHED_FIFO: ") + std::strerror(rc);
  } else if (mlockall(MCL_CURRENT | MCL_FUTURE) != 0) {
    r.error = std::string("mlockall: ") + std::strerror(errno);
    r.active = true;  // the scheduling part worked
  } else {
    r.active = true;
  }
  return r;
}

RateLoop::RateLoop(const RateLoopOptions& o) {
  if (!(o.rate_hz > 0.0 && o.rate_hz <= 100000.0))
    throw std::invalid_argument("RateLoop: rate_hz " + std::to_string(o.rate_hz) +
                                " is outside (0, 100000]");
  if (o.realtime && (o.priority < 1 || o.priority > 99))
    throw std::invalid_argument("RateLoop: priority " + std::to_string(o.priority) +
                                " is outside [1, 99]");
  period_ns_ = std::int64_t(1e9 / o.rate_hz + 0.5);
  if (o.realtime) {
    const RealtimeResult r = EnableRealtime(o.priority);
    realtime_active_ = r.active;
    realtime_error_ = r.error;
  }
  next_ns_ = MonotonicNs() + period_ns_;
}

bool RateLoop::WaitNext() noexcept {
  if (StopRequested()) return false;
  std::int64_t now = MonotonicNs();
  if (last_wake_ns_ != 0) {
    const std::int64_t work = now - last_wake_ns_;
    const auto us = static_cast<std::uint64_t>(work / 1000);
    if (2 * work > period_ns_) {
      long_iterations_.fetch_add(1, std::memory_order_relaxed);
      events_.Push(kLoopLongIteration, now, us);
    }
    if (us > work_max_us_.load(std::memory_order_relaxed)) work_max_us_.store(us, std::memory_order_relaxed);
  }
  if (now > next_ns_) {
    // Late by at least one whole boundary: count the missed ones and re-phase.
    std::int64_t missed = (now - next_ns_) / period_ns_ + 1;
    overruns_.fetch_add(std::uint64_t(missed), std::memory_order_relaxed);
    next_ns_ += missed * period_ns_;
  }
  timespec ts{time_t(next_ns_ / 1000000000), long(next_ns_ % 1000000000)};
  while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr) == EINTR) {
    if (StopRequested()) return false;
  }
  last_wake_ns_ = MonotonicNs();
  const std::int64_t late = last_wake_ns_ - next_ns_;
  const auto late_us = static_cast<std::uint64_t>(std::max<std::int64_t>(late, 0) / 1000);
  if (4 * late > period_ns_) {
    late_wakes_.fetch_add(1, std::memory_order_relaxed);
    events_.Push(kLoopLateWake, last_wake_ns_, late_us);
  }
  if (late_us > wake_late_max_us_.load(std::memory_order_relaxed))
    wake_late_max_us_.store(late_us, std::memory_order_relaxed);
  next_ns_ += period_ns_;
  ++iterations_;
  return !StopRequested();
}

}  // namespace vh::bus

namespace vh::bus {

LoopEventLog::LoopEventLog(const RateLoop& loop, std::string name)
    : loop_(loop), name_(std::move(name)) {
  thread_ = std::thread([this] {
    // Created by a loop thread that may be SCHED_FIFO: printing must never compete with it.
    sched_param sp{};
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    while (!stop_.load(std::memory_order_relaxed)) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      Drain();
    }
  });
}

LoopEventLog::~LoopEventLog() {
  stop_.store(true, std::memory_order_relaxed);
  thread_.join();
  Drain();
}

void LoopEventLog::Drain() {
  std::string line;
  std::uint64_t n = 0;
  const std::uint64_t lost = loop_.events().Drain(&cursor_, [&](const Event& e) {
    char buf[64];
    std::snprintf(buf, sizeof(buf), " %s@%.6f:%llu", e.kind == kLoopLateWake ? "late" : "long",
                  double(e.t_ns) * 1e-9, static_cast<unsigned long long>(e.value));
    line += buf;
    ++n;
  });
  if (n > 0) spdlog::info("{}: loop_events{}", name_, line);
  if (lost > 0) spdlog::warn("{}: loop_events_lost {}", name_, lost);
  printed_.fetch_add(n, std::memory_order_relaxed);
  lost_.fetch_add(lost, std::memory_order_relaxed);
}

}  // namespace vh::bus
