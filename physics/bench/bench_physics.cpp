// vh-bench-physics: wall time per 1 ms step of the standing manikin (feet on the floor,
// self-collision on, PD posture hold with gravity compensation computed outside the timed
// step), ours (Bullet Featherstone, double precision) vs MuJoCo 2.2.2 on the same manikin
// exported to MJCF, with the same torques law, in the same run. Prints a table, and with
// --json FILE writes {"name":"physics","results":[...]}.
#include <mujoco/mujoco.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <string>
#include <unistd.h>
#include <vector>

#include "vh/manikin/anthropometry.h"
#include "vh/manikin/mjcf.h"
#include "vh/physics/posture_hold.h"
#include "vh/physics/world.h"

namespace {

using Clock = std::chrono::steady_clock;
using vh::manikin::Model;

struct Stats {
  double p50 = 0, p99 = 0;
  double z_drift = 0;  // |pelvis height change| over the run [m]: it really stood
};

Stats Summarise(std::vector<double>& us) {
  std::sort(us.begin(), us.end());
  Stats s;
  s.p50 = us[us.size() / 2];
  s.p99 = us[std::min(us.size() - 1, us.size() * 99 / 100)];
  return s;
}

Stats RunOurs(const Model& m, const vh::physics::WorldConfig& cfg, int warmup, int steps,
              int* spherical_links) {
  auto world = vh::physics::World::Create(m, vh::physics::Scene{}, cfg);
  *spherical_links = static_cast<int>(world->spherical_links().size());
  vh::physics::PostureHold hold(m, 4.0, 0.15, true, true, cfg.step_s);
  hold.SetReference(m.NeutralConfiguration().tail(m.nj()));
  Eigen::VectorXd tau(m.nj());
  std::vector<double> us;
  us.reserve(static_cast<size_t>(steps));
  const double z0 = world->state().q(2);
  for (int k = 0; k < warmup + steps; ++k) {
    hold.Compute(world->state().q, world->state().v, 1.0, 1.0, tau);
    const auto t0 = Clock::now();
    world->Step(tau);
    const auto t1 = Clock::now();
    if (k >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  Stats s = Summarise(us);
  s.z_drift = std::abs(world->state().q(2) - z0);
  return s;
}

Stats RunMujoco(const Model& m, bool self_collision, int warmup, int steps, std::string* error) {
  vh::manikin::MjcfOptions opt;
  opt.self_collision = self_collision;
  const std::string xml = vh::manikin::ToMjcf(m, opt);
  const std::string path = (std::filesystem::temp_directory_path() /
                            ("vh_bench_physics_" + std::to_string(getpid()) + ".xml")).string();
  std::ofstream(path) << xml;
  char err[1000] = "";
  mjModel* mm = mj_loadXML(path.c_str(), nullptr, err, sizeof(err));
  std::filesystem::remove(path);
  if (!mm) {
    *error = err;
    return {};
  }
  mjData* d = mj_makeData(mm);
  // Our joint order -> MuJoCo qpos/qvel/actuator indices, by name.
  const int nj = m.nj();
  std::vector<int> qadr(nj), vadr(nj), act(nj);
  for (int j = 0; j < nj; ++j) {
    const int id = mj_name2id(mm, mjOBJ_JOINT, m.joint_names()[j].c_str());
    qadr[j] = mm->jnt_qposadr[id];
    vadr[j] = mm->jnt_dofadr[id];
    act[j] = mj_name2id(mm, mjOBJ_ACTUATOR, m.joint_names()[j].c_str());
  }
  const Eigen::VectorXd q0 = m.NeutralConfiguration();
  for (int j = 0; j < nj; ++j) d->qpos[qadr[j]] = q0(7 + j);
  mj_forward(mm, d);
  vh::physics::PostureHold hold(m, 4.0, 0.15, true, true, mm->opt.timestep);
  hold.SetReference(q0.tail(nj));
  Eigen::VectorXd q(m.nq()), v(m.nv()), tau(nj);
  std::vector<double> us;
  us.reserve(static_cast<size_t>(steps));
  for (int k = 0; k < warmup + steps; ++k) {
    // MuJoCo free joint: qpos [p, w x y z], qvel [v world, omega local].
    const Eigen::Quaterniond R(d->qpos[3], d->qpos[4], d->qpos[5], d->qpos[6]);
    q << d->qpos[0], d->qpos[1], d->qpos[2], R.x(), R.y(), R.z(), R.w(), Eigen::VectorXd::Zero(nj);
    v.head<3>() << d->qvel[0], d->qvel[1], d->qvel[2];
    v.segment<3>(3) = R.toRotationMatrix() * Eigen::Vector3d(d->qvel[3], d->qvel[4], d->qvel[5]);
    for (int j = 0; j < nj; ++j) q(7 + j) = d->qpos[qadr[j]], v(6 + j) = d->qvel[vadr[j]];
    hold.Compute(q, v, 1.0, 1.0, tau);
    for (int j = 0; j < nj; ++j) d->ctrl[act[j]] = tau(j);
    const auto t0 = Clock::now();
    mj_step(mm, d);
    const auto t1 = Clock::now();
    if (k >= warmup) us.push_back(std::chrono::duration<double, std::micro>(t1 - t0).count());
  }
  Stats s = Summarise(us);
  s.z_drift = std::abs(d->qpos[2] - q0(2));
  mj_deleteData(d);
  mj_deleteModel(mm);
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app("vh-bench-physics: wall time per 1 ms physics step, ours (Bullet) vs MuJoCo 2.2.2");
  std::string json_path;
  int steps = 3000, warmup = 500;
  bool tuning = false;
  app.add_option("--json", json_path, "write the results as JSON to this file");
  app.add_option("--steps", steps, "timed steps per case")->check(CLI::Range(100, 1000000));
  app.add_option("--warmup", warmup, "untimed steps before (feet settle)")->check(CLI::Range(0, 100000));
  app.add_flag("--tuning", tuning, "also time solver/collision variants at ~40 DoF");
  std::string only;
  app.add_option("--only", only, "run only the cases named NAME (e.g. for a profile)");
  CLI11_PARSE(app, argc, argv);
  spdlog::set_level(spdlog::level::warn);  // World::Create's notes would cut the table

  struct Case {
    std::string name;
    vh::manikin::Skeleton skeleton;
    vh::physics::WorldConfig cfg;
  };
  std::vector<Case> cases;
  // "standing" and the tuning variants: three revolutes per chain (the model's own layout);
  // "standing_spherical": WorldConfig::spherical_joints.
  vh::physics::WorldConfig base;
  base.spherical_joints = false;
  cases.push_back({"standing", vh::manikin::Skeleton::kReduced, base});
  cases.push_back({"standing", vh::manikin::Skeleton::kStandard, base});
  cases.push_back({"standing", vh::manikin::Skeleton::kExtended, base});
  // The 3-revolute chains as spherical links (WorldConfig::spherical_joints; at 20 DoF the
  // model has no such chain, so the row measures the same world as "standing").
  auto sph = base;
  sph.spherical_joints = true;
  cases.push_back({"standing_spherical", vh::manikin::Skeleton::kReduced, sph});
  cases.push_back({"standing_spherical", vh::manikin::Skeleton::kStandard, sph});
  cases.push_back({"standing_spherical", vh::manikin::Skeleton::kExtended, sph});
  if (tuning) {
    auto c = base;
    c.solver.iterations = 5;
    cases.push_back({"standing_iter5", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.solver.iterations = 20;
    cases.push_back({"standing_iter20", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.solver.friction_directions = 1;
    cases.push_back({"standing_friction1", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.broadphase = "simple";
    cases.push_back({"standing_bp_simple", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.broadphase = "sap";
    cases.push_back({"standing_bp_sap", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.solver.least_squares_residual = 1e-6;
    cases.push_back({"standing_residual", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.self_collision = false;
    cases.push_back({"standing_noself", vh::manikin::Skeleton::kStandard, c});
    c = base;
    c.use_joint_limits = false;
    cases.push_back({"standing_nolimits", vh::manikin::Skeleton::kStandard, c});
    // The same levers on top of the spherical links, at 41 and 20 DoF.
    for (auto sk : {vh::manikin::Skeleton::kStandard, vh::manikin::Skeleton::kReduced}) {
      c = sph;
      c.solver.iterations = 5;
      cases.push_back({"spherical_iter5", sk, c});
      c = sph;
      c.solver.friction_directions = 1;
      cases.push_back({"spherical_friction1", sk, c});
      c = sph;
      c.self_collision = false;
      cases.push_back({"spherical_noself", sk, c});
    }
  }

  nlohmann::json results = nlohmann::json::array();
  std::printf("%-20s %4s %10s %10s %12s %12s %8s %10s %10s\n", "case", "dof", "ours_p50", "ours_p99",
              "mujoco_p50", "mujoco_p99", "ratio", "ours_dz_m", "mj_dz_m");
  for (const auto& c : cases) {
    if (!only.empty() && c.name != only) continue;
    vh::manikin::AnthropometricSpec spec;
    spec.skeleton = c.skeleton;
    const Model m = vh::manikin::GenerateModel(spec);
    int spherical_links = 0;
    const Stats ours = RunOurs(m, c.cfg, warmup, steps, &spherical_links);
    std::string err;
    const Stats mj = RunMujoco(m, c.cfg.self_collision, warmup, steps, &err);
    if (!err.empty()) {
      std::fprintf(stderr, "MuJoCo could not load the MJCF: %s\n", err.c_str());
      return 1;
    }
    const double ratio = ours.p50 / mj.p50;
    std::printf("%-20s %4d %8.1fus %8.1fus %10.1fus %10.1fus %8.2f %10.4f %10.4f\n", c.name.c_str(),
                m.nv(), ours.p50, ours.p99, mj.p50, mj.p99, ratio, ours.z_drift, mj.z_drift);
    results.push_back({{"case", c.name},
                       {"dof", m.nv()},
                       {"ours_us_p50", ours.p50},
                       {"ours_us_p99", ours.p99},
                       {"mujoco_us_p50", mj.p50},
                       {"mujoco_us_p99", mj.p99},
                       {"ratio", ratio},
                       {"spherical_joints", c.cfg.spherical_joints},
                       {"spherical_links", spherical_links},
                       {"ours_pelvis_drift_m", ours.z_drift},
                       {"mujoco_pelvis_drift_m", mj.z_drift}});
  }
  if (!json_path.empty()) {
    std::ofstream out(json_path);
    if (!out) {
      std::fprintf(stderr, "cannot write %s\n", json_path.c_str());
      return 1;
    }
    out << nlohmann::json{{"name", "physics"}, {"results", results}}.dump(2) << "\n";
  }
  return 0;
}
