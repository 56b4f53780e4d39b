// In-process closed loop of the controller core against the physics core (Bullet) on the
// dwarf_balance scenario (deploy/scenarios/dwarf_balance): a 1.90 m actor's reach clip
// retargeted raw onto a 1.20 m / 25 kg avatar, run for the whole clip (9 s at 1 kHz) with
// and without the balance constraint.
//
// Set-up is what ./vh demo does (deploy/demo/demo.py), in C++, into a temporary
// directory: the avatar URDF from scenario.yaml's avatar {stature_m, mass_kg, sex} (the
// same generator vh-manikin calls), the config templates with their placeholders
// expanded (mode lockstep) and the variant's overrides merged in (balance_off:
// controller.balance.enabled false), written as physics.yaml / controller.yaml and loaded
// by the cores' own loaders. The loop is deploy/bench/cosim.cpp's RunInProcess: targets
// from the clip sampled at the simulated time -> controller step on the simulated state
// and Bullet's foot contacts -> physics step with the torques sent. (Over DDS the gateway
// publishes the clip's 120 Hz frames and the controller node interpolates between them, so
// the distributed run's numbers differ slightly, same binaries and configs.)
//
// The oracle is Bullet: the standing height and the support limit are measured on the
// simulated state, the controller's one-step predictions (delta_next, foot wrenches) are
// compared with what the simulation then did.
#include <gtest/gtest.h>
#include <unistd.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "vh/controller/config.h"
#include "vh/controller/contacts.h"
#include "vh/controller/controller.h"
#include "vh/inproc/cosim.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/model.h"
#include "vh/physics/config.h"
#include "vh/physics/node.h"
#include "vh/physics/world.h"

namespace fs = std::filesystem;

namespace {

const fs::path kScenarioDir = fs::path(VH_SOURCE_DIR) / "deploy" / "scenarios" / "dwarf_balance";

// ---------------------------------------------------------------------------------------
// Scenario expansion (deploy/demo/demo.py: expand, deep_merge, write_configs).

using Context = std::map<std::string, std::string>;

// "{name}" -> ctx[name] in a string, like Python's str.format with keyword arguments.
std::string ExpandString(const std::string& s, const Context& ctx, const std::string& where) {
  std::string out;
  std::size_t i = 0;
  while (i < s.size()) {
    const std::size_t open = s.find('{', i);
    if (open == std::string::npos) {
      out += s.substr(i);
      break;
    }
    const std::size_t close = s.find('}', open);
    if (close == std::string::npos) throw std::runtime_error(where + ": unclosed placeholder in '" + s + "'");
    out += s.substr(i, open - i);
    const std::string key = s.substr(open + 1, close - open - 1);
    const auto it = ctx.find(key);
    if (it == ctx.end()) throw std::runtime_error(where + ": unknown placeholder {" + key + "} in '" + s + "'");
    out += it->second;
    i = close + 1;
  }
  return out;
}

YAML::Node Expand(const YAML::Node& n, const Context& ctx, const std::string& where) {
  if (n.IsScalar()) {
    const std::string v = n.Scalar();
    if (v.find('{') == std::string::npos) return YAML::Clone(n);
    return YAML::Node(ExpandString(v, ctx, where));
  }
  if (n.IsSequence()) {
    YAML::Node out(YAML::NodeType::Sequence);
    for (const auto& e : n) out.push_back(Expand(e, ctx, where));
    return out;
  }
  if (n.IsMap()) {
    YAML::Node out(YAML::NodeType::Map);
    for (const auto& kv : n) out[kv.first.Scalar()] = Expand(kv.second, ctx, where);
    return out;
  }
  return YAML::Clone(n);
}

// over's keys merged into base, recursively (over wins), like demo.py's deep_merge.
void DeepMerge(YAML::Node base, const YAML::Node& over) {
  for (const auto& kv : over) {
    const std::string key = kv.first.Scalar();
    if (base[key] && base[key].IsMap() && kv.second.IsMap()) {
      DeepMerge(base[key], kv.second);
    } else {
      base[key] = YAML::Clone(kv.second);
    }
  }
}

struct VariantFiles {
  fs::path dir, urdf, physics, controller, clip, gateway;
  double duration_s = 0, fall_ratio = 0.8;
};

// Generates the avatar and writes the variant's configs into dir, as ./vh demo does.
VariantFiles WriteVariant(const std::string& variant, const fs::path& dir) {
  const std::string scen_path = (kScenarioDir / "scenario.yaml").string();
  const YAML::Node sc = YAML::LoadFile(scen_path);
  VariantFiles vf;
  vf.dir = dir;
  fs::create_directories(dir);
  vf.duration_s = sc["duration_s"].as<double>();
  if (sc["probe"] && sc["probe"]["fall_ratio"]) vf.fall_ratio = sc["probe"]["fall_ratio"].as<double>();

  // Avatar: vh-manikin --stature S --mass M --sex X -o avatar.urdf (the same generator).
  vh::manikin::AnthropometricSpec spec;
  spec.stature_m = sc["avatar"]["stature_m"].as<double>();
  spec.mass_kg = sc["avatar"]["mass_kg"].as<double>();
  spec.sex = sc["avatar"]["sex"].as<std::string>("m") == "f" ? vh::manikin::Sex::kFemale : vh::manikin::Sex::kMale;
  vf.urdf = dir / "avatar.urdf";
  std::ofstream(vf.urdf) << vh::manikin::GenerateUrdf(spec);

  Context ctx{{"scenario_dir", kScenarioDir.string()},
              {"out_dir", dir.string()},
              {"urdf", vf.urdf.string()},
              {"root", VH_SOURCE_DIR},
              {"shared_data", VH_SHARED_DATA_DIR},
              {"mode", "lockstep"},
              {"duration_s", sc["duration_s"].Scalar()},
              {"role_map", ""},
              {"variant", variant},
              {"variant_dir", dir.string()}};
  vf.clip = kScenarioDir / ExpandString(sc["clip"] ? sc["clip"].Scalar() : "clip.bvh", ctx, scen_path);
  vf.gateway = kScenarioDir / ExpandString(sc["gateway"] ? sc["gateway"].Scalar() : "gateway.yaml", ctx, scen_path);
  ctx["clip"] = vf.clip.string();
  ctx["gateway"] = vf.gateway.string();

  YAML::Node var;
  bool found = false;
  for (const auto& v : sc["variants"]) {
    if (v["name"].Scalar() != variant) continue;
    var = YAML::Node(v);
    found = true;
  }
  if (!found) throw std::runtime_error(scen_path + ": no variant '" + variant + "'");
  for (const auto& kv : sc["configs"]) {
    const std::string cname = kv.first.Scalar();
    const fs::path src = kScenarioDir / kv.second.Scalar();
    YAML::Node doc = Expand(YAML::LoadFile(src.string()), ctx, src.string());
    if (var["overrides"] && var["overrides"][cname])
      DeepMerge(doc, Expand(var["overrides"][cname], ctx, scen_path));
    YAML::Emitter em;
    em << doc;
    const fs::path dst = dir / (cname + ".yaml");
    std::ofstream(dst) << "# generated by tests/closed_loop from " << src.string() << "\n" << em.c_str() << "\n";
    if (cname == "physics") vf.physics = dst;
    if (cname == "controller") vf.controller = dst;
  }
  if (vf.physics.empty() || vf.controller.empty()) throw std::runtime_error(scen_path + ": configs lack physics/controller");
  return vf;
}

// ---------------------------------------------------------------------------------------
// The closed loop.

using Wrench = Eigen::Matrix<double, 6, 1>;

// One control step k: what the controller computed on state k and what Bullet did in the
// step k -> k+1 under those torques.
struct StepRecord {
  double t = 0;
  double delta = 0, delta_over_d2 = 0, delta_next = 0, delta_next_free = 0, d = 0;
  std::array<bool, 2> held{};          // diag.foot_support at k
  std::array<int, 2> points{};         // floor contact points of each foot in state k
  std::array<int, 2> points_after{};   // ... in state k+1
  int clamped_joints = 0;              // controller's clamp at k
  bool world_clamped = false;          // Bullet's clamp in step k (should never add any)
  std::array<Wrench, 2> predicted{};   // diag.foot_wrench at k (sole frame)
  std::array<Wrench, 2> measured{};    // Bullet's contact wrench during step k, sole frame at k+1
  // Effects the controller does not model, in step k: joints whose Bullet limit row exists
  // (the joint within 2 |qdot| h + 0.01 rad of a limit at k, physics/src/joint_limit.cpp),
  // and manikin contacts other than feet on the floor (self-collision, hands on the floor).
  int limit_rows = 0;
  int other_contacts = 0;
  double dtau = 0;     // max |tau_k - tau_{k-1}| [N m]
  vh::controller::StepStatus status = vh::controller::StepStatus::kOk;
};

struct RunResult {
  std::string variant;
  int steps = 0;
  double wall_s = 0;
  double standing_pelvis_z = 0, min_pelvis_z = 1e9;
  double min_delta_over_d2 = 1e9;
  // Controller steps not kOk once both feet were first held (before: kNoSupport, the
  // state after Reset has no contacts yet), physics steps not kOk.
  int controller_not_ok = 0, world_not_ok = 0;
  int first_held_step = -1;
  // While both feet are held: the smallest delta/d^2 (before a fall, where the support
  // and delta stop meaning anything).
  double min_delta_over_d2_held = 1e9;
  // Steps with a Bullet limit row per joint (see StepRecord::limit_rows).
  std::vector<int> limit_steps;
  std::vector<std::string> joint_names;
  // Base torques: steps where generalized.head<6>() != 0 or generalized.tail(nj) != tau.
  int base_nonzero_steps = 0, tail_mismatch_steps = 0;
  double max_base_abs = 0, max_tail_abs_diff = 0;
  std::vector<StepRecord> rec;
};

// Ground wrench Bullet applied on each foot during the last step (sum over that foot's
// floor contacts of normal + friction force), in the foot's sole frame at the current
// pose, moment about the sole origin; and the number of contact points per foot.
// Returns the number of the manikin's other contacts (not a foot against the floor).
int MeasuredFootWrenches(const vh::manikin::Model& model, const vh::physics::World& world,
                          std::array<Wrench, 2>* w, std::array<int, 2>* points) {
  const auto& s = world.state();
  Eigen::Vector3d F[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Vector3d M[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  Eigen::Isometry3d X[2];
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(f == 0 ? vh::manikin::Role::kLeftFoot : vh::manikin::Role::kRightFoot);
    X[f] = world.LinkPose(sole.link) * sole.X_link_sole;
    (*points)[f] = 0;
  }
  int others = 0;
  for (int c = 0; c < s.num_contacts; ++c) {
    const auto& ct = s.contacts[static_cast<std::size_t>(c)];
    const bool a_link = ct.body_a >= 0 && ct.body_a < model.num_links();
    const bool b_link = ct.body_b >= 0 && ct.body_b < model.num_links();
    if (a_link == b_link) {  // self-collision or object-object
      if (a_link) ++others;
      continue;
    }
    const int link = a_link ? ct.body_a : ct.body_b;
    const int f = vh::controller::FootOfLink(model, link);
    if (f < 0) {
      ++others;
      continue;
    }
    // Forces are on body a; on the foot when it is body b they are the opposite.
    const Eigen::Vector3d on_a = ct.normal_force_N * ct.normal + ct.friction_force_N;
    const Eigen::Vector3d on_foot = a_link ? on_a : Eigen::Vector3d(-on_a);
    F[f] += on_foot;
    M[f] += (ct.point - X[f].translation()).cross(on_foot);
    ++(*points)[f];
  }
  for (int f = 0; f < 2; ++f) {
    const Eigen::Matrix3d Rt = X[f].linear().transpose();
    (*w)[f].head<3>() = Rt * F[f];
    (*w)[f].tail<3>() = Rt * M[f];
  }
  return others;
}

// delay_steps 1: physics steps with the command that answered the previous state (what a
// realtime run does whenever the controller's answer misses its period).
RunResult RunVariant(const std::string& variant, int delay_steps = 0) {
  const fs::path dir = fs::temp_directory_path() /
                       ("vh-closed-loop-" + std::to_string(getpid()) + "-" + variant + "-" + std::to_string(delay_steps));
  struct RemoveOnExit {
    fs::path p;
    ~RemoveOnExit() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{dir};
  fs::remove_all(dir);
  const VariantFiles vf = WriteVariant(variant, dir);

  const auto pcfg = vh::physics::LoadNodeConfig(vf.physics.string());
  auto parts = vh::physics::LoadNodeParts(pcfg);
  const vh::manikin::Model& model = *parts.model;
  auto world = vh::physics::World::Create(model, parts.scene, pcfg.world);
  world->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  const auto ccfg = vh::controller::LoadControllerConfig(vf.controller.string());
  auto ctrl = vh::controller::Controller::Create(model, ccfg);
  auto cmd = ctrl->MakeCommand();

  vh::inproc::ClipTargets clip(vf.clip.string(), vf.gateway.string());
  vh::mocap::TargetSet mts;
  const vh::inproc::RoleMask all = vh::inproc::AllRoles();
  const int nj = model.nj();

  vh::controller::RobotState st;
  vh::controller::TargetSet targets;
  const double h = pcfg.world.step_s;
  RunResult r;
  r.variant = variant;
  r.steps = static_cast<int>(std::llround(vf.duration_s / h));
  r.rec.resize(static_cast<std::size_t>(r.steps));
  r.limit_steps.assign(static_cast<std::size_t>(nj), 0);
  Eigen::VectorXd applied = Eigen::VectorXd::Zero(nj);
  r.joint_names = model.joint_names();
  std::array<int, 2> points{};
  std::array<Wrench, 2> unused{};
  MeasuredFootWrenches(model, *world, &unused, &points);
  Eigen::VectorXd tau_prev = Eigen::VectorXd::Zero(nj);
  const auto t0 = std::chrono::steady_clock::now();
  for (int k = 0; k < r.steps; ++k) {
    const auto& s = world->state();
    const double t = s.time_s;
    clip.At(t, &mts);
    vh::inproc::ToControllerTargets(mts, all, &targets);
    vh::inproc::ToRobotState(model, s, &st);
    const auto stc = ctrl->Step(st, targets, &cmd);

    auto& e = r.rec[static_cast<std::size_t>(k)];
    const auto& d = cmd.diag;
    e.t = t;
    e.delta = d.delta;
    e.delta_over_d2 = d.delta_over_d2;
    e.delta_next = d.delta_next;
    e.delta_next_free = d.delta_next_free;
    e.d = d.d;
    e.held = d.foot_support;
    e.points = points;
    e.clamped_joints = d.clamped_joints;
    e.predicted = d.foot_wrench;
    e.status = stc;
    if (r.first_held_step < 0 && d.foot_support[0] && d.foot_support[1]) r.first_held_step = k;
    if (r.first_held_step >= 0 && stc != vh::controller::StepStatus::kOk) ++r.controller_not_ok;
    r.min_delta_over_d2 = std::min(r.min_delta_over_d2, d.delta_over_d2);
    if (d.foot_support[0] && d.foot_support[1] && d.support_valid)
      r.min_delta_over_d2_held = std::min(r.min_delta_over_d2_held, d.delta_over_d2);
    if (k == 0) r.standing_pelvis_z = s.q(2);
    r.min_pelvis_z = std::min(r.min_pelvis_z, s.q(2));

    // The unactuated base gets exactly nothing; the joint part is the torque sent.
    const double base_abs = cmd.generalized.head<6>().cwiseAbs().maxCoeff();
    if (!(base_abs == 0.0)) ++r.base_nonzero_steps;
    r.max_base_abs = std::max(r.max_base_abs, base_abs);
    const double tail_diff = (cmd.generalized.tail(nj) - cmd.tau).cwiseAbs().maxCoeff();
    if (!(cmd.generalized.tail(nj).array() == cmd.tau.array()).all()) ++r.tail_mismatch_steps;
    r.max_tail_abs_diff = std::max(r.max_tail_abs_diff, tail_diff);

    for (int j = 0; j < nj; ++j) {
      const double q = s.q(7 + j), reach = 2 * std::abs(s.v(6 + j)) * h + 0.01;
      if (model.lower_limits()[j] < model.upper_limits()[j] &&
          (q - model.lower_limits()[j] <= reach || model.upper_limits()[j] - q <= reach)) {
        ++e.limit_rows;
        ++r.limit_steps[static_cast<std::size_t>(j)];
      }
    }
    e.dtau = k == 0 ? 0.0 : (cmd.tau - tau_prev).cwiseAbs().maxCoeff();
    tau_prev = cmd.tau;
    const auto clamped_before = world->counters().clamped_torques;
    const Eigen::VectorXd& tau = delay_steps > 0 && k > 0 ? applied : cmd.tau;  // the last answer
    if (world->Step(tau) != vh::physics::StepStatus::kOk) ++r.world_not_ok;
    applied = cmd.tau;
    e.world_clamped = world->counters().clamped_torques != clamped_before;
    e.other_contacts = MeasuredFootWrenches(model, *world, &e.measured, &points);
    e.points_after = points;
  }
  r.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf("[%s] %d steps (%.1f s simulated) in %.2f s wall; pelvis standing %.4f m, min %.4f m (%.3f); "
              "min delta/d^2 %.4f (%.4f while both feet held); both feet held from step %d; controller steps not ok "
              "after that %d, physics steps not ok %d\n",
              variant.c_str(), r.steps, r.steps * h, r.wall_s, r.standing_pelvis_z, r.min_pelvis_z,
              r.min_pelvis_z / r.standing_pelvis_z, r.min_delta_over_d2, r.min_delta_over_d2_held, r.first_held_step,
              r.controller_not_ok, r.world_not_ok);
  return r;
}

// Each variant runs once per test binary, shared by the tests.
const RunResult& BalanceOn() {
  static const RunResult r = RunVariant("balance_on");
  return r;
}
const RunResult& BalanceOff() {
  static const RunResult r = RunVariant("balance_off");
  return r;
}
const RunResult& BalanceOnDelayed() {
  static const RunResult r = RunVariant("balance_on", 1);
  return r;
}

double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto i = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())) - 1);
  return v[std::min(i, v.size() - 1)];
}

}  // namespace

// With balance the avatar stays up; without it the same motion breaks the support limit
// (the scenario's acceptance checks, here on the in-process loop).
TEST(DwarfBalance, WithBalanceStandsWithoutFalls) {
  const RunResult& on = BalanceOn();
  const RunResult& off = BalanceOff();
  const double fall_ratio = 0.8;  // scenario.yaml probe.fall_ratio
  std::printf("balance on : pelvis min/standing %.4f (fallen below %.2f: %s), min delta/d^2 %.4f "
              "(the paper's >= -0.001 is %s); wall %.2f s for %d steps\n",
              on.min_pelvis_z / on.standing_pelvis_z, fall_ratio,
              on.min_pelvis_z < fall_ratio * on.standing_pelvis_z ? "yes" : "no", on.min_delta_over_d2,
              on.min_delta_over_d2 >= -0.001 ? "met" : "NOT met", on.wall_s, on.steps);
  std::printf("balance off: pelvis min/standing %.4f, min delta/d^2 %.4g (%.4f while both feet held); wall %.2f s\n",
              off.min_pelvis_z / off.standing_pelvis_z, off.min_delta_over_d2, off.min_delta_over_d2_held, off.wall_s);
  RecordProperty("balance_on_min_delta_over_d2", std::to_string(on.min_delta_over_d2));
  RecordProperty("balance_off_min_delta_over_d2", std::to_string(off.min_delta_over_d2));
  RecordProperty("balance_off_min_delta_over_d2_held", std::to_string(off.min_delta_over_d2_held));
  RecordProperty("balance_on_min_pelvis_ratio", std::to_string(on.min_pelvis_z / on.standing_pelvis_z));
  RecordProperty("balance_off_min_pelvis_ratio", std::to_string(off.min_pelvis_z / off.standing_pelvis_z));
  RecordProperty("balance_on_wall_s", std::to_string(on.wall_s));
  // Both feet are held from the first step that has Bullet's contacts, and every step of
  // the balanced run after that is a normal controller step.
  EXPECT_GE(on.first_held_step, 0);
  EXPECT_LE(on.first_held_step, 2);
  EXPECT_EQ(on.controller_not_ok, 0);
  EXPECT_EQ(on.world_not_ok, 0);
  EXPECT_EQ(off.world_not_ok, 0);
  EXPECT_GT(on.standing_pelvis_z, 0.3);
  EXPECT_GE(on.min_pelvis_z, fall_ratio * on.standing_pelvis_z);
  EXPECT_LT(off.min_delta_over_d2, -0.001);
  // ... and already while the feet still stand (not just the meaningless values of a fall).
  EXPECT_LT(off.min_delta_over_d2_held, -0.001);
  // The paper's bound (Fig. 11), at every step. It failed (-0.30 d^2) until the joints
  // resting on their limits (the knees locked straight, the spine on its stop) were kept
  // from being pressed into them (balance.joint_limit_rows): Bullet's limit torques were
  // not in the controller's model, the braking it predicted did not happen, and the CoM
  // crept over the toes.
  EXPECT_GE(on.min_delta_over_d2, -0.001);
}

// One step of command delay (each command applied a step late, as in a realtime run whose
// controller misses its period) must not destabilise the loop. It did: with damping_limit
// 0.4 (the default) the pelvis task's and the posture's dampers on the lumbar and hips added
// up, on the pelvis's pitch, to more than the delayed discrete damper tolerates (d h / m < 1,
// against 2 without delay); the dwarf left the ground within 50 ms. With the scenario's 0.2
// it stands and keeps the paper's bound.
TEST(DwarfBalance, OneStepOfCommandDelayStaysBalanced) {
  const RunResult& on = BalanceOnDelayed();
  std::printf("balance on, commands one step late: pelvis min/standing %.4f, min delta/d^2 %.4f\n",
              on.min_pelvis_z / on.standing_pelvis_z, on.min_delta_over_d2);
  EXPECT_EQ(on.world_not_ok, 0);
  EXPECT_GE(on.min_pelvis_z, 0.8 * on.standing_pelvis_z);
  EXPECT_GE(on.min_delta_over_d2, -0.001);
}

// delta_next (the controller's prediction of delta one step ahead under the torques it
// sent, from its contact-consistent model) against the delta it computes at step k+1 on
// the state Bullet simulated, over the steps where both feet are held at k and k+1 and no
// torque was clamped at k.
//
// Measured (balance on, 8997 steps): |diff|/d^2 p50 8.6e-7, p99 6.1e-6, max 6.3e-4 (t =
// 7.359 s). The largest errors are at steps where a foot's contact set changes (a sole
// corner lifting or touching down: the support ellipse of step k+1 is then another one,
// delta_next_free errs as much there). Before balance.joint_limit_rows kept the joints
// resting on their limits from being pressed into them, Bullet's limit torques were
// missing from the model and p99 was 1.1e-4, max 1.9e-3. Holding delta (delta_{k+1} =
// delta_k) errs by p99 1.2e-3, so the bounds below (p99 5x better than holding) still
// demand a real prediction. Note: one step is short, so delta_next is dominated by the
// position and velocity; a plain linear extrapolation of the last two deltas does about
// as well (p99 6.9e-6). The acceleration the model predicts is checked through the foot
// wrenches (PredictedFootWrenchMatchesBullet).
TEST(DwarfBalance, DeltaNextPredictsTheSimulation) {
  const RunResult& on = BalanceOn();
  std::vector<double> err, err_nolim, err_free, err_hold, err_linear;
  double max_err = 0, max_t = 0;
  int skipped_support = 0, skipped_clamp = 0;
  for (std::size_t k = 0; k + 1 < on.rec.size(); ++k) {
    const auto& a = on.rec[k];
    const auto& b = on.rec[k + 1];
    if (!(a.held[0] && a.held[1] && b.held[0] && b.held[1])) {
      ++skipped_support;
      continue;
    }
    if (a.clamped_joints > 0 || a.world_clamped) {
      ++skipped_clamp;
      continue;
    }
    const double d2 = a.d * a.d;
    const double e = std::abs(a.delta_next - b.delta) / d2;
    err.push_back(e);
    if (a.limit_rows == 0) err_nolim.push_back(e);
    err_free.push_back(std::abs(a.delta_next_free - b.delta) / d2);
    err_hold.push_back(std::abs(a.delta - b.delta) / d2);
    if (k > 0 && on.rec[k - 1].held[0] && on.rec[k - 1].held[1])
      err_linear.push_back(std::abs(2 * a.delta - on.rec[k - 1].delta - b.delta) / d2);
    if (e > max_err) {
      max_err = e;
      max_t = a.t;
    }
  }
  ASSERT_FALSE(err.empty());
  const double p50 = Percentile(err, 0.5), p99 = Percentile(err, 0.99), p999 = Percentile(err, 0.999);
  std::printf("delta_next vs the next step's delta over %zu steps (skipped: %d without both feet held, %d clamped): "
              "|diff|/d^2 p50 %.2e p99 %.2e p99.9 %.2e max %.2e (t = %.3f s)\n",
              err.size(), skipped_support, skipped_clamp, p50, p99, p999, max_err, max_t);
  std::printf("  without Bullet joint-limit rows (%zu steps): p99 %.2e max %.2e\n", err_nolim.size(),
              Percentile(err_nolim, 0.99), Percentile(err_nolim, 1.0));
  std::printf("  for comparison: delta_next_free (no LCP torque) p99 %.2e max %.2e; holding delta p99 %.2e max %.2e; "
              "linear extrapolation of the last two deltas p99 %.2e max %.2e\n",
              Percentile(err_free, 0.99), Percentile(err_free, 1.0), Percentile(err_hold, 0.99),
              Percentile(err_hold, 1.0), Percentile(err_linear, 0.99), Percentile(err_linear, 1.0));
  RecordProperty("delta_next_err_p50_over_d2", std::to_string(p50));
  RecordProperty("delta_next_err_p99_over_d2", std::to_string(p99));
  RecordProperty("delta_next_err_max_over_d2", std::to_string(max_err));
  EXPECT_GT(err.size(), on.rec.size() * 9 / 10);
  EXPECT_LE(p99, 5e-4);
  EXPECT_LE(max_err, 1e-2);
  EXPECT_LE(p99, Percentile(err_hold, 0.99) / 5);
}

// The base is unactuated: the generalized force sent has exactly zero base entries, and
// its joint part is the torque vector sent, bit for bit, at every step of both runs.
TEST(DwarfBalance, BaseTorquesExactlyZero) {
  for (const RunResult* r : {&BalanceOn(), &BalanceOff()}) {
    std::printf("[%s] %d steps: base entries != 0 at %d steps (max |.| %.3e); joint part != tau at %d steps "
                "(max |diff| %.3e)\n",
                r->variant.c_str(), r->steps, r->base_nonzero_steps, r->max_base_abs, r->tail_mismatch_steps,
                r->max_tail_abs_diff);
    EXPECT_EQ(r->base_nonzero_steps, 0) << r->variant;
    EXPECT_EQ(r->tail_mismatch_steps, 0) << r->variant;
  }
}

// The ground wrench the controller predicts on each held foot for the torques it sent
// (diag.foot_wrench, sole frame) against the contact forces Bullet applied in the
// following step, over the steps where the foot has its 4 corner contacts before and
// after and no torque was clamped. Centre of pressure in the sole plane from the moment
// about the sole origin, (-My, Mx) / Fz, on both sides.
//
// Measured (balance on): over those 14863 foot-steps |dFz| is p50 0.013 N, p99 17 N, max
// 87 N of a mean 123 N; |dFxy| p99 4.7 N. The tail is what the controller's rigid-contact
// model does not contain: (1) a lifted sole edge touching down (2-3 -> 4 points: an impact,
// whose penetration Bullet's ERP works off over the following steps); (2) a knee reaching
// its hyperextension limit (an impact the controller leaves to the simulator); (3) torque
// jumps of 4-6 N m in one step when LCP rows switch, which Bullet's 10-iteration PGS with
// soft contacts answers with a damped oscillation of the total Fz over ~10 steps. Without
// the steps where Bullet has a joint-limit row and other manikin contacts (5104
// foot-steps): |dFz| p50 0.0002 N, p99 5.9 N; |dCOP| p50 0.07 mm, p99 0.37 mm. The bounds
// on that set are p50 50x, p99 1.7x and the COP p99 5x the measured values.
TEST(DwarfBalance, PredictedFootWrenchMatchesBullet) {
  const RunResult& on = BalanceOn();
  struct Errors {
    std::vector<double> fz, cop, fxy;
    double fz_sum = 0, max_fz = 0, max_fz_t = 0, max_cop = 0, max_cop_t = 0;
    void Add(const Wrench& p, const Wrench& m, double t) {
      const double dfz = std::abs(p[2] - m[2]);
      fz.push_back(dfz);
      fz_sum += m[2];
      if (dfz > max_fz) {
        max_fz = dfz;
        max_fz_t = t;
      }
      fxy.push_back((p.head<2>() - m.head<2>()).norm());
      const Eigen::Vector2d cp(-p[4] / p[2], p[3] / p[2]);
      const Eigen::Vector2d cm(-m[4] / m[2], m[3] / m[2]);
      const double dc = (cp - cm).norm();
      cop.push_back(dc);
      if (dc > max_cop) {
        max_cop = dc;
        max_cop_t = t;
      }
    }
    void Print(const char* what) const {
      std::printf("  %s: %zu foot-steps, mean Bullet Fz %.1f N: |dFz| p50 %.4f p90 %.3f p99 %.3f max %.3f N "
                  "(t = %.3f s); |dFxy| p50 %.4f p99 %.3f max %.3f N; |dCOP| p50 %.3f p99 %.3f max %.2f mm (t = %.3f s)\n",
                  what, fz.size(), fz.empty() ? 0.0 : fz_sum / static_cast<double>(fz.size()), Percentile(fz, 0.5),
                  Percentile(fz, 0.9), Percentile(fz, 0.99), max_fz, max_fz_t, Percentile(fxy, 0.5), Percentile(fxy, 0.99),
                  Percentile(fxy, 1.0), 1e3 * Percentile(cop, 0.5), 1e3 * Percentile(cop, 0.99), 1e3 * max_cop, max_cop_t);
    }
  };
  Errors all, clean;
  int limit_steps = 0, jump_steps = 0;
  for (const auto& e : on.rec) {
    if (e.limit_rows > 0) ++limit_steps;
    if (e.dtau > 1.0) ++jump_steps;
    for (std::size_t f = 0; f < 2; ++f) {
      if (!e.held[f] || e.points[f] != 4 || e.points_after[f] != 4) continue;
      if (e.clamped_joints > 0 || e.world_clamped) continue;
      all.Add(e.predicted[f], e.measured[f], e.t);
      if (e.limit_rows == 0 && e.other_contacts == 0) clean.Add(e.predicted[f], e.measured[f], e.t);
    }
  }
  std::printf("predicted foot wrench vs Bullet's contact forces in the next step:\n");
  all.Print("4 points at k and k+1");
  clean.Print("... and no Bullet joint-limit row, no other manikin contact");
  std::printf("  steps with a Bullet joint-limit row: %d of %d; joints:", limit_steps, on.steps);
  for (std::size_t j = 0; j < on.limit_steps.size(); ++j)
    if (on.limit_steps[j] > 0) std::printf(" %s %d", on.joint_names[j].c_str(), on.limit_steps[j]);
  std::printf("\n  steps whose largest joint torque change exceeds 1 N m: %d of %d\n", jump_steps, on.steps);
  RecordProperty("foot_fz_err_p50_N", std::to_string(Percentile(clean.fz, 0.5)));
  RecordProperty("foot_fz_err_p99_N", std::to_string(Percentile(clean.fz, 0.99)));
  RecordProperty("foot_fz_err_max_N", std::to_string(clean.max_fz));
  RecordProperty("foot_cop_err_p99_mm", std::to_string(1e3 * Percentile(clean.cop, 0.99)));
  RecordProperty("foot_fz_err_p99_N_incl_limits", std::to_string(Percentile(all.fz, 0.99)));
  RecordProperty("foot_fxy_err_p99_N_incl_limits", std::to_string(Percentile(all.fxy, 0.99)));
  ASSERT_GT(clean.fz.size(), 4000u);
  EXPECT_LE(Percentile(clean.fz, 0.5), 0.01);
  EXPECT_LE(Percentile(clean.fz, 0.99), 10.0);
  EXPECT_LE(Percentile(clean.cop, 0.99), 2e-3);
  // Including the steps with a joint on its limit: the controller presses none into its
  // limit (balance.joint_limit_rows), so Bullet's limit rows carry no torque the model
  // misses. With those rows off, p99 was |dFz| 59 N, |dFxy| 19 N, |dCOP| 46 mm (the
  // predicted braking that never came, and delta fell to -0.30 d^2); with them 17 N,
  // 4.7 N, 9.5 mm.
  ASSERT_GT(all.fz.size(), 10000u);
  EXPECT_LE(Percentile(all.fz, 0.99), 30.0);
  EXPECT_LE(Percentile(all.fxy, 0.99), 10.0);
  EXPECT_LE(Percentile(all.cop, 0.99), 20e-3);
}
