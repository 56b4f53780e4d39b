#pragma once
// EventRing: the newest N timestamped events of a real-time thread (STYLE rule 9), for a
// low-priority thread to print. One producer (the loop thread) pushes without allocation,
// lock or system call; one consumer drains from its own cursor and learns how many events
// it lost to the producer lapping it. Every field is an atomic, so a slot being rewritten
// while the consumer reads it is detected (the sequence number), never a data race.
//
//   vh::bus::EventRing<1024> ring;
//   ring.Push(kind, MonotonicNs(), late_us);               // loop thread, RT-safe
//   std::uint64_t cursor = 0;                              // consumer's
//   ring.Drain(&cursor, [](const vh::bus::Event& e) { ... });  // returns events lost
#include <array>
#include <atomic>
#include <cstddef>
#include <cstdint>

namespace vh::bus {

struct Event {
  std::uint32_t kind = 0;   ///< the producer's code (RateLoop: LoopEventKind)
  std::int64_t t_ns = 0;    ///< CLOCK_MONOTONIC [ns]
  std::uint64_t value = 0;  ///< the producer's number (RateLoop: microseconds)
  std::uint64_t seq = 0;    ///< 0, 1, 2, ... in push order
};

template <std::size_t N>
class EventRing {
  static_assert(N > 0 && (N & (N - 1)) == 0, "EventRing: N must be a power of two");

 public:
  /// Producer only. RT-safe: no allocation, no lock, never blocks.
  void Push(std::uint32_t kind, std::int64_t t_ns, std::uint64_t value) noexcept {
    const std::uint64_t seq = head_.load(std::memory_order_relaxed);
    Slot& s = slots_[seq & (N - 1)];
    // Invalidate the slot first: a consumer reading it now sees a mismatching seq.
    s.seq.store(~std::uint64_t(0), std::memory_order_relaxed);
    std::atomic_thread_fence(std::memory_order_release);
    s.kind.store(kind, std::memory_order_relaxed);
    s.t_ns.store(t_ns, std::memory_order_relaxed);
    s.value.store(value, std::memory_order_relaxed);
    s.seq.store(seq, std::memory_order_release);
    head_.store(seq + 1, std::memory_order_release);
  }

  /// Events pushed so far.
  std::uint64_t pushed() const noexcept { return head_.load(std::memory_order_acquire); }

  /// Consumer only: calls f(const Event&) for each event from *cursor on, oldest first,
  /// and advances *cursor past them. Returns how many events were lost (overwritten before
  /// this drain reached them). No allocation.
  template <class F>
  std::uint64_t Drain(std::uint64_t* cursor, F&& f) const {
    std::uint64_t lost = 0;
    const std::uint64_t head = head_.load(std::memory_order_acquire);
    if (head - *cursor > N) {
      lost += head - N - *cursor;
      *cursor = head - N;
    }
    for (; *cursor < head; ++*cursor) {
      const Slot& s = slots_[*cursor & (N - 1)];
      Event e;
      e.seq = s.seq.load(std::memory_order_acquire);
      e.kind = s.kind.load(std::memory_order_relaxed);
      e.t_ns = s.t_ns.load(std::memory_order_relaxed);
      e.value = s.value.load(std::memory_order_relaxed);
      std::atomic_thread_fence(std::memory_order_acquire);
      // Rewritten meanwhile (the producer lapped us): lost, not half-read.
      if (e.seq != *cursor || s.seq.load(std::memory_order_relaxed) != *cursor) {
        ++lost;
        continue;
      }
      f(e);
    }
    return lost;
  }

 private:
  struct Slot {
    std::atomic<std::uint64_t> seq{~std::uint64_t(0)};
    std::atomic<std::uint32_t> kind{0};
    std::atomic<std::int64_t> t_ns{0};
    std::atomic<std::uint64_t> value{0};
  };
  std::array<Slot, N> slots_{};
  std::atomic<std::uint64_t> head_{0};
};

}  // namespace vh::bus
