// Config helpers, RateLoop and HealthReporter (on the in-memory bus).
#include <gtest/gtest.h>
#include <pthread.h>
#include <sched.h>
#include <signal.h>
#include <sys/mman.h>

#include <cmath>
#include <thread>

#include "vh/bus/bus.h"
#include "vh/bus/config.h"
#include "vh/bus/event_ring.h"
#include "vh/bus/health.h"
#include "vh/bus/rate_loop.h"
#include "vh/bus/service.h"
#include "vh/bus/validate.h"
#include "vh/idl/vh.h"
#include "vh/testing/alloc_counter.h"

namespace vh::bus {
namespace {

using namespace std::chrono_literals;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

std::string ResolveErrorOf(const BusOptions& o) {
  try {
    ResolveBusOptions(o);
  } catch (const std::runtime_error& e) {
    return e.what();
  }
  return "";
}

// ROS 2's mangling (rmw: "rt/" topic prefix, <pkg>::msg::dds_::<Type>_), spelled out.
TEST(Ros2Names, TopicAndTypeNamesFollowTheRos2Convention) {
  EXPECT_EQ(Ros2TopicName("vh/physics/state"), "rt/vh/physics/state");
  EXPECT_EQ(Ros2TypeName("vh::PhysicsState"), "vh_msgs::msg::dds_::PhysicsState_");
  EXPECT_THROW(Ros2TypeName("std::PhysicsState"), std::invalid_argument);
  EXPECT_THROW(Ros2TypeName("vh::inner::T"), std::invalid_argument);
  EXPECT_THROW(Ros2TypeName("vh::"), std::invalid_argument);
}

TEST(Ros2Names, NamingComesFromTheOptionElseVhNamingAndIsChecked) {
  unsetenv("VH_NAMING");
  BusOptions o;
  o.qos_set = "interop";
  o.domain_id = 0;
  EXPECT_EQ(ResolveBusOptions(o).naming, "dds");
  setenv("VH_NAMING", "ros2", 1);
  EXPECT_EQ(ResolveBusOptions(o).naming, "ros2");
  o.naming = "dds";
  EXPECT_EQ(ResolveBusOptions(o).naming, "dds") << "the option wins over the environment";
  unsetenv("VH_NAMING");
  o.naming = "ros";
  EXPECT_EQ(ResolveErrorOf(o), "naming 'ros' is unknown (allowed: dds, ros2)");
  o.naming = "ros2";
  for (const char* set : {"local", "multihost", "secure", "secure-udp"}) {
    o.qos_set = set;
    EXPECT_NE(ResolveErrorOf(o).find("naming 'ros2' needs QoS set 'interop'"), std::string::npos)
        << set;
  }
}

TEST(Config, ValuesDefaultsAndRanges) {
  auto root = ConfigNode::FromString("rate_hz: 500\ngains:\n  kp: 12.5\n  axes: [1, 2, 3]\nname: x\n",
                                     "svc.yaml");
  EXPECT_EQ(root.Require<double>("rate_hz", Range{1.0, 1000.0}), 500.0);
  EXPECT_EQ(root.Get<int>("missing", 7), 7);
  EXPECT_EQ(root.Get("name", "default"), "x");
  auto gains = root.Child("gains");
  EXPECT_EQ(gains.Require<double>("kp"), 12.5);
  EXPECT_EQ(gains.GetVector("axes", {}, 3), (std::vector<double>{1, 2, 3}));
  EXPECT_EQ(gains.key_path(), "gains");
}

TEST(Config, ErrorsNameTheFileTheLineTheKeyAndTheRange) {
  auto root = ConfigNode::FromString("rate_hz: 0\ngains:\n  kp: -3\n  ki: abc\nmode: fast\n",
                                     "svc.yaml");
  EXPECT_EQ(ErrorOf([&] { root.Require<double>("rate_hz", Range{1.0, 1000.0}); }),
            "svc.yaml:1: key 'rate_hz': value 0 is outside [1, 1000]");
  EXPECT_EQ(ErrorOf([&] { root.Child("gains").Require<double>("kp", Range{0.0, 10.0}); }),
            "svc.yaml:3: key 'gains.kp': value -3 is outside [0, 10]");
  EXPECT_EQ(ErrorOf([&] { root.Child("gains").Require<double>("ki"); }),
            "svc.yaml:4: key 'gains.ki': 'abc' is not a number");
  EXPECT_EQ(ErrorOf([&] { root.Child("gains").Require<double>("kd"); }),
            "svc.yaml:3: key 'gains.kd': required key is missing");
  EXPECT_EQ(ErrorOf([&] { root.GetChoice("mode", "realtime", {"realtime", "lockstep"}); }),
            "svc.yaml:5: key 'mode': 'fast' is not one of: realtime, lockstep");
  EXPECT_EQ(ErrorOf([&] { root.CheckKeys({"rate_hz", "gains"}); }),
            "svc.yaml:5: key 'mode': unknown key (allowed here: rate_hz, gains)");
  EXPECT_EQ(ErrorOf([&] { root.Child("gains").GetVector("kp", {}, 3); }),
            "svc.yaml:3: key 'gains.kp': expected a list of numbers");
}

TEST(Config, NanIsOutsideEveryRange) {
  auto root = ConfigNode::FromString("x: .nan\n", "n.yaml");
  EXPECT_NE(ErrorOf([&] { root.Require<double>("x", Range{-1e9, 1e9}); }).find("outside"),
            std::string::npos);
}

TEST(Config, SyntaxErrorAndMissingFile) {
  EXPECT_EQ(ErrorOf([] { ConfigNode::FromString("a: [1, 2\n", "bad.yaml"); })
                .rfind("bad.yaml:", 0),
            0u);
  EXPECT_EQ(ErrorOf([] { ConfigNode::LoadFile("/nonexistent/x.yaml"); }),
            "/nonexistent/x.yaml: cannot open the config file");
}

TEST(RateLoop, KeepsTheAbsolutePeriodAndCountsOverruns) {
  ResetStopFlag();
  RateLoop loop({.rate_hz = 500.0});
  EXPECT_EQ(loop.period_ns(), 2'000'000);
  const std::int64_t t0 = MonotonicNs();
  for (int i = 0; i < 20; ++i) ASSERT_TRUE(loop.WaitNext());
  const std::int64_t elapsed = MonotonicNs() - t0;
  // 20 boundaries of 2 ms after construction: at least 40 ms (absolute sleeps never
  // return early). No upper bound: that would be a timing assertion.
  EXPECT_GE(elapsed, 40'000'000);
  EXPECT_EQ(loop.iterations(), 20u);
  const std::uint64_t before = loop.overruns();
  std::this_thread::sleep_for(11ms);  // miss at least 5 boundaries
  const std::int64_t called_ns = MonotonicNs();
  ASSERT_TRUE(loop.WaitNext());
  EXPECT_GE(loop.overruns() - before, 5u);
  // ... and says it was the work (11 ms from a wake-up to the next WaitNext), not a late
  // wake-up (which no test can force).
  EXPECT_GE(loop.long_iterations_counter()->load(), 1u);
  EXPECT_GE(loop.work_max_us_counter()->load(), 11000u);
  // Re-phased: it slept until a boundary after the call, instead of returning at once
  // for each missed one (a burst).
  EXPECT_GT(loop.period_start_ns(), called_ns);
  EXPECT_EQ(loop.iterations(), 21u);
  // The long iteration is in the loop's event record, timed when the work ended (at the
  // WaitNext call, which came after called_ns and before the boundary it slept to).
  std::uint64_t cursor = 0, long_events = 0;
  Event last{};
  auto take = [&](const Event& e) {
    if (e.kind == kLoopLongIteration) {
      ++long_events;
      last = e;
    }
  };
  EXPECT_EQ(loop.events().Drain(&cursor, take), 0u);
  EXPECT_EQ(long_events, loop.long_iterations_counter()->load());
  EXPECT_GE(last.value, 11000u);
  EXPECT_GE(last.t_ns, called_ns);
  EXPECT_LT(last.t_ns, loop.period_start_ns());
  EXPECT_EQ(cursor, loop.events().pushed());
}

TEST(RateLoop, WaitNextAllocatesNothingEvenWhenItRecordsEvents) {
  ResetStopFlag();
  RateLoop loop({.rate_hz = 2000.0});
  ASSERT_TRUE(loop.WaitNext());
  std::uint64_t allocations = 0;
  for (int i = 0; i < 50; ++i) {
    if (i % 10 == 0) std::this_thread::sleep_for(2ms);  // a long iteration: an event pushed
    vh::testing::AllocationScope scope;
    ASSERT_TRUE(loop.WaitNext());
    allocations += scope.Count();
  }
  EXPECT_EQ(allocations, 0u);
  EXPECT_GE(loop.events().pushed(), 5u);
}

TEST(LoopEventLog, PrintsEveryEventOfTheLoopFromItsOwnThread) {
  ResetStopFlag();
  RateLoop loop({.rate_hz = 1000.0});
  LoopEventLog log(loop, "helpers_test");
  ASSERT_TRUE(loop.WaitNext());
  for (int i = 0; i < 3; ++i) {
    std::this_thread::sleep_for(2ms);  // a long iteration each
    ASSERT_TRUE(loop.WaitNext());
  }
  ASSERT_GE(loop.events().pushed(), 3u);
  // Its thread drains every 100 ms: within a second it has printed them all, lost none.
  for (int i = 0; i < 100 && log.printed() < loop.events().pushed(); ++i)
    std::this_thread::sleep_for(10ms);
  EXPECT_EQ(log.printed(), loop.events().pushed());
  EXPECT_EQ(log.lost(), 0u);
}

TEST(EventRing, DrainsInOrderFromTheConsumersCursor) {
  EventRing<8> ring;
  for (int i = 0; i < 5; ++i) ring.Push(1 + i % 2, 1000 * i, 10 * i);
  std::uint64_t cursor = 0;
  std::vector<Event> got;
  EXPECT_EQ(ring.Drain(&cursor, [&](const Event& e) { got.push_back(e); }), 0u);
  ASSERT_EQ(got.size(), 5u);
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(got[i].seq, std::uint64_t(i));
    EXPECT_EQ(got[i].kind, std::uint32_t(1 + i % 2));
    EXPECT_EQ(got[i].t_ns, 1000 * i);
    EXPECT_EQ(got[i].value, std::uint64_t(10 * i));
  }
  // Nothing new: nothing drained; two more: only those.
  got.clear();
  EXPECT_EQ(ring.Drain(&cursor, [&](const Event& e) { got.push_back(e); }), 0u);
  EXPECT_TRUE(got.empty());
  ring.Push(3, 7, 8);
  ring.Push(3, 9, 10);
  EXPECT_EQ(ring.Drain(&cursor, [&](const Event& e) { got.push_back(e); }), 0u);
  ASSERT_EQ(got.size(), 2u);
  EXPECT_EQ(got[0].t_ns, 7);
  EXPECT_EQ(got[1].value, 10u);
  EXPECT_EQ(cursor, 7u);
}

TEST(EventRing, CountsWhatTheProducerOverwroteBeforeTheDrain) {
  EventRing<8> ring;
  for (int i = 0; i < 21; ++i) ring.Push(1, i, std::uint64_t(i));
  std::uint64_t cursor = 0;
  std::vector<std::int64_t> t;
  // 21 pushed into 8 slots: the oldest 13 are gone, the newest 8 come out in order.
  EXPECT_EQ(ring.Drain(&cursor, [&](const Event& e) { t.push_back(e.t_ns); }), 13u);
  EXPECT_EQ(t, (std::vector<std::int64_t>{13, 14, 15, 16, 17, 18, 19, 20}));
}

TEST(EventRing, AConcurrentDrainNeverSeesATornOrReorderedEvent) {
  // The producer writes value = 3 * t_ns; the consumer checks each event it is handed.
  EventRing<16> ring;
  constexpr int kEvents = 200000;
  std::atomic<bool> done{false};
  std::thread producer([&] {
    for (int i = 0; i < kEvents; ++i) ring.Push(1, i, 3 * std::uint64_t(i));
    done = true;
  });
  std::uint64_t cursor = 0, seen = 0, lost = 0, bad = 0;
  std::int64_t prev = -1;
  auto check = [&](const Event& e) {
    if (e.value != 3 * std::uint64_t(e.t_ns) || e.t_ns <= prev || e.seq != std::uint64_t(e.t_ns))
      ++bad;
    prev = e.t_ns;
    ++seen;
  };
  while (!done) lost += ring.Drain(&cursor, check);
  producer.join();
  lost += ring.Drain(&cursor, check);
  EXPECT_EQ(bad, 0u);
  EXPECT_EQ(seen + lost, std::uint64_t(kEvents));
}

TEST(RateLoop, StopsOnSigterm) {
  ResetStopFlag();
  InstallStopSignalHandlers();
  RateLoop loop({.rate_hz = 1000.0});
  ASSERT_TRUE(loop.WaitNext());
  raise(SIGTERM);
  EXPECT_TRUE(StopRequested());
  EXPECT_FALSE(loop.WaitNext());
  ResetStopFlag();
}

TEST(RateLoop, RejectsBadOptions) {
  EXPECT_THROW(RateLoop({.rate_hz = 0.0}), std::invalid_argument);
  EXPECT_THROW(RateLoop({.rate_hz = NAN}), std::invalid_argument);
  EXPECT_THROW(RateLoop({.rate_hz = 100.0, .realtime = true, .priority = 0}), std::invalid_argument);
}

TEST(RateLoop, RealtimeFallsBackWhenNotPermittedOrReportsSuccess) {
  RateLoop loop({.rate_hz = 100.0, .realtime = true, .priority = 10});
  // Either it worked or it says why not; it never throws for lack of permission.
  EXPECT_TRUE(loop.realtime_active() || !loop.realtime_error().empty());
  if (loop.realtime_active()) {
    sched_param sp{};
    sp.sched_priority = 0;
    pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
    munlockall();
  }
}

// --realtime of a service: the main thread goes SCHED_FIFO kServiceThreadPriority before
// any thread exists, so the threads started later (Fast DDS's, the health reporter's)
// inherit it, and the loop thread goes above them.
TEST(ServiceCli, RealtimeThreadsInheritTheServicePriorityAndTheLoopGoesAbove) {
  ServiceCli cli("vh-test", "test");
  char a0[] = "vh-test", a1[] = "--realtime";
  char* argv[] = {a0, a1};
  ASSERT_FALSE(cli.Parse(2, argv).has_value());
  int policy = 0;
  sched_param sp{};
  pthread_getschedparam(pthread_self(), &policy, &sp);
  if (policy != SCHED_FIFO) {
    // Not permitted here (root or CAP_SYS_NICE): it says why, and the service runs as usual.
    const RealtimeResult r = EnableRealtime(kLoopThreadPriority);
    EXPECT_FALSE(r.active);
    EXPECT_NE(r.error.find("SCHED_FIFO"), std::string::npos) << r.error;
    return;
  }
  EXPECT_EQ(sp.sched_priority, kServiceThreadPriority);
  int child_policy = 0, child_priority = 0;
  std::thread([&] {
    sched_param c{};
    pthread_getschedparam(pthread_self(), &child_policy, &c);
    child_priority = c.sched_priority;
  }).join();
  EXPECT_EQ(child_policy, SCHED_FIFO);
  EXPECT_EQ(child_priority, kServiceThreadPriority);
  EXPECT_TRUE(EnableRealtime(kLoopThreadPriority).active);
  pthread_getschedparam(pthread_self(), &policy, &sp);
  EXPECT_EQ(sp.sched_priority, kLoopThreadPriority);
  EXPECT_GT(kLoopThreadPriority, kServiceThreadPriority);
  EXPECT_THROW(EnableRealtime(0), std::invalid_argument);
  sp.sched_priority = 0;
  pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
  munlockall();
}

TEST(HealthReporter, PublishesStateAndCountersAt10Hz) {
  auto bus = CreateInMemoryBus();
  ReaderOptions ro;
  ro.queue_depth = 64;
  auto r = bus->CreateReader<Health>(kTopicHealth, kProfileHealth, ro);
  std::atomic<std::uint64_t> overruns{41};
  auto cmd = bus->CreateReader<ControlCommand>("vh/control/command", kProfileStream);
  {
    HealthReporter h(*bus, "physics", 20ms);
    h.AddCounter("overruns", &overruns);
    h.AddReader("command", *cmd);
    h.Start();
    h.SetState(ServiceState::kRunning, "stepping");
    overruns = 42;
    std::this_thread::sleep_for(150ms);
  }
  Health got;
  std::vector<Health> all;
  while (r->TakeNext(&got)) all.push_back(got);
  ASSERT_GE(all.size(), 4u);
  // First report (at Start): starting; a later one: running with the new counter value.
  EXPECT_EQ(all.front().state(), SERVICE_STARTING);
  const Health& mid = all[all.size() - 2];
  EXPECT_EQ(mid.service(), std::string("physics"));
  EXPECT_EQ(mid.state(), SERVICE_RUNNING);
  EXPECT_EQ(mid.message(), std::string("stepping"));
  ASSERT_EQ(mid.counters().size(), 5u);
  EXPECT_EQ(mid.counters()[0].name(), std::string("overruns"));
  EXPECT_EQ(mid.counters()[0].value(), 42u);
  EXPECT_EQ(mid.counters()[1].name(), std::string("command.deadline_missed"));
  // The destructor's last word.
  EXPECT_EQ(all.back().state(), SERVICE_STOPPING);
}

TEST(HealthReporter, RejectsTooManyCountersAndLongNames) {
  auto bus = CreateInMemoryBus();
  HealthReporter h(*bus, "svc");
  std::atomic<std::uint64_t> v{0};
  for (int i = 0; i < 24; ++i) h.AddCounter(std::to_string(i) + "_counter", &v);
  EXPECT_THROW(h.AddCounter("one_too_many", &v), std::invalid_argument);
  EXPECT_THROW(HealthReporter(*bus, std::string(65, 'x')), std::invalid_argument);
}

TEST(Validate, EnumsOutOfRangeAreRejected) {
  HapticsDevice d;
  d.state(DeviceState(17));
  EXPECT_NE(Validate(d), nullptr);
  d.state(DEVICE_FAULT);
  EXPECT_EQ(Validate(d), nullptr);
  MocapTargets t;
  t.targets().resize(1);
  t.targets()[0].role(Role(99));
  EXPECT_STREQ(Validate(t), "MocapTargets.targets[].role: not a Role enumerator");
}

}  // namespace
}  // namespace vh::bus
