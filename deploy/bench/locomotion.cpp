// vh-bench-locomotion (./vh bench locomotion): every real-clip scenario x avatar of
// deploy/scenarios (those with `bench: locomotion`) run IN ONE PROCESS (the controller
// and Bullet cores closed at 1 kHz in lockstep order, the clip retargeted and its contact
// schedule computed as the gateway does: vh::inproc::ClipTargets), measured with the
// probe's definitions (vh::measure::LocomotionMeter). One row per clip x avatar: fall,
// actor / avatar steps, landing error p50/p95, stance slip, step lag p50, pelvis path
// error p95, hand error p50/p95 (hands within reach), min balance margin. Prints a table
// and a progress line; --json writes {"benchmark":"locomotion","results":[...]}.
#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <yaml-cpp/yaml.h>

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "vh/controller/config.h"
#include "vh/controller/controller.h"
#include "vh/inproc/cosim.h"
#include "vh/inproc/locomotion.h"
#include "vh/inproc/yaml_set.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/model.h"
#include "vh/measure/avatar.h"
#include "vh/measure/locomotion.h"
#include "vh/physics/config.h"
#include "vh/physics/node.h"
#include "vh/physics/world.h"

namespace fs = std::filesystem;

namespace {

std::string Replace(std::string s, const std::string& a, const std::string& b) {
  for (std::size_t i = s.find(a); i != std::string::npos; i = s.find(a, i + b.size())) s.replace(i, a.size(), b);
  return s;
}

std::string ReadFile(const fs::path& p) {
  std::ifstream f(p);
  if (!f) throw std::runtime_error(p.string() + ": cannot open");
  std::ostringstream s;
  s << f.rdbuf();
  return s.str();
}

// over's keys into base, recursively (over wins), as demo.py's deep_merge.
void Merge(YAML::Node base, const YAML::Node& over) {
  for (const auto& kv : over) {
    const std::string k = kv.first.as<std::string>();
    if (kv.second.IsMap() && base[k] && base[k].IsMap()) {
      Merge(base[k], kv.second);
    } else {
      base[k] = YAML::Clone(kv.second);
    }
  }
}

struct Avatar {
  std::string name;
  double stature_m = 1.75, mass_kg = 0;
};

struct Job {
  std::string scenario;
  fs::path dir;
  std::string clip, gateway, physics_yaml, controller_yaml;
  double duration_s = 0;
  bool walking = false;
  Avatar avatar;
};

std::string Expand(std::string s, const std::string& root, const std::string& shared, const fs::path& dir) {
  s = Replace(Replace(s, "{root}", root), "{shared_data}", shared);
  s = Replace(s, "{scenario_dir}", dir.string());
  return fs::path(s).is_absolute() ? s : (dir / s).string();
}

std::vector<Job> FindJobs(const std::string& root, const std::string& shared, const std::string& only,
                          const std::vector<std::string>& sets, const std::vector<std::string>& physics_sets,
                          const std::vector<double>& statures, std::vector<std::string>* skipped) {
  std::vector<Job> jobs;
  std::vector<fs::path> dirs;
  for (const auto& e : fs::directory_iterator(fs::path(root) / "deploy" / "scenarios")) dirs.push_back(e.path());
  std::sort(dirs.begin(), dirs.end());
  for (const auto& d : dirs) {
    const fs::path y = d / "scenario.yaml";
    if (!fs::exists(y)) continue;
    const YAML::Node n = YAML::LoadFile(y.string());
    if (!n["bench"] || n["bench"].as<std::string>() != "locomotion") continue;
    const std::string name = d.filename().string();
    if (!only.empty() && ("," + only + ",").find("," + name + ",") == std::string::npos) continue;
    if (n["needs_shared_data"] && !fs::exists(fs::path(shared) / n["needs_shared_data"].as<std::string>())) {
      skipped->push_back(name + " (needs ../shared/data/" + n["needs_shared_data"].as<std::string>() + ")");
      continue;
    }
    Job j;
    j.scenario = name;
    j.dir = d;
    j.clip = Expand(n["clip"].as<std::string>(), root, shared, d);
    j.gateway = Expand(n["gateway"].as<std::string>(), root, shared, d);
    j.physics_yaml = ReadFile(Expand(n["configs"]["physics"].as<std::string>(), root, shared, d));
    j.controller_yaml = ReadFile(Expand(n["configs"]["controller"].as<std::string>(), root, shared, d));
    // The first variant's controller overrides (e.g. stepping on), as the demo applies them.
    // Then the --set overrides of the command line, on every scenario.
    const bool over = n["variants"] && n["variants"][0]["overrides"] && n["variants"][0]["overrides"]["controller"];
    // A config's text with the variant's overrides (if any) and then the --set ones.
    auto overridden = [](const std::string& yaml, const YAML::Node* variant, const std::vector<std::string>& kvs) {
      YAML::Node doc = YAML::Load(yaml);
      if (variant) Merge(doc, *variant);
      for (const auto& kv : kvs) vh::inproc::SetYamlPath(doc, kv);
      YAML::Emitter em;
      em << doc;
      return std::string(em.c_str());
    };
    if (over || !sets.empty()) {
      const YAML::Node variant = over ? n["variants"][0]["overrides"]["controller"] : YAML::Node();
      j.controller_yaml = overridden(j.controller_yaml, over ? &variant : nullptr, sets);
    }
    if (!physics_sets.empty()) j.physics_yaml = overridden(j.physics_yaml, nullptr, physics_sets);
    j.duration_s = n["duration_s"].as<double>();
    j.walking = n["walking"] && n["walking"].as<bool>();
    for (const auto& a : n["avatars"]) {
      Job k = j;
      k.avatar.name = a["name"].as<std::string>();
      k.avatar.stature_m = a["stature_m"].as<double>();
      k.avatar.mass_kg = a["mass_kg"].as<double>();
      const bool wanted = statures.empty() || std::any_of(statures.begin(), statures.end(), [&](double h) {
                            return std::abs(h - k.avatar.stature_m) < 1e-6;
                          });
      if (wanted) jobs.push_back(k);
    }
  }
  return jobs;
}

nlohmann::json Num(double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(nullptr); }

struct Row {
  Job job;
  vh::measure::LocomotionSummary s;
  bool completed = false;
  double wall_s = 0;
  std::string error;
};

// --trace S [--trace-from A --trace-to B]: a trace line (vh::inproc::PrintTraceLine) every S
// simulated seconds of every run, on stderr.
struct TraceOptions {
  double every_s = 0, from_s = 0, to_s = 1e9;
};

Row Run(const Job& job, double max_duration, bool progress, int index, int total,
        const TraceOptions& tr) {
  Row row;
  row.job = job;
  const fs::path dir = fs::temp_directory_path() / ("vh-bench-loco-" + std::to_string(getpid()));
  fs::create_directories(dir);
  vh::manikin::AnthropometricSpec spec;
  spec.stature_m = job.avatar.stature_m;
  spec.mass_kg = job.avatar.mass_kg;
  const fs::path urdf = dir / (job.avatar.name + ".urdf");
  std::ofstream(urdf) << vh::manikin::GenerateUrdf(spec);
  auto fill = [&](const std::string& t) { return Replace(Replace(t, "{mode}", "lockstep"), "{urdf}", urdf.string()); };
  const auto pcfg = vh::physics::ParseNodeConfig(fill(job.physics_yaml), job.scenario + "/physics.yaml", job.dir.string());
  auto parts = vh::physics::LoadNodeParts(pcfg);
  const vh::manikin::Model& model = *parts.model;
  auto world = vh::physics::World::Create(model, parts.scene, pcfg.world);
  world->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  const auto ccfg = vh::controller::ParseControllerConfig(fill(job.controller_yaml), job.scenario + "/controller.yaml");
  auto ctrl = vh::controller::Controller::Create(model, ccfg);
  auto cmd = ctrl->MakeCommand();
  vh::inproc::ClipTargets clip(job.clip, job.gateway);
  const vh::measure::AvatarGeometry geo(model);
  int floor_id = -1;
  for (const auto& o : world->state().objects)
    if (o.name == "floor") floor_id = o.id;
  std::array<int, 2> hand_task{{-1, -1}};
  for (int i = 0; i < ctrl->num_tasks(); ++i) {
    if (ctrl->task_target(i) == vh::controller::TargetRole::kLeftHand && hand_task[0] < 0) hand_task[0] = i;
    if (ctrl->task_target(i) == vh::controller::TargetRole::kRightHand && hand_task[1] < 0) hand_task[1] = i;
  }
  vh::measure::LocomotionParams mp;
  vh::measure::LocomotionMeter meter(mp);
  const double h = pcfg.world.step_s;
  const double dur = max_duration > 0 ? std::min(job.duration_s, max_duration) : job.duration_s;
  const auto steps = static_cast<long>(std::llround(dur / h));
  meter.Reserve(static_cast<std::size_t>(steps) + 10);
  vh::mocap::TargetSet mts;
  vh::controller::TargetSet targets;
  vh::controller::RobotState st;
  const auto all = vh::inproc::AllRoles();
  const auto t0 = std::chrono::steady_clock::now();
  auto last_print = t0;
  long k = 0;
  double next_trace = tr.from_s;
  if (tr.every_s > 0)
    std::fprintf(stderr, "# %s %s\n", job.scenario.c_str(), job.avatar.name.c_str());
  for (; k < steps; ++k) {
    const auto& s = world->state();
    const double t = s.time_s;
    clip.At(t, &mts);
    vh::inproc::ToControllerTargets(mts, all, &targets);
    vh::inproc::ToRobotState(model, s, &st);
    ctrl->Step(st, targets, &cmd);
    const auto& d = cmd.diag;
    if (tr.every_s > 0 && t + 1e-9 >= next_trace && t <= tr.to_s + 1e-9) {
      next_trace += tr.every_s;
      vh::inproc::PrintTraceLine(stderr, t, cmd, vh::inproc::MeasureFeet(model, s));
    }
    // The measures of the state this command answers (as the probe pairs them).
    vh::measure::LocomotionSample x;
    x.t_s = t;
    x.pelvis = s.q.head<3>();
    x.foot_on_floor = {false, false};
    for (int f = 0; f < 2; ++f) {
      const Eigen::Isometry3d Xf = world->LinkPose(geo.foot_link[f]);
      x.sole[f] = (Xf * geo.X_link_sole[f]).translation();
      x.foot_link_z[f] = Xf.translation().z();
    }
    for (int c = 0; c < s.num_contacts; ++c) {
      const auto& ct = s.contacts[static_cast<std::size_t>(c)];
      int link = -1;
      if (ct.body_a == floor_id && geo.IsLink(ct.body_b)) link = ct.body_b;
      if (ct.body_b == floor_id && geo.IsLink(ct.body_a)) link = ct.body_a;
      if (link < 0) continue;
      const int f = geo.FootOf(link);
      if (f >= 0) x.foot_on_floor[f] = true;
      else x.other_link_on_floor = true;
    }
    x.have_diag = true;
    for (int f = 0; f < 2; ++f) {
      x.phase[f] = static_cast<int>(d.feet[f].phase);
      x.landing_target[f] = d.feet[f].landing_target;
      x.refused_lift_offs[f] = d.feet[f].refused_lift_offs;
    }
    if (d.support_valid) {
      x.delta_over_d2 = d.delta_over_d2;
      x.capture_point_margin_m = d.capture_point_margin_m;
    }
    for (int hnd = 0; hnd < 2; ++hnd) {
      const auto role = hnd == 0 ? vh::controller::TargetRole::kLeftHand : vh::controller::TargetRole::kRightHand;
      if (hand_task[hnd] >= 0 && d.tasks[hand_task[hnd]].active) x.hand_error_m[hnd] = d.tasks[hand_task[hnd]].position_error_m;
      if (targets[role].valid && geo.shoulder_link[hnd] >= 0) {
        const Eigen::Vector3d sh = world->LinkPose(geo.shoulder_link[hnd]).translation();
        x.hand_in_reach[hnd] = (targets[role].X_world.translation() - sh).norm() <= geo.reach_m[hnd];
      }
    }
    x.have_actor = true;
    x.actor_contacts_valid = mts.contacts.valid;
    for (int f = 0; f < 2; ++f) x.actor_in_contact[f] = mts.contacts.feet[f].in_contact;
    const auto& pv = targets[vh::controller::TargetRole::kPelvis];
    const auto& lf = targets[vh::controller::TargetRole::kLeftFoot];
    const auto& rf = targets[vh::controller::TargetRole::kRightFoot];
    x.have_pelvis_target = pv.valid;
    x.pelvis_target = pv.X_world.translation();
    x.have_feet_targets = lf.valid && rf.valid;
    x.feet_targets = {lf.X_world.translation(), rf.X_world.translation()};
    meter.Add(x);
    world->Step(cmd.tau);
    const auto now = std::chrono::steady_clock::now();
    if (progress && std::chrono::duration<double>(now - last_print).count() > 0.5) {
      last_print = now;
      std::fprintf(stderr, "\r[%d/%d] %s %s: t=%5.2f / %.2f s  %.2fx real time   ", index + 1, total,
                   job.scenario.c_str(), job.avatar.name.c_str(), t, dur,
                   t / std::max(1e-3, std::chrono::duration<double>(now - t0).count()));
    }
    if (!s.q.allFinite()) {
      row.error = "the simulation diverged";
      break;
    }
    if (meter.fallen() && t > meter.fall_time_s() + 0.5) break;  // fallen: stop 0.5 s later
  }
  row.s = meter.Summary();
  row.completed = k >= steps;
  row.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::error_code ec;
  fs::remove_all(dir, ec);
  return row;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{
      "vh-bench-locomotion: the real-clip scenarios (deploy/scenarios/*/scenario.yaml with 'bench: locomotion') on "
      "each of their avatars, run in ONE PROCESS (the controller and Bullet cores at 1 kHz in lockstep order, the "
      "clip and its contact schedule as the gateway computes them; not over DDS: the demo's scenario tests do that), "
      "measured as the scenario probe does (deploy/measure). One row per clip x avatar. Needs ../shared/data (rows "
      "without it are skipped)."};
  std::string root = VH_SOURCE_DIR, json_out, only, shared;
  double duration = 0;
  bool no_progress = false;
  std::vector<std::string> sets, physics_sets;
  std::vector<double> statures;
  app.add_option("--json", json_out, "write {\"benchmark\":\"locomotion\",\"results\":[...]} to this file");
  app.add_option("--scenarios", only, "comma-separated scenarios (default: every one with 'bench: locomotion')");
  app.add_option("--duration", duration, "simulate at most this many seconds of each clip (default: the scenario's)");
  app.add_option("--root", root, "repository root")->capture_default_str();
  app.add_option("--shared", shared, "shared data directory (default: <root>/../shared/data)");
  app.add_option("--set", sets,
                 "override KEY.PATH=VALUE in every scenario's controller YAML after its variant's overrides, to "
                 "compare options (repeat; e.g. --set controller.balance.brake_time_s=0.1)");
  app.add_option("--set-physics", physics_sets,
                 "override KEY.PATH=VALUE in every scenario's physics YAML, to compare physics options (repeat; "
                 "e.g. --set-physics world.spherical_joints=true)");
  app.add_option("--stature", statures, "only the avatars of this stature [m] (repeat; default: every avatar)");
  app.add_flag("--no-progress", no_progress, "no progress line");
  TraceOptions tr;
  app.add_option("--trace", tr.every_s,
                 "print a trace line every S simulated seconds of each run on stderr (0: off)");
  app.add_option("--trace-from", tr.from_s, "trace from this simulated time [s]");
  app.add_option("--trace-to", tr.to_s, "trace until this simulated time [s]");
  CLI11_PARSE(app, argc, argv);
  try {
    if (shared.empty()) shared = fs::weakly_canonical(fs::path(root) / ".." / "shared" / "data").string();
    std::vector<std::string> skipped;
    const auto jobs = FindJobs(root, shared, only, sets, physics_sets, statures, &skipped);
    for (const auto& s : skipped) std::fprintf(stderr, "vh-bench-locomotion: skipped %s\n", s.c_str());
    if (jobs.empty()) {
      std::fprintf(stderr, "vh-bench-locomotion: nothing to run\n");
      return skipped.empty() ? 2 : 0;
    }
    std::vector<Row> rows;
    const auto t0 = std::chrono::steady_clock::now();
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      try {
        rows.push_back(Run(jobs[i], duration, !no_progress, static_cast<int>(i),
                           static_cast<int>(jobs.size()), tr));
      } catch (const std::exception& e) {
        Row r;
        r.job = jobs[i];
        r.error = e.what();
        rows.push_back(r);
      }
    }
    if (!no_progress) std::fprintf(stderr, "\n");
    std::printf("vh-bench-locomotion: %zu runs in one process, %.0f s wall (a shared, noisy machine)\n", rows.size(),
                std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
    std::printf("%-16s %5s %6s %5s %6s %6s %7s %7s %6s %6s %7s %6s %6s %8s %s\n", "clip", "h[m]", "fallen", "actor",
                "avatar", "unreq", "land50", "land95", "slip", "lag50", "pelv95", "hand50", "hand95", "margin", "note");
    nlohmann::json out;
    out["benchmark"] = "locomotion";
    out["results"] = nlohmann::json::array();
    out["sets"] = sets;
    // A measure with nothing to measure (no landing, no hand in reach) prints "-".
    auto cell = [](double v, double scale, int width, int prec, const char* unit) {
      char b[32];
      if (std::isfinite(v)) std::snprintf(b, sizeof b, "%*.*f%s", width, prec, v * scale, unit);
      else std::snprintf(b, sizeof b, "%*s%s", width, "-", unit[0] ? " " : "");
      return std::string(b);
    };
    for (const auto& r : rows) {
      const auto& s = r.s;
      const double margin = std::isfinite(s.min_delta_over_d2) ? s.min_delta_over_d2 : s.min_cp_margin_m;
      std::string note = r.error;
      if (note.empty() && !r.completed) note = "stopped at " + std::to_string(s.duration_s) + " s";
      if (s.fallen) note += (note.empty() ? "" : "; ") + std::string("fell at ") + std::to_string(s.fall_time_s).substr(0, 5) +
                            " s (" + (s.fell_on_link ? "link on floor" : "pelvis low") + ")";
      std::printf("%-16s %5.2f %6s %5d %6d %6d %s %s %s %s %s %s %s %s %s\n", r.job.scenario.c_str(),
                  r.job.avatar.stature_m, s.fallen ? "FELL" : "no", s.actor_steps, s.avatar_steps,
                  s.unrequested_lift_offs, cell(s.landing_error_m.p50, 100, 6, 1, "c").c_str(),
                  cell(s.landing_error_m.p95, 100, 6, 1, "c").c_str(), cell(s.slip_max_m, 100, 5, 1, "c").c_str(),
                  cell(s.step_lag_s.p50, 1000, 5, 0, "m").c_str(), cell(s.pelvis_error_m.p95, 1, 6, 2, "m").c_str(),
                  cell(s.hand_error_m.p50, 1, 5, 2, "m").c_str(), cell(s.hand_error_m.p95, 1, 5, 2, "m").c_str(),
                  cell(margin, 1, 8, 3, "").c_str(), note.c_str());
      out["results"].push_back({{"clip", r.job.scenario},
                                {"stature_m", r.job.avatar.stature_m},
                                {"fallen", s.fallen},
                                {"actor_steps", s.actor_steps},
                                {"avatar_steps", s.avatar_steps},
                                {"landing_err_p50_m", Num(s.landing_error_m.p50)},
                                {"landing_err_p95_m", Num(s.landing_error_m.p95)},
                                {"slip_max_m", Num(s.slip_max_m)},
                                {"lag_p50_s", Num(s.step_lag_s.p50)},
                                {"pelvis_err_p95_m", Num(s.pelvis_error_m.p95)},
                                {"hand_err_p50_m", Num(s.hand_error_m.p50)},
                                {"min_margin", Num(margin)}});
    }
    // Totals, to compare options (a single run is chaotic: compare over perturbed runs).
    int falls = 0, actor = 0, avatar = 0, walks = 0;
    std::vector<double> pel;
    for (const auto& r : rows) {
      falls += r.s.fallen || !r.error.empty();
      actor += r.s.actor_steps;
      avatar += r.s.avatar_steps;
      if (r.job.walking && std::isfinite(r.s.pelvis_error_m.p95)) pel.push_back(r.s.pelvis_error_m.p95);
      walks += r.job.walking;
    }
    std::sort(pel.begin(), pel.end());
    std::printf("total: %d runs, %d fallen, actor steps %d, avatar steps %d, pelvis path error p95 median over %zu "
                "walking runs %.2f m\n",
                static_cast<int>(rows.size()), falls, actor, avatar, pel.size(),
                pel.empty() ? 0.0 : pel[pel.size() / 2]);
    for (const auto& kv : sets) std::printf("with --set %s\n", kv.c_str());
    for (const auto& kv : physics_sets) std::printf("with --set-physics %s\n", kv.c_str());
    std::printf("units: c = cm, m = ms (lag) or m; margin = min delta/d^2 (CoM criterion) or the capture-point margin "
                "[m]; unreq = avatar lift-offs the actor did not ask for\n");
    if (!json_out.empty()) {
      std::ofstream f(json_out);
      if (!f) throw std::runtime_error("cannot write " + json_out);
      f << out.dump(2) << "\n";
      std::printf("wrote %s\n", json_out.c_str());
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "vh-bench-locomotion: error: %s\n", e.what());
    return 1;
  }
  return 0;
}
