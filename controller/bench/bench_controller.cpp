// vh-bench-controller: time per control step (model update + tasks + priorities + guides +
// LCP) of the generated manikin at 20, 41 and 76 DoF, balance LCP active and inactive, and
// in the same run the physics step (vh::physics World::Step of the same standing manikin,
// as vh-bench-physics times it) at each DoF: control p99 / physics p50 says whether the
// pipelined lockstep is bound by physics (issue 14's goal at 41 DoF: <= 1).
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <random>

#include "vh/controller/controller.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/physics/posture_hold.h"
#include "vh/physics/world.h"

using namespace vh;

namespace {
struct Result {
  std::string name;
  int dof;
  double p50, p90, p99, max;
  int lcp_size;
  double lcp_active_fraction;
};

manikin::Model BenchModel(manikin::Skeleton sk) {
  manikin::AnthropometricSpec spec;
  spec.stature_m = 1.75;
  spec.mass_kg = 70;
  spec.skeleton = sk;
  return manikin::GenerateModel(spec);
}

// The physics step of the same manikin standing on the floor (default WorldConfig:
// self-collision, joint limits), PD posture hold with gravity and stance compensation
// computed outside the timed step: exactly vh-bench-physics's "standing" case.
struct PhysicsResult {
  int dof;
  double p50, p99;
};
PhysicsResult RunPhysics(manikin::Skeleton sk, int warmup, int steps) {
  const manikin::Model m = BenchModel(sk);
  const physics::WorldConfig cfg;
  auto world = physics::World::Create(m, physics::Scene{}, cfg);
  physics::PostureHold hold(m, 4.0, 0.15, true, true, cfg.step_s);
  hold.SetReference(m.NeutralConfiguration().tail(m.nj()));
  Eigen::VectorXd tau(m.nj());
  std::vector<double> us;
  us.reserve(static_cast<std::size_t>(steps));
  for (int k = 0; k < warmup + steps; ++k) {
    hold.Compute(world->state().q, world->state().v, 1.0, 1.0, tau);
    const auto t0 = std::chrono::steady_clock::now();
    world->Step(tau);
    const auto t1 = std::chrono::steady_clock::now();
    if (k >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  std::sort(us.begin(), us.end());
  return {m.nv(), us[us.size() / 2], us[std::min(us.size() - 1, us.size() * 99 / 100)]};
}

Result Run(manikin::Skeleton sk, bool lcp_active, int iters, bool stepping = false) {
  const manikin::Model model = BenchModel(sk);
  controller::ControllerConfig cfg = controller::ControllerConfig::Defaults();
  cfg.stepping.enabled = stepping;
  if (stepping) {  // the real-clip scenarios' options: capture-point rows, the feet's pressure moved
    cfg.balance.criterion = controller::BalanceConfig::Criterion::kCapturePoint;
    cfg.balance.distribute_feet_wrench = true;
  }
  controller::GuideConfig g;  // a drill guide on the right hand and a lamp on the left
  g.name = "drill";
  g.task = "right_hand";
  g.position = controller::GuideConfig::Position::kLine;
  g.point = Eigen::Vector3d(0.4, -0.2, 0.9);
  g.orientation = controller::GuideConfig::Orientation::kFixed;
  cfg.guides.push_back(g);
  controller::GuideConfig l;
  l.name = "lamp";
  l.task = "left_hand";
  l.orientation = controller::GuideConfig::Orientation::kAim;
  l.point = Eigen::Vector3d(1.0, 0.2, 0.9);
  cfg.guides.push_back(l);
  cfg.balance.support = controller::BalanceConfig::Support::kEllipse;
  cfg.balance.brake_time_s = lcp_active ? 0.3 : 0.05;
  auto ctl = controller::Controller::Create(model, cfg);
  controller::RobotState s;
  s.q = model.NeutralConfiguration();
  s.v = Eigen::VectorXd::Zero(model.nv());
  manikin::Data d(model);
  manikin::ComputeAll(model, d, s.q, s.v);
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(f == 0 ? manikin::Role::kLeftFoot : manikin::Role::kRightFoot);
    s.feet[f].num_points = 4;
    for (int k = 0; k < 4; ++k) s.feet[f].points_world[k] = d.X_world_link[sole.link] * (sole.X_link_sole * sole.corners_sole[k]);
  }
  controller::TargetSet t;
  const controller::TargetRole roles[3] = {controller::TargetRole::kLeftHand, controller::TargetRole::kRightHand,
                                           controller::TargetRole::kHead};
  const manikin::Role mr[3] = {manikin::Role::kLeftHand, manikin::Role::kRightHand, manikin::Role::kHead};
  for (int i = 0; i < 3; ++i) {
    t[roles[i]].valid = true;
    t[roles[i]].X_world = d.X_world_link[model.RoleLink(mr[i])];
    t[roles[i]].X_world.translation() += Eigen::Vector3d(0.3, 0.0, 0.2);
  }
  // Active: the body moves toward the front edge (CoM velocity forward), so the braking
  // barrier is engaged every step.
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 0.02);
  if (lcp_active) s.v.head<3>() = Eigen::Vector3d(0.6, 0.0, 0.0);
  auto out = ctl->MakeCommand();
  std::vector<double> us;
  us.reserve(iters);
  int active = 0;
  for (int k = 0; k < iters + 200; ++k) {
    for (int j = 0; j < model.nj(); ++j) s.q[7 + j] = 0.05 * std::sin(0.01 * k + j) ;
    if (stepping) {
      // The actor lifts one foot 0.1 m for 0.4 s every 0.8 s, the feet in turn: the support
      // phases run (unloading, refusals, the placement) on every step.
      for (int f = 0; f < 2; ++f) {
        const auto role = f == 0 ? controller::TargetRole::kLeftFoot : controller::TargetRole::kRightFoot;
        const auto& sole = model.Foot(f == 0 ? manikin::Role::kLeftFoot : manikin::Role::kRightFoot);
        t[role].valid = true;
        t[role].X_world = d.X_world_link[sole.link];
        const bool up = (k / 400) % 4 == 2 * f + 1;
        if (up) t[role].X_world.translation() += Eigen::Vector3d(0.2, 0.0, 0.1);
      }
    }
    const auto t0 = std::chrono::steady_clock::now();
    ctl->Step(s, t, &out);
    const auto t1 = std::chrono::steady_clock::now();
    if (k >= 200) {
      us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
      if (out.diag.lcp_active) ++active;
    }
  }
  std::sort(us.begin(), us.end());
  auto pct = [&](double p) { return us[std::min(us.size() - 1, static_cast<std::size_t>(p * us.size()))]; };
  Result r;
  r.name = stepping ? (lcp_active ? "step_lcp_active" : "step_lcp_inact") : lcp_active ? "lcp_active" : "lcp_inactive";
  r.dof = model.nv();
  r.p50 = pct(0.5);
  r.p90 = pct(0.9);
  r.p99 = pct(0.99);
  r.max = us.back();
  r.lcp_size = out.diag.lcp_size;
  r.lcp_active_fraction = static_cast<double>(active) / iters;
  (void)n;
  return r;
}
}  // namespace

int main(int argc, char** argv) {
  CLI::App app("vh-bench-controller: time per control step (model update, tasks, priorities, "
               "guides, balance LCP) at 20/41/76 DoF, LCP active and inactive; at 41 DoF also with stepping; "
               "the physics step of the same manikin in the same run, and control p99 / physics p50");
  std::string json_path;
  int iters = 5000, physics_steps = 3000, only_dof = 0;
  app.add_option("--json", json_path, "write the results as JSON to FILE");
  app.add_option("--iterations", iters, "timed steps per case")->check(CLI::Range(100, 1000000));
  app.add_option("--physics-steps", physics_steps, "timed physics steps per DoF (after 500 untimed)")
      ->check(CLI::Range(100, 1000000));
  app.add_option("--dof", only_dof, "only the cases of this DoF count (20, 41 or 76; e.g. for a profile)");
  CLI11_PARSE(app, argc, argv);
  std::vector<Result> results;
  std::vector<PhysicsResult> phys;
  // Per DoF the physics step right before the control cases, so both see the same machine.
  for (auto sk : {manikin::Skeleton::kReduced, manikin::Skeleton::kStandard, manikin::Skeleton::kExtended}) {
    if (only_dof > 0 && BenchModel(sk).nv() != only_dof) continue;
    phys.push_back(RunPhysics(sk, 500, physics_steps));
    for (bool active : {false, true}) results.push_back(Run(sk, active, iters));
    // Stepping on (support phases, placement, capture-point rows) beside the same cases off.
    if (sk == manikin::Skeleton::kStandard)
      for (bool active : {false, true}) results.push_back(Run(sk, active, iters, true));
  }
  auto physics_p50 = [&](int dof) {
    for (const auto& p : phys)
      if (p.dof == dof) return p.p50;
    return 0.0;
  };
  std::printf("%-14s %5s %9s %9s %9s %9s %8s %10s %12s %10s\n", "case", "dof", "p50_us", "p90_us", "p99_us",
              "max_us", "lcp_rows", "lcp_active", "physics_p50", "p99/phys");
  for (const auto& r : results)
    std::printf("%-14s %5d %9.1f %9.1f %9.1f %9.1f %8d %9.0f%% %12.1f %10.2f\n", r.name.c_str(), r.dof, r.p50,
                r.p90, r.p99, r.max, r.lcp_size, 100 * r.lcp_active_fraction, physics_p50(r.dof),
                r.p99 / physics_p50(r.dof));
  for (const auto& p : phys)
    std::printf("%-14s %5d %9.1f %9s %9.1f   (World::Step, standing, same manikin)\n", "physics", p.dof, p.p50, "",
                p.p99);
  // The goal's number: the worst control p99 at 41 DoF (every case) over physics p50 there.
  double worst41 = 0.0;
  for (const auto& r : results)
    if (r.dof == 41) worst41 = std::max(worst41, r.p99 / physics_p50(r.dof));
  std::printf("control_p99_over_physics_p50 at 41 DoF (worst case): %.2f\n", worst41);
  if (!json_path.empty()) {
    nlohmann::json j;
    j["name"] = "controller";
    for (const auto& r : results)
      j["results"].push_back({{"case", r.name}, {"dof", r.dof}, {"p50_us", r.p50}, {"p90_us", r.p90},
                              {"p99_us", r.p99}, {"max_us", r.max}, {"lcp_active_fraction", r.lcp_active_fraction},
                              {"physics_p50_us", physics_p50(r.dof)},
                              {"control_p99_over_physics_p50", r.p99 / physics_p50(r.dof)}});
    for (const auto& p : phys)
      j["physics"].push_back({{"case", "standing"}, {"dof", p.dof}, {"p50_us", p.p50}, {"p99_us", p.p99}});
    j["control_p99_over_physics_p50_41dof"] = worst41;
    std::ofstream f(json_path);
    f << j.dump(2) << "\n";
  }
  return 0;
}
