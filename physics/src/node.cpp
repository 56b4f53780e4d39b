// The physics node: World <-> vh/physics/state and vh/control/command.
#include "vh/physics/node.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <thread>

#include "vh/bus/health.h"
#include "vh/bus/rate_loop.h"
#include "vh/bus/validate.h"
#include "vh/idl/vh.h"
#include "vh/manikin/anthropometry.h"

namespace vh::physics {
namespace {

void Set(vh::Vec3& out, const Eigen::Vector3d& v) {
  out.x(v.x());
  out.y(v.y());
  out.z(v.z());
}

void Set(vh::Transform& out, const Eigen::Isometry3d& X) {
  Set(out.position(), Eigen::Vector3d(X.translation()));
  const Eigen::Quaterniond q(X.linear());
  out.orientation().x(q.x());
  out.orientation().y(q.y());
  out.orientation().z(q.z());
  out.orientation().w(q.w());
}

int64_t StepNs(const NodeConfig& c) { return std::llround(c.world.step_s * 1e9); }

}  // namespace

PhysicsNode::PhysicsNode(bus::Bus& bus, const manikin::Model& model, const Scene& scene,
                         const NodeConfig& config)
    : config_(config),
      bus_(bus),
      model_(model),
      world_(World::Create(model, scene, config.world)),
      posture_(model, config.posture_hold.kp_per_effort, config.posture_hold.kd_per_effort,
               config.posture_hold.gravity_compensation, config.posture_hold.stance_compensation,
               config.world.step_s),
      safe_(model, config.safe_hold.kp_per_effort, config.safe_hold.kd_per_effort, true, true,
            config.world.step_s),
      tau_(Eigen::VectorXd::Zero(model.nj())),
      tau_cmd_(Eigen::VectorXd::Zero(model.nj())),
      tau_hold_(Eigen::VectorXd::Zero(model.nj())) {
  if (model.nj() > static_cast<int>(vh::kMaxJoints))
    throw std::invalid_argument("physics node: the model has " + std::to_string(model.nj()) +
                                " joints, the IDL carries at most " +
                                std::to_string(vh::kMaxJoints));
  posture_.SetReference(world_->state().q.tail(model.nj()));
  safe_.SetReference(world_->state().q.tail(model.nj()));
  ramp_steps_ = static_cast<int>(std::lround(config.safe_hold.resume_ramp_s / config.world.step_s));
  state_writer_ = bus.CreateWriter<vh::PhysicsState>(bus::kTopicPhysicsState, config.state_profile);
  if (config.preview_rate_hz > 0) {
    preview_writer_ = bus.CreateWriter<vh::PhysicsState>(bus::kTopicPhysicsStatePreview, bus::kProfilePreview);
    preview_every_ = std::max<uint64_t>(1, std::llround(1.0 / (config.world.step_s * config.preview_rate_hz)));
  }
  // Lockstep reads commands in order (a FIFO): in pipelined mode command k may follow k - 1
  // closely, and the newest sample alone would hide the one this step needs.
  bus::ReaderOptions command_options;
  std::string command_profile = config.command_profile;
  if (config.mode == NodeConfig::Mode::kLockstep) {
    command_options.queue_depth = 16;
    // A deep reader history too: a burst of commands is never overwritten before it is taken.
    if (command_profile == bus::kProfileStream) command_profile = bus::kProfileStreamOrdered;
  }
  command_reader_ = bus.CreateReader<vh::ControlCommand>(bus::kTopicControlCommand,
                                                         command_profile, command_options);
  state_msg_ = std::make_unique<vh::PhysicsState>();
  prev_state_msg_ = std::make_unique<vh::PhysicsState>();
  command_msg_ = std::make_unique<vh::ControlCommand>();
  stashed_command_ = std::make_unique<vh::ControlCommand>();
  bus::ReserveToBounds(state_msg_.get());
  bus::ReserveToBounds(prev_state_msg_.get());
  bus::ReserveToBounds(command_msg_.get());
  bus::ReserveToBounds(stashed_command_.get());
  // Object names never change: write them once.
  const auto& objects = world_->state().objects;
  const size_t no = std::min<size_t>(objects.size(), vh::kMaxObjects);
  state_msg_->objects().resize(no);
  prev_state_msg_->objects().resize(no);
  for (size_t i = 0; i < no; ++i) {
    state_msg_->objects()[i].name(objects[i].name);
    prev_state_msg_->objects()[i].name(objects[i].name);
  }
  if (objects.size() > vh::kMaxObjects)
    spdlog::warn("physics: {} objects, the state reports the first {}", objects.size(),
                 vh::kMaxObjects);

  health_ = std::make_unique<bus::HealthReporter>(bus, "physics");
  auto add = [&](const char* name, const std::atomic<uint64_t>* c) { health_->AddCounter(name, c); };
  add("steps", &counters_.steps);
  add("commands_used", &counters_.commands_used);
  add("commands_rejected", &counters_.commands_rejected);
  add("commands_out_of_step", &counters_.commands_out_of_step);
  add("state_repeats", &counters_.state_repeats);
  add("lockstep_timeouts", &counters_.lockstep_timeouts);
  add("safe_hold_entries", &counters_.safe_hold_entries);
  add("safe_hold_steps", &counters_.safe_hold_steps);
  add("overruns", &counters_.overruns);
  add("loop.long_iterations", &counters_.long_iterations);
  add("loop.work_max_us", &counters_.work_max_us);
  add("loop.late_wakes", &counters_.late_wakes);
  add("loop.wake_late_max_us", &counters_.wake_late_max_us);
  add("publish_failures", &counters_.publish_failures);
  add("diverged", &counters_.diverged);
  health_->AddCounter("torques_clamped", [w = world_.get()] { return w->counters().clamped_torques; });
  health_->AddCounter("contacts_dropped", [w = world_.get()] { return w->counters().contacts_dropped; });
  health_->AddReader("command", *command_reader_);
  // Who can reach physics' command input: the matched command writers (1, the controller,
  // in a running system; a foreign writer that got through makes it 2) and every valid
  // command received (tests/faults/secure_multihost.py asserts on both).
  const bus::ReaderBase* cr = command_reader_.get();
  health_->AddCounter("command.writers", [cr] { return std::uint64_t(cr->counters().matched_writers); });
  health_->AddCounter("command.received", [cr] { return cr->counters().received; });
}

PhysicsNode::~PhysicsNode() = default;

bool PhysicsNode::CommandValid() const noexcept {
  const auto& tau = command_msg_->tau_Nm();
  if (static_cast<int>(tau.size()) != model_.nj()) return false;
  for (double t : tau)
    if (!std::isfinite(t)) return false;
  return true;
}

void PhysicsNode::EnterSafeHold() noexcept {
  if (in_safe_hold_) return;
  in_safe_hold_ = true;
  ramp_left_ = 0;
  safe_.SetReference(world_->state().q.tail(model_.nj()));
  ++counters_.safe_hold_entries;
  if (health_) health_->SetState(bus::ServiceState::kSafe, "commands stale: safe hold");
}

// Chooses the torque and steps. have_command: command_msg_ holds a fresh sample for this
// step (not yet validated). timed_out: lockstep wait failed (fault).
NodeStatus PhysicsNode::Advance(bool have_command, bool timed_out, int64_t now_ns,
                                 bool startup) noexcept {
  const SimState& s = world_->state();
  const int nj = model_.nj();
  NodeStatus status = NodeStatus::kOk;
  double left = 0, right = 0;
  FootSupportShares(model_, s, &left, &right);

  if (have_command) {
    if (CommandValid()) {
      for (int j = 0; j < nj; ++j) tau_cmd_(j) = command_msg_->tau_Nm()[static_cast<size_t>(j)];
      have_good_command_ = true;
      good_command_step_ = command_msg_->header().step();
      good_command_time_ns_ = now_ns;
      ++counters_.commands_used;
    } else {
      ++counters_.commands_rejected;
    }
  }

  if (config_.posture_hold.enabled) {
    posture_.Compute(s.q, s.v, left, right, tau_);
  } else if (startup) {
    safe_.Compute(s.q, s.v, left, right, tau_);
  } else {
    bool stale = timed_out || !have_good_command_;
    if (config_.mode == NodeConfig::Mode::kRealtime && have_good_command_) {
      const double age_s = 1e-9 * static_cast<double>(now_ns - good_command_time_ns_);
      stale = age_s > config_.safe_hold.stale_after_s || !command_reader_->writer_alive();
    }
    if (stale) {
      EnterSafeHold();
      safe_.Compute(s.q, s.v, left, right, tau_);
      ++counters_.safe_hold_steps;
      status = timed_out ? NodeStatus::kFault : NodeStatus::kSafeHold;
    } else {
      if (in_safe_hold_) {  // commands are back: blend from the hold
        in_safe_hold_ = false;
        ramp_left_ = ramp_steps_;
        if (health_) health_->SetState(bus::ServiceState::kRunning, "commands resumed");
      }
      tau_ = tau_cmd_;
      if (ramp_left_ > 0) {
        safe_.Compute(s.q, s.v, left, right, tau_hold_);
        const double a = 1.0 - static_cast<double>(ramp_left_) / static_cast<double>(ramp_steps_ + 1);
        tau_ = a * tau_cmd_ + (1.0 - a) * tau_hold_;
        --ramp_left_;
      }
      applied_command_step_ = good_command_step_;
    }
  }
  const StepStatus st = world_->Step(tau_);
  ++counters_.steps;
  if (st == StepStatus::kDiverged) {
    ++counters_.diverged;
    if (health_) health_->SetState(bus::ServiceState::kFault, "simulation diverged");
    return NodeStatus::kDiverged;
  }
  return status;
}

void PhysicsNode::PublishState() noexcept {
  const SimState& s = world_->state();
  vh::PhysicsState& m = *state_msg_;
  const int nj = model_.nj();
  m.header().step(s.step);
  m.header().sim_time_ns(s.step * static_cast<uint64_t>(StepNs(config_)));
  m.header().wall_time_ns(static_cast<uint64_t>(bus::WallNs()));
  m.header().source_id(bus::ProcessSourceId());
  m.command_step(applied_command_step_);
  m.q().resize(static_cast<size_t>(nj));
  m.qdot().resize(static_cast<size_t>(nj));
  m.applied_torque_Nm().resize(static_cast<size_t>(nj));
  for (int j = 0; j < nj; ++j) {
    m.q()[static_cast<size_t>(j)] = s.q(7 + j);
    m.qdot()[static_cast<size_t>(j)] = s.v(6 + j);
    m.applied_torque_Nm()[static_cast<size_t>(j)] = s.tau_applied(j);
  }
  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.translation() = s.q.head<3>();
  X.linear() = Eigen::Quaterniond(s.q(6), s.q(3), s.q(4), s.q(5)).toRotationMatrix();
  Set(m.base_pose(), X);
  Set(m.base_twist().linear(), Eigen::Vector3d(s.v.head<3>()));
  Set(m.base_twist().angular(), Eigen::Vector3d(s.v.segment<3>(3)));
  Set(m.com(), s.com);
  const size_t nc = static_cast<size_t>(std::min<int>(s.num_contacts, static_cast<int>(vh::kMaxContacts)));
  m.contacts().resize(nc);
  for (size_t i = 0; i < nc; ++i) {
    const Contact& c = s.contacts[i];
    vh::Contact& o = m.contacts()[i];
    o.body_a(c.body_a);
    o.body_b(c.body_b);
    Set(o.point(), c.point);
    Set(o.normal(), c.normal);
    o.normal_force_N(c.normal_force_N);
    Set(o.friction_force_N(), c.friction_force_N);
    o.penetration_m(c.penetration_m);
  }
  for (size_t i = 0; i < m.objects().size(); ++i) {
    const ObjectState& os = s.objects[i];
    Set(m.objects()[i].pose(), os.X_world_object);
    Set(m.objects()[i].twist().linear(), os.linear_velocity);
    Set(m.objects()[i].twist().angular(), os.angular_velocity);
  }
  m.safe_hold(in_safe_hold_);
  digest_.Add(m);
  if (!state_writer_->Write(m)) ++counters_.publish_failures;
  if (preview_writer_ && s.step % preview_every_ == 0) preview_writer_->Write(m);
}

NodeStatus PhysicsNode::StepLockstep() noexcept {
  if (config_.posture_hold.enabled) {
    PublishState();
    return Advance(false, false, bus::MonotonicNs());
  }
  const uint64_t k = world_->state().step;
  // Pipelined: keep state k - 1 (the last one published) for re-publication. The copy
  // reuses the reserved storage of the same bounds: no allocation.
  if (config_.CommandDelaySteps() > 0 && k > 0) {
    *prev_state_msg_ = *state_msg_;
    have_prev_state_ = true;
  }
  PublishState();
  // Pipelined: the command applied now answers the state of step k - delay; before the
  // first answer, the safe hold's torque (a function of the state alone: deterministic).
  const uint64_t delay = static_cast<uint64_t>(config_.CommandDelaySteps());
  if (k < delay) return Advance(false, false, bus::MonotonicNs(), /*startup=*/true);
  const uint64_t want = k - delay;
  // Re-publication backs off (x2 up to 32x repeat_s): on a starved machine a fixed 2 ms
  // period floods the controller with copies of the same state.
  auto repeat = std::chrono::nanoseconds(std::llround(config_.lockstep_repeat_s * 1e9));
  const auto max_repeat = 32 * repeat;
  const int64_t deadline = bus::MonotonicNs() + std::llround(config_.lockstep_timeout_s * 1e9);
  // Commands come in order; one that answers a later state than the one wanted (its
  // predecessor was lost) waits in the stash for the next step.
  if (have_stash_ && stashed_command_->header().step() < want) have_stash_ = false;
  if (have_stash_ && stashed_command_->header().step() == want) {
    std::swap(*stashed_command_, *command_msg_);
    have_stash_ = false;
    return Advance(true, false, bus::MonotonicNs());
  }
  for (;;) {
    const int64_t left = deadline - bus::MonotonicNs();
    if (left <= 0) break;
    const auto wait = std::min<std::chrono::nanoseconds>(repeat, std::chrono::nanoseconds(left));
    if (!command_reader_->WaitForNext(wait, command_msg_.get())) {
      // Lost state or command: re-publish state k (the controller answers idempotently,
      // and re-sends the answer before it too).
      ++counters_.state_repeats;
      Republish();
      repeat = std::min(2 * repeat, max_repeat);
      continue;
    }
    const uint64_t got = command_msg_->header().step();
    if (got == want) return Advance(true, false, bus::MonotonicNs());
    if (got > want) {
      ++counters_.commands_out_of_step;
      std::swap(*command_msg_, *stashed_command_);
      have_stash_ = true;
      Republish();
    }
    // got < want: a re-sent answer already used: dropped.
  }
  ++counters_.lockstep_timeouts;
  if (health_) health_->SetState(bus::ServiceState::kFault, "lockstep: command timeout");
  const NodeStatus st = Advance(false, true, bus::MonotonicNs());
  return st == NodeStatus::kDiverged ? st : NodeStatus::kFault;
}

// Lockstep re-publication while waiting: state k, and in pipelined lockstep state k - 1
// before it (the one whose answer is awaited; the controller ignores it if it answered it).
void PhysicsNode::Republish() noexcept {
  if (config_.CommandDelaySteps() > 0 && have_prev_state_ &&
      prev_state_msg_->header().step() + 1 == state_msg_->header().step()) {
    if (!state_writer_->Write(*prev_state_msg_)) ++counters_.publish_failures;
  }
  PublishState();
}

NodeStatus PhysicsNode::StepRealtime(int64_t now_ns) noexcept {
  const bool fresh = command_reader_->TakeLatest(command_msg_.get());
  const NodeStatus st = Advance(fresh, false, now_ns);
  PublishState();
  return st;
}

int PhysicsNode::Run() {
  health_->Start();
  health_->SetState(bus::ServiceState::kRunning,
                    config_.mode == NodeConfig::Mode::kRealtime ? "realtime"
                    : config_.CommandDelaySteps()               ? "lockstep (pipelined)"
                                                                : "lockstep");
  const uint64_t max = config_.max_steps;
  int rc = 0;
  if (config_.mode == NodeConfig::Mode::kLockstep) {
    spdlog::info("physics: lockstep ({}: command delay {} step), {} joints, step {} s",
                 config_.CommandDelaySteps() ? "pipelined" : "sequential", config_.CommandDelaySteps(),
                 model_.nj(), config_.world.step_s);
    if (!WaitForStart()) {
      health_->SetState(bus::ServiceState::kFault, "lockstep: start barrier timed out");
      return 2;
    }
    while (!bus::StopRequested() && (max == 0 || world_->state().step < max)) {
      if (StepLockstep() == NodeStatus::kDiverged) {
        rc = 1;
        break;
      }
    }
    PublishState();
    if (rc == 0 && max != 0 && world_->state().step >= max) LingerAtEnd();
  } else {
    spdlog::info("physics: realtime at {} Hz, {} joints", 1.0 / config_.world.step_s, model_.nj());
    bus::RateLoop loop({.rate_hz = 1.0 / config_.world.step_s, .realtime = config_.rt_scheduling,
                    .priority = bus::kLoopThreadPriority});
    if (config_.rt_scheduling && !loop.realtime_active())
      spdlog::warn("physics: realtime scheduling not active: {}", loop.realtime_error());
    // The loop's late wake-ups and long iterations with their times, in the log (the soak
    // times them against its machine-stall probe).
    bus::LoopEventLog loop_events(loop, "physics");
    PublishState();
    while (loop.WaitNext() && (max == 0 || world_->state().step < max)) {
      if (StepRealtime(bus::MonotonicNs()) == NodeStatus::kDiverged) {
        rc = 1;
        break;
      }
      counters_.overruns.store(loop.overruns(), std::memory_order_relaxed);
      counters_.long_iterations.store(loop.long_iterations_counter()->load(std::memory_order_relaxed),
                                      std::memory_order_relaxed);
      counters_.work_max_us.store(loop.work_max_us_counter()->load(std::memory_order_relaxed),
                                  std::memory_order_relaxed);
      counters_.late_wakes.store(loop.late_wakes_counter()->load(std::memory_order_relaxed),
                                 std::memory_order_relaxed);
      counters_.wake_late_max_us.store(loop.wake_late_max_us_counter()->load(std::memory_order_relaxed),
                                       std::memory_order_relaxed);
    }
  }
  health_->SetState(bus::ServiceState::kStopping, rc ? "diverged" : "stopped");
  spdlog::info("physics: {} steps, {} commands used, {} rejected, {} lockstep timeouts, {} "
               "safe-hold entries, {} overruns",
               counters_.steps.load(), counters_.commands_used.load(),
               counters_.commands_rejected.load(), counters_.lockstep_timeouts.load(),
               counters_.safe_hold_entries.load(), counters_.overruns.load());
  // One line a user can compare between runs, machines or commits (issue 20).
  spdlog::info("physics: state digest {}", digest_.ToString());
  return rc;
}

void PhysicsNode::LingerAtEnd() {
  // After the run (not a 1 kHz path): the final state again, so that a reader that lost it
  // (best effort) still sees the run's end. Readers ignore repeats (same step).
  const int64_t end = bus::MonotonicNs() + std::llround(config_.lockstep_end_linger_s * 1e9);
  auto period = std::chrono::nanoseconds(std::llround(std::max(config_.lockstep_repeat_s, 1e-3) * 1e9));
  int64_t next = bus::MonotonicNs() + period.count();
  uint64_t sent = 0;
  while (!bus::StopRequested() && bus::MonotonicNs() < end &&
         state_writer_->counters().matched_readers > 0) {
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
    if (bus::MonotonicNs() < next) continue;
    PublishState();
    ++sent;
    period = std::min(2 * period, std::chrono::nanoseconds(100'000'000));
    next = bus::MonotonicNs() + period.count();
  }
  if (sent) spdlog::info("physics: final state re-published {} times after the last step", sent);
}

bool PhysicsNode::WaitForStart() {
  const auto& names = config_.lockstep_start_after;
  const int readers = config_.lockstep_start_readers;
  if (names.empty() && readers <= 0) return true;
  const int64_t deadline = bus::MonotonicNs() + std::llround(config_.lockstep_start_timeout_s * 1e9);
  std::vector<bool> ready(names.size(), false);
  std::unique_ptr<bus::Reader<vh::Health>> health_reader;
  if (!names.empty()) {
    bus::ReaderOptions fifo;
    fifo.queue_depth = 256;
    health_reader = bus_.CreateReader<vh::Health>(bus::kTopicHealth, bus::kProfileHealth, fifo);
  }
  vh::Health h;
  bus::ReserveToBounds(&h);
  std::string list;
  for (const auto& n : names) list += (list.empty() ? "" : ", ") + n;
  spdlog::info("physics: waiting for {}{}{} state readers before step 0", list,
               names.empty() ? "" : " and ", readers);
  auto missing = [&] {
    std::string m;
    for (size_t i = 0; i < names.size(); ++i)
      if (!ready[i]) m += (m.empty() ? "" : ", ") + names[i];
    return m;
  };
  while (!bus::StopRequested()) {
    if (health_reader) {
      while (health_reader->TakeNext(&h)) {
        const bool up = h.state() == vh::SERVICE_RUNNING || h.state() == vh::SERVICE_DEGRADED;
        for (size_t i = 0; i < names.size(); ++i)
          if (names[i] == h.service().c_str()) ready[i] = up || ready[i];
      }
    }
    const bool all = std::all_of(ready.begin(), ready.end(), [](bool b) { return b; });
    const int matched = static_cast<int>(state_writer_->counters().matched_readers);
    if (all && matched >= readers) {
      spdlog::info("physics: every service is ready ({} state readers): starting", matched);
      return true;
    }
    if (bus::MonotonicNs() > deadline) {
      spdlog::error("physics: lockstep start: after {} s still waiting for: {}{} state readers "
                    "matched ({} wanted)",
                    config_.lockstep_start_timeout_s, all ? "no service; " : missing() + "; ", matched,
                    readers);
      return false;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

NodeParts LoadNodeParts(const NodeConfig& c) {
  NodeParts parts;
  if (!c.urdf.empty()) {
    parts.model = std::make_unique<manikin::Model>(manikin::Model::FromUrdfFile(c.urdf, c.role_map));
  } else {
    manikin::AnthropometricSpec spec;
    spec.stature_m = c.stature_m;
    spec.mass_kg = c.mass_kg;
    spec.sex = c.sex == "female" ? manikin::Sex::kFemale : manikin::Sex::kMale;
    parts.model = std::make_unique<manikin::Model>(manikin::GenerateModel(spec));
  }
  parts.scene = c.scene.empty() ? Scene{} : LoadScene(c.scene);
  return parts;
}

}  // namespace vh::physics
