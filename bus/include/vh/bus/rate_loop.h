#pragma once
// Fixed-rate loop for the services' real-time threads (STYLE rule 5, DESIGN section 4):
// absolute clock_nanosleep on CLOCK_MONOTONIC (no drift), overrun counting, optional
// SCHED_FIFO + mlockall when the process is permitted, and a process-wide stop flag set
// by SIGINT/SIGTERM.
//
//   vh::bus::InstallStopSignalHandlers();
//   vh::bus::RateLoop loop({.rate_hz = 1000.0, .realtime = cfg.realtime});
//   while (loop.WaitNext()) { node.Step(); }      // returns false once a stop is requested
#include <atomic>
#include <cstdint>
#include <string>
#include <thread>

#include "vh/bus/event_ring.h"

namespace vh::bus {

/// Installs handlers for SIGINT and SIGTERM that set the stop flag (idempotent). A second
/// signal of the same kind while stopping restores the default action (so a stuck process
/// can still be killed with a second Ctrl-C).
void InstallStopSignalHandlers();
/// True once SIGINT/SIGTERM arrived or RequestStop() was called. Async-signal-safe.
bool StopRequested() noexcept;
/// Sets the stop flag (e.g. from a fault handler or a test).
void RequestStop() noexcept;
/// Clears the stop flag (tests only).
void ResetStopFlag() noexcept;

/// SCHED_FIFO priorities of a service run with --realtime: its loop thread, and every other
/// thread (DDS receive and event threads, health), which inherit it from the main thread.
inline constexpr int kLoopThreadPriority = 80;
inline constexpr int kServiceThreadPriority = 70;

/// SCHED_FIFO(priority) for the calling thread, then mlockall(MCL_CURRENT | MCL_FUTURE).
/// active: the scheduling part worked; error: what did not (empty when both did). Throws
/// std::invalid_argument for a priority outside 1..99.
struct RealtimeResult {
  bool active = false;
  std::string error;
};
RealtimeResult EnableRealtime(int priority);

struct RateLoopOptions {
  double rate_hz = 1000.0;  ///< loop rate, (0, 100000]
  bool realtime = false;    ///< try SCHED_FIFO(priority) + mlockall; falls back silently
  int priority = 80;        ///< SCHED_FIFO priority 1..99 when realtime
};

/// What RateLoop::events() records: a wake-up later than a quarter period (t_ns: the wake
/// time, value: how late [us]) and an iteration longer than half a period (t_ns: when its
/// work ended, at the next WaitNext; value: its length [us], so it began value us before).
enum LoopEventKind : std::uint32_t { kLoopLateWake = 1, kLoopLongIteration = 2 };
/// The newest 2048 of them (about 2 s of a 1 kHz loop late every period, both kinds).
using LoopEvents = EventRing<2048>;

class RateLoop {
 public:
  /// Throws std::invalid_argument for a rate outside (0, 100000] or priority outside 1..99.
  /// The first period starts now. With realtime = true it tries SCHED_FIFO on the calling
  /// thread and mlockall(MCL_CURRENT|MCL_FUTURE); realtime_active() says whether it worked.
  explicit RateLoop(const RateLoopOptions& options);

  /// Sleeps until the next period boundary (absolute time, so no drift) and returns true,
  /// or returns false without sleeping once a stop is requested (also checked after the
  /// sleep). If the caller is late by one or more whole periods, the missed boundaries
  /// are counted as overruns and skipped (the loop re-phases instead of bursting).
  /// RT-safe: no allocation, no lock.
  bool WaitNext() noexcept;

  std::uint64_t iterations() const noexcept { return iterations_; }
  /// Number of period boundaries missed since construction.
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }
  /// Overruns as an atomic, for HealthReporter::AddCounter.
  const std::atomic<std::uint64_t>* overruns_counter() const noexcept { return &overruns_; }
  /// Where an overrun comes from (atomics, for HealthReporter::AddCounter): iterations
  /// whose work (from a wake-up to the next WaitNext) took more than half a period and the
  /// longest one [us]; wake-ups later than a quarter period after their boundary and the
  /// latest one [us] (the scheduler, not the work).
  const std::atomic<std::uint64_t>* long_iterations_counter() const noexcept { return &long_iterations_; }
  const std::atomic<std::uint64_t>* work_max_us_counter() const noexcept { return &work_max_us_; }
  const std::atomic<std::uint64_t>* late_wakes_counter() const noexcept { return &late_wakes_; }
  const std::atomic<std::uint64_t>* wake_late_max_us_counter() const noexcept { return &wake_late_max_us_; }
  /// Every late wake-up and long iteration counted above, timestamped, for a low-priority
  /// thread to drain (EventRing: one consumer) and time against other events (the soak's
  /// machine-stall probe). The loop pushes; nothing else.
  const LoopEvents& events() const noexcept { return events_; }
  /// Start of the current period, CLOCK_MONOTONIC [ns].
  std::int64_t period_start_ns() const noexcept { return next_ns_ - period_ns_; }
  std::int64_t period_ns() const noexcept { return period_ns_; }
  bool realtime_active() const noexcept { return realtime_active_; }
  /// Why realtime is not active (empty when it is, or when it was not requested).
  const std::string& realtime_error() const noexcept { return realtime_error_; }

 private:
  std::int64_t period_ns_;
  std::int64_t next_ns_;
  std::uint64_t iterations_ = 0;
  std::atomic<std::uint64_t> overruns_{0};
  std::int64_t last_wake_ns_ = 0;
  std::atomic<std::uint64_t> long_iterations_{0}, work_max_us_{0}, late_wakes_{0}, wake_late_max_us_{0};
  bool realtime_active_ = false;
  std::string realtime_error_;
  LoopEvents events_;
};

/// Prints a RateLoop's events() from a thread of its own (SCHED_OTHER, whatever the
/// creating thread runs at), every 100 ms, one line per drain that found something:
///   "<name>: loop_events late@T:US long@T:US ..."  (T: CLOCK_MONOTONIC [s], US: [us])
///   "<name>: loop_events_lost N"                  (the ring lapped the printer)
/// The soak run parses these lines to time the loop's late wake-ups against the machine
/// probe (tests/faults/README.md). Setup: construct after the loop, which must outlive it;
/// the destructor drains once more and joins. Not RT: it allocates and logs (spdlog).
class LoopEventLog {
 public:
  LoopEventLog(const RateLoop& loop, std::string name);
  ~LoopEventLog();
  LoopEventLog(const LoopEventLog&) = delete;
  LoopEventLog& operator=(const LoopEventLog&) = delete;
  /// Events printed and lost so far (the printer thread's; for tests).
  std::uint64_t printed() const noexcept { return printed_.load(std::memory_order_relaxed); }
  std::uint64_t lost() const noexcept { return lost_.load(std::memory_order_relaxed); }

 private:
  void Drain();
  const RateLoop& loop_;
  std::string name_;
  std::uint64_t cursor_ = 0;
  std::atomic<std::uint64_t> printed_{0}, lost_{0};
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// CLOCK_MONOTONIC now [ns].
std::int64_t MonotonicNs() noexcept;
/// CLOCK_REALTIME now [ns] (for Stamp::wall_time_ns).
std::int64_t WallNs() noexcept;

}  // namespace vh::bus
