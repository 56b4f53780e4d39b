// vh-bench-haptics: CAN bus load and DDS-feedback-to-CAN-frame latency of the haptics
// bridge on real SocketCAN (vcan0). On a host without CAN it re-runs itself inside the
// user-mode Linux kernel of tests/vcan/run_vcan_test.sh. Prints numbers, asserts nothing.
#include <sys/wait.h>
#include <unistd.h>
#include <vh/idl/vh.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <string>
#include <vector>

#include "vh/bus/bus.h"
#include "vh/bus/rate_loop.h"
#include "vh/bus/validate.h"
#include "vh/haptics/bridge_node.h"
#include "vh/haptics/config.h"
#include "vh/haptics/loopback_rig.h"
#include "vh/haptics/socketcan_bus.h"

namespace {

using vh::haptics::kMaxJoints;

struct Stats {
  double p50 = 0, p99 = 0, max = 0;
  std::size_t n = 0;
};
Stats Percentiles(std::vector<double> v) {
  Stats s;
  s.n = v.size();
  if (v.empty()) return s;
  std::sort(v.begin(), v.end());
  s.p50 = v[v.size() / 2];
  s.p99 = v[std::min(v.size() - 1, static_cast<std::size_t>(v.size() * 0.99))];
  s.max = v.back();
  return s;
}
nlohmann::json ToJson(const Stats& s) {
  return {{"p50", s.p50}, {"p99", s.p99}, {"max", s.max}, {"samples", s.n}};
}

struct RunResult {
  int joints;
  bool fd;
  std::uint64_t cycles;
  double frames_per_cycle, load_percent, profile_percent, rate_hz;
  Stats async_us, in_cycle_us, jitter_us;
  std::uint64_t stale_events, faults;
};

// Latency of one mode: feedback written at a random phase of the SYNC period (async:
// what a 1 kHz publisher on another clock sees) or right before the bridge step.
std::vector<double> MeasureLatency(vh::haptics::LoopbackRig& rig, double seconds, bool async,
                                   std::mt19937& rng) {
  constexpr int kModulo = 2000;  // joint 0 carries the sample id: (step % 2000) mN*m
  std::vector<double> lat;
  lat.reserve(static_cast<std::size_t>(seconds * 1000) + 16);
  std::uint64_t last_matched = rig.feedback_step();
  rig.SetWireObserver([&](const vh::haptics::WireCommand& w) {
    if (w.part != 0) return;
    const long raw = std::lround(w.torque_Nm[0] * 1000.0);
    const std::uint64_t newest = rig.feedback_step();
    // The newest step with this residue (ramps on stale feedback give other values:
    // anything older than 10 steps is not a match).
    const std::uint64_t base = newest - (newest % kModulo);
    std::uint64_t step = base + static_cast<std::uint64_t>(raw);
    if (step > newest) step -= kModulo;
    if (step <= last_matched || newest - step > 10) return;
    const std::int64_t t_write = rig.FeedbackWriteTime(step);
    if (t_write == 0) return;
    last_matched = step;
    lat.push_back((w.t_ns - t_write) / 1e3);
  });
  std::uniform_int_distribution<std::int64_t> phase(50'000, 950'000);
  const std::int64_t end = vh::bus::MonotonicNs() + static_cast<std::int64_t>(seconds * 1e9);
  while (vh::bus::MonotonicNs() < end) {
    std::array<double, kMaxJoints> tau{};
    tau[0] = ((rig.feedback_step() + 1) % kModulo) * 0.001;
    tau[1] = 0.5;
    rig.SetTorques(tau);
    // A UML stall beyond the 25 ms heartbeat consumer time latches a fault (as it must);
    // the benchmark stands in for the operator and re-enables (faults are reported).
    if (rig.node().core().safety().state == vh::haptics::SafetyState::kFault) rig.SendEnable();
    rig.Tick(async ? phase(rng) : -1);
  }
  rig.SetWireObserver({});
  return lat;
}

RunResult RunOne(int nj, bool fd, double seconds) {
  using namespace vh::haptics;
  SetInterfaceMtu("vcan0", fd ? 72 : 16);
  HapticsConfig cfg = DefaultHapticsConfig(nj);
  cfg.iface = "vcan0";
  cfg.bridge.safety.enable_at_start = true;
  // Let every sample through unchanged so that its value identifies it on the wire.
  for (int j = 0; j < nj; ++j) cfg.bridge.safety.rate_limit_Nm_per_s[j] = 1e6;
  auto bus = vh::bus::CreateInMemoryBus();
  RunResult r{};
  r.joints = nj;
  r.fd = fd;
  {
    LoopbackRig rig(cfg, *bus);
    rig.SetTorques({0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5});
    if (!rig.RunUntil([&] { return rig.sim().applied_torque_Nm()[0] == 0.5; }, 5.0)) {
      std::fprintf(stderr, "vh-bench-haptics: device never enabled: %s\n", rig.Dump().c_str());
    }
    std::mt19937 rng(42);
    rig.ResetStatistics();
    const std::int64_t t0 = vh::bus::MonotonicNs();
    const std::uint64_t stale0 = rig.node().core().safety_counters().stale_events;
    const auto async = MeasureLatency(rig, seconds, true, rng);
    const double elapsed = rig.seconds_since_reset();
    (void)t0;
    r.cycles = rig.ticks();
    // Per-cycle frames (SYNC, PDOs, EMCY, NMT) counted per cycle; heartbeats are timed
    // (every 10 ms) and scaled per 1 ms of wall time, so the sum is the load at 1 kHz
    // even when UML ran the cycles slower.
    const double cycles = static_cast<double>(r.cycles);
    const double hb_per_ms = static_cast<double>(rig.monitor_heartbeat_frames()) / (elapsed * 1e3);
    r.frames_per_cycle =
        static_cast<double>(rig.monitor_frames() - rig.monitor_heartbeat_frames()) / cycles +
        hb_per_ms;
    const double cycle_time_s =
        (rig.monitor_bus_time_s() - rig.monitor_heartbeat_bus_time_s()) / cycles +
        rig.monitor_heartbeat_bus_time_s() / (elapsed * 1e3);
    r.load_percent = 100.0 * cycle_time_s / 1e-3;
    r.rate_hz = static_cast<double>(r.cycles) / elapsed;
    std::vector<double> jitter;
    for (std::int64_t l : rig.lateness_ns()) jitter.push_back(l / 1e3);
    r.jitter_us = Percentiles(jitter);
    r.async_us = Percentiles(async);
    r.in_cycle_us = Percentiles(MeasureLatency(rig, seconds / 2, false, rng));
    r.stale_events = rig.node().core().safety_counters().stale_events - stale0;
    r.faults = rig.node().core().safety_counters().faults;
  }
  r.profile_percent = 100.0 * vh::haptics::ProfileCycleTime_s(nj, fd) / 1e-3;
  return r;
}

int RunInside(double seconds, const std::string& json_path) {
  const int mtu = vh::haptics::InterfaceMtu("vcan0");
  std::vector<RunResult> runs;
  for (bool fd : {false, true}) {
    for (int nj : {4, 7}) runs.push_back(RunOne(nj, fd, seconds));
  }
  vh::haptics::SetInterfaceMtu("vcan0", mtu);
  std::printf(
      "\nvh-bench-haptics: bridge + simulator on vcan0 inside user-mode Linux, %.1f s per "
      "run\n",
      seconds);
  std::printf(
      "bus load: worst-case bit times (stuffing included) of every frame on the bus per "
      "SYNC cycle, as %% of 1 ms at 1 Mbit/s (FD data phase 5 Mbit/s)\n");
  std::printf(
      "latency: vh/haptics/feedback Write() -> the RPDO carrying it read from vcan0 "
      "(async: written at a random phase of the 1 ms SYNC period; in-cycle: written "
      "right before the bridge step)\n\n");
  std::printf("%-7s %-3s %7s %7s %8s %8s | %18s | %18s | %24s\n", "can", "nj", "cycles", "fr/cyc",
              "load %", "profile", "async p50/p99 us", "in-cycle p50/p99",
              "timer jitter p50/p99/max us");
  nlohmann::json j;
  j["benchmark"] = "haptics";
  j["environment"] = "vcan0 in user-mode Linux (tests/vcan/run_vcan_test.sh), one CPU";
  j["seconds_per_run"] = seconds;
  for (const RunResult& r : runs) {
    std::printf(
        "%-7s %-3d %7llu %7.2f %8.1f %8.1f | %8.0f / %7.0f | %8.0f / %7.0f | %7.0f / %6.0f / "
        "%7.0f\n",
        r.fd ? "FD" : "classic", r.joints, static_cast<unsigned long long>(r.cycles),
        r.frames_per_cycle, r.load_percent, r.profile_percent, r.async_us.p50, r.async_us.p99,
        r.in_cycle_us.p50, r.in_cycle_us.p99, r.jitter_us.p50, r.jitter_us.p99, r.jitter_us.max);
    j["runs"].push_back(
        {{"can", r.fd ? "fd" : "classic"},
         {"joints", r.joints},
         {"cycles", r.cycles},
         {"achieved_rate_hz", r.rate_hz},
         {"frames_per_cycle", r.frames_per_cycle},
         {"bus_load_percent", r.load_percent},
         {"bus_load_percent_profile", r.profile_percent},
         {"latency_us", {{"async", ToJson(r.async_us)}, {"in_cycle", ToJson(r.in_cycle_us)}}},
         {"timer_jitter_us", ToJson(r.jitter_us)},
         {"feedback_stale_events", r.stale_events},
         {"faults", r.faults}});
  }
  std::printf(
      "\n(profile = the PROTOCOL.md computation; the achieved SYNC rate in UML was %.0f-%.0f "
      "Hz: stale events %llu; latency and jitter here are UML numbers, not a real host's)\n",
      std::min_element(runs.begin(), runs.end(),
                       [](auto& a, auto& b) { return a.rate_hz < b.rate_hz; })
          ->rate_hz,
      std::max_element(runs.begin(), runs.end(),
                       [](auto& a, auto& b) { return a.rate_hz < b.rate_hz; })
          ->rate_hz,
      static_cast<unsigned long long>(runs.back().stale_events));
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::fprintf(stderr, "vh-bench-haptics: cannot write %s\n", json_path.c_str());
      return 1;
    }
    out << j.dump(2) << "\n";
    std::printf("wrote %s\n", json_path.c_str());
  }
  return 0;
}

// The software path alone on this host: Write() of a feedback sample on the in-memory bus
// -> BridgeNode::Step -> the RPDO handed to a FakeCanBus (no kernel, no timer).
Stats HostSoftwarePath() {
  using namespace vh::haptics;
  auto bus = vh::bus::CreateInMemoryBus();
  FakeCanBus can(true);
  can.Reserve(1 << 16);
  HapticsConfig cfg = DefaultHapticsConfig();
  cfg.bridge.safety.enable_at_start = true;
  cfg.bridge.max_rx_frames_per_cycle = 2;
  for (int j = 0; j < 7; ++j) cfg.bridge.safety.rate_limit_Nm_per_s[j] = 1e6;
  BridgeNodeOptions no;
  no.health = false;
  BridgeNode node(cfg, can, *bus, no);
  auto writer = bus->CreateWriter<vh::HapticsFeedback>(vh::bus::kTopicHapticsFeedback,
                                                       vh::bus::kProfileStream);
  vh::HapticsFeedback fb;
  vh::bus::ReserveToBounds(&fb);
  fb.joint_torque_Nm().resize(7);
  constexpr int kCycles = 20000;
  for (int i = 0; i < kCycles + 100; ++i) {  // what a healthy device sends per cycle
    CanFrame hb;
    EncodeHeartbeat(0x10, NmtState::kOperational, &hb);
    can.Inject(hb);
    Feedback f;
    f.position_valid.fill(true);
    f.status = kStatusReady | kStatusTorqueEnabled;
    std::array<CanFrame, 2> frames;
    EncodeFeedback(f, node.core().layout(), 0x10, &frames);
    can.Inject(frames[0]);
  }
  std::vector<double> us;
  us.reserve(kCycles);
  std::int64_t t = vh::bus::MonotonicNs();
  for (int i = 0; i < kCycles + 100; ++i) {
    fb.joint_torque_Nm()[0] = (i % 1000) * 0.001;
    const std::int64_t t0 = vh::bus::MonotonicNs();
    fb.header().wall_time_ns(static_cast<std::uint64_t>(vh::bus::WallNs()));
    writer->Write(fb);
    t = std::max(t + 1'000'000, t0);
    node.Step(t);
    const std::int64_t t1 = vh::bus::MonotonicNs();
    if (i >= 100) us.push_back((t1 - t0) / 1e3);  // after bring-up
    if (can.sent().size() > (1u << 16) - 16) can.ClearSent();
  }
  Stats s = Percentiles(us);
  // Guard against measuring nothing: every cycle must have put its RPDO on the bus.
  if (node.core().counters().rpdo_sent < static_cast<std::uint64_t>(kCycles)) s.n = 0;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app(
      "CAN bus load and DDS-feedback-to-CAN-frame latency of the haptics bridge on "
      "vcan0 (re-runs itself inside the user-mode Linux vcan harness when this kernel "
      "has no CAN).",
      "vh-bench-haptics");
  std::string json_path;
  double seconds = 2.0;
  bool inside = false;
  app.add_option("--json", json_path, "write the results as JSON to FILE");
  app.add_option("--seconds", seconds, "measuring time per configuration")
      ->check(CLI::Range(0.2, 60.0));
  app.add_flag("--inside-harness", inside, "(internal) already running inside the harness");
  CLI11_PARSE(app, argc, argv);
  try {
    if (vh::haptics::KernelHasCan() && vh::haptics::InterfaceMtu("vcan0") > 0) {
      return RunInside(seconds, json_path);
    }
    if (inside) {
      std::fprintf(stderr, "vh-bench-haptics: no vcan0 inside the harness\n");
      return 125;
    }
    const char* env = std::getenv("VH_VCAN_HARNESS");
    const std::string harness = env != nullptr ? env : VH_VCAN_HARNESS;
    if (!std::filesystem::exists(harness)) {
      std::fprintf(stderr, "vh-bench-haptics: no CAN in this kernel and no harness at %s\n",
                   harness.c_str());
      return 125;
    }
    const std::string self = std::filesystem::canonical("/proc/self/exe").string();
    std::vector<std::string> args = {harness, self, "--inside-harness", "--seconds",
                                     std::to_string(seconds)};
    if (!json_path.empty()) {
      args.push_back("--json");
      args.push_back(std::filesystem::absolute(json_path).string());
    }
    const Stats host = HostSoftwarePath();
    std::printf(
        "host software path (feedback Write -> BridgeNode::Step -> RPDO handed to the "
        "CAN bus object, no kernel): p50 %.1f us, p99 %.1f us, max %.1f us (%zu cycles, "
        "each with its RPDO)\n",
        host.p50, host.p99, host.max, host.n);
    std::fflush(stdout);
    std::fprintf(stderr, "vh-bench-haptics: no CAN in this kernel: running inside %s\n",
                 harness.c_str());
    std::vector<char*> cargs;
    for (auto& a : args) cargs.push_back(a.data());
    cargs.push_back(nullptr);
    const pid_t pid = ::fork();
    if (pid == 0) {
      ::execv(harness.c_str(), cargs.data());
      std::perror("vh-bench-haptics: execv harness");
      ::_exit(125);
    }
    int status = 0;
    if (pid < 0 || ::waitpid(pid, &status, 0) < 0) return 125;
    const int rc = WIFEXITED(status) ? WEXITSTATUS(status) : 125;
    if (rc != 0) {
      std::fprintf(stderr, "vh-bench-haptics: the vcan harness run failed (exit %d%s)\n", rc,
                   rc == 125 ? ": harness failure" : "");
      return rc;
    }
    if (!json_path.empty()) {  // add the host figure to the harness run's JSON
      nlohmann::json j;
      {
        std::ifstream in(json_path);
        in >> j;
      }
      j["host_software_path_us"] = ToJson(host);
      std::ofstream(json_path) << j.dump(2) << "\n";
    }
    return 0;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vh-bench-haptics: error: %s\n", e.what());
    return 1;
  }
}
