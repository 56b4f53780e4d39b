#include "vh/inproc/locomotion.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <memory>

#include "vh/controller/config.h"
#include "vh/controller/contacts.h"
#include "vh/inproc/cosim.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/manikin/model.h"
#include "vh/physics/config.h"
#include "vh/physics/node.h"
#include "vh/physics/world.h"

namespace fs = std::filesystem;

namespace vh::inproc {

namespace {
std::string Replace(std::string s, const std::string& a, const std::string& b) {
  for (std::size_t i = s.find(a); i != std::string::npos; i = s.find(a, i + b.size())) s.replace(i, a.size(), b);
  return s;
}
double Percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(p * static_cast<double>(v.size() - 1))];
}
}  // namespace

TargetFn ClipTargetFn(const std::string& clip_path, const std::string& gateway_config_path) {
  auto clip = std::make_shared<ClipTargets>(clip_path, gateway_config_path);
  auto mts = std::make_shared<mocap::TargetSet>();
  return [clip, mts](double t, const manikin::Model&, controller::TargetSet* out) {
    clip->At(t, mts.get());
    ToControllerTargets(*mts, AllRoles(), out);
  };
}

RestStance RestStanceOf(const manikin::Model& m) {
  manikin::Data d(m);
  manikin::ForwardKinematics(m, d, m.NeutralConfiguration());
  auto X = [&](manikin::Role r) {
    const int l = m.RoleLink(r);
    return l < 0 ? Eigen::Isometry3d::Identity() : d.X_world_link[static_cast<std::size_t>(l)];
  };
  RestStance s;
  s.foot = {X(manikin::Role::kLeftFoot), X(manikin::Role::kRightFoot)};
  s.hand = {X(manikin::Role::kLeftHand), X(manikin::Role::kRightHand)};
  s.pelvis = X(manikin::Role::kPelvis);
  s.head = X(manikin::Role::kHead);
  return s;
}

void SetTarget(controller::TargetSet* out, controller::TargetRole r, const Eigen::Isometry3d& X,
               const Eigen::Vector3d& v) {
  auto& t = (*out)[r];
  t.valid = true;
  t.X_world = X;
  t.linear_velocity = v;
  t.angular_velocity.setZero();
}

MeasuredFeet MeasureFeet(const manikin::Model& model, const physics::SimState& s) {
  MeasuredFeet mf;
  for (int c = 0; c < s.num_contacts; ++c) {
    const auto& ct = s.contacts[static_cast<std::size_t>(c)];
    const bool a_link = ct.body_a >= 0 && ct.body_a < model.num_links();
    const bool b_link = ct.body_b >= 0 && ct.body_b < model.num_links();
    if (a_link == b_link) continue;
    const int f = controller::FootOfLink(model, a_link ? ct.body_a : ct.body_b);
    if (f < 0 || f > 1) continue;
    // The force on the link: normal b -> a and friction on a (world frame).
    const Eigen::Vector3d on_a = ct.normal * ct.normal_force_N + ct.friction_force_N;
    mf.force_world[f] += a_link ? on_a : Eigen::Vector3d(-on_a);
    ++mf.points[f];
  }
  return mf;
}

void PrintTraceLine(std::FILE* out, double t, const controller::CommandOut& c,
                    const MeasuredFeet& m) {
  const auto& d = c.diag;
  std::fprintf(out, "  t=%.3f", t);
  for (int f = 0; f < 2; ++f) {
    const auto& fd = d.feet[f];
    std::fprintf(out, " | %c %-10s load %.2f actor %s land (%+.3f %+.3f)", f == 0 ? 'L' : 'R',
                 controller::ToString(fd.phase), fd.load_ratio, fd.actor_contact ? "down" : "up  ",
                 fd.landing_target.x(), fd.landing_target.y());
  }
  std::fprintf(out, " | com (%+.3f %+.3f) v (%+.2f %+.2f) cp (%+.3f %+.3f) d/d2 %+.2f",
               d.com_xy.x(), d.com_xy.y(), d.com_velocity_xy.x(), d.com_velocity_xy.y(),
               d.capture_point_xy.x(), d.capture_point_xy.y(), d.delta_over_d2);
  std::fprintf(out, " ref (%+.3f %+.3f) v (%+.2f %+.2f) dist %d", d.pelvis_follow_ref_xy.x(),
               d.pelvis_follow_ref_xy.y(), d.pelvis_follow_velocity_xy.x(), d.pelvis_follow_velocity_xy.y(),
               d.distribute_active ? 1 : 0);
  for (int f = 0; f < 2; ++f) {
    const auto& w = d.foot_wrench[f];
    std::fprintf(out, " | %c F (%+4.0f %+4.0f %+4.0f)", f == 0 ? 'L' : 'R', w[0], w[1], w[2]);
  }
  std::fprintf(out, " lcp %d%s | task err", d.lcp_size, d.lcp_active ? "*" : "");
  for (int i = 0; i < d.num_tasks && i < 6; ++i)
    std::fprintf(out, " %.3f", d.tasks[i].position_error_m);
  int jmax = 0;
  const double tmax = c.tau.size() ? c.tau.cwiseAbs().maxCoeff(&jmax) : 0.0;
  std::fprintf(out, " | fb %d rp %d alpha %.2f |tau| %.0f (j%d)", d.lcp_fallback ? 1 : 0,
               d.lcp_reprojected ? 1 : 0, d.passivity_scale, tmax, jmax);
  // The free torques' foot wrenches (sole frame) and centre of pressure, the active
  // contact rows (bits as Diagnostics::foot_active_rows), Bullet's forces (world frame).
  std::fprintf(out, " | clamp %d bal %x", d.clamped_joints, d.balance_rows_active);
  for (int f = 0; f < 2; ++f) {
    const auto& w = d.foot_wrench_free[f];
    std::fprintf(out,
                 " | %c free (%+4.0f %+4.0f %+4.0f) cop (%+.3f %+.3f) rows %03x meas (%+4.0f "
                 "%+4.0f %+4.0f)/%d",
                 f == 0 ? 'L' : 'R', w[0], w[1], w[2], w[2] > 1 ? -w[4] / w[2] : 0.0,
                 w[2] > 1 ? w[3] / w[2] : 0.0, d.foot_active_rows[f], m.force_world[f].x(),
                 m.force_world[f].y(), m.force_world[f].z(), m.points[f]);
  }
  std::fprintf(out, "\n");
}

LocoResult RunLocomotion(const LocoSetup& su, const TargetFn& target_fn,
                         const std::function<void(double, const controller::CommandOut&)>& on_step,
                         const std::function<void(double, const MeasuredFeet&)>& on_feet) {
  const fs::path dir = fs::temp_directory_path() / ("vh-loco-" + std::to_string(getpid()) + "-" +
                                                    std::to_string(static_cast<int>(su.stature_m * 1000)));
  fs::create_directories(dir);
  struct Cleanup {
    fs::path p;
    ~Cleanup() {
      std::error_code ec;
      fs::remove_all(p, ec);
    }
  } cleanup{dir};
  manikin::AnthropometricSpec spec;
  spec.stature_m = su.stature_m;
  spec.mass_kg = su.mass_kg > 0 ? su.mass_kg : 21.0 * su.stature_m * su.stature_m;
  fs::path urdf = dir / "avatar.urdf";
  if (su.urdf.empty()) std::ofstream(urdf) << manikin::GenerateUrdf(spec);
  else urdf = fs::absolute(su.urdf);
  const std::string phys = std::string("mode: lockstep\nmanikin: {urdf: \"") + urdf.string() +
                           "\"}\nscene: \"\"\nworld:\n  step_s: 0.001\n  self_collision: " +
                           (su.self_collision ? "true" : "false") + "\n";
  const auto pcfg = physics::ParseNodeConfig(phys, su.source + " (physics)", dir.string());
  auto parts = physics::LoadNodeParts(pcfg);
  const manikin::Model& model = *parts.model;
  auto world = physics::World::Create(model, parts.scene, pcfg.world);
  world->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  std::string ctext = Replace(Replace(su.controller_yaml, "{mode}", "lockstep"), "{urdf}", urdf.string());
  const auto ccfg = controller::ParseControllerConfig(ctext, su.source);
  auto ctrl = controller::Controller::Create(model, ccfg);
  auto cmd = ctrl->MakeCommand();

  LocoResult r;
  const double h = pcfg.world.step_s;
  r.steps = static_cast<int>(std::llround(su.duration_s / h));
  controller::RobotState st;
  controller::TargetSet targets;
  const double z0 = world->state().q(2);
  r.start_pelvis_xy = world->state().q.head<2>();
  int sole_link[2];
  Eigen::Isometry3d X_link_sole[2];
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(f == 0 ? manikin::Role::kLeftFoot : manikin::Role::kRightFoot);
    sole_link[f] = sole.link;
    X_link_sole[f] = sole.X_link_sole;
    r.start_sole[f] = (world->LinkPose(sole.link) * sole.X_link_sole).translation();
  }
  std::array<int, 2> hand_task{{-1, -1}};
  for (int i = 0; i < ctrl->num_tasks(); ++i) {
    if (ctrl->task_target(i) == controller::TargetRole::kLeftHand && hand_task[0] < 0) hand_task[0] = i;
    if (ctrl->task_target(i) == controller::TargetRole::kRightHand && hand_task[1] < 0) hand_task[1] = i;
  }
  std::vector<double> hand_err;
  hand_err.reserve(static_cast<std::size_t>(r.steps) * 2);
  std::array<bool, 2> prev_actor{{true, true}};
  for (int k = 0; k < r.steps; ++k) {
    const auto& s = world->state();
    const double t = s.time_s;
    target_fn(t, model, &targets);
    ToRobotState(model, s, &st);
    ctrl->Step(st, targets, &cmd);
    const auto& d = cmd.diag;
    if (on_feet) on_feet(t, MeasureFeet(model, s));
    if (on_step) on_step(t, cmd);
    // Measures on the state this command answers.
    const double ratio = s.q(2) / z0;
    r.min_pelvis_ratio = std::min(r.min_pelvis_ratio, ratio);
    int others = 0;
    for (int c = 0; c < s.num_contacts; ++c) {
      const auto& ct = s.contacts[static_cast<std::size_t>(c)];
      const bool a_link = ct.body_a >= 0 && ct.body_a < model.num_links();
      const bool b_link = ct.body_b >= 0 && ct.body_b < model.num_links();
      if (a_link == b_link) continue;
      const int link = a_link ? ct.body_a : ct.body_b;
      if (controller::FootOfLink(model, link) < 0) ++others;
    }
    if (!r.fallen && (ratio < su.fall_ratio || others > 0)) {
      r.fallen = true;
      r.fall_time_s = t;
      r.fall_reason = ratio < su.fall_ratio ? "pelvis low" : "a link other than a foot on the ground";
    }
    if (st.feet[0].num_points == 0 && st.feet[1].num_points == 0 && k > 50) ++r.both_airborne_steps;
    for (int f = 0; f < 2; ++f) {
      if (prev_actor[f] && !d.feet[f].actor_contact) ++r.actor_steps;
      prev_actor[f] = d.feet[f].actor_contact;
      if (d.feet[f].phase == controller::FootPhase::kSupport && k > 50) {
        const double zs = (world->LinkPose(sole_link[f]) * X_link_sole[f]).translation().z();
        r.max_foot_height_in_support_m = std::max(r.max_foot_height_in_support_m, zs - r.start_sole[f].z());
        if (st.feet[f].num_points == 0) ++r.foot_unsupported_steps;
      }
    }
    if (d.support_valid) {
      r.min_delta_over_d2 = std::min(r.min_delta_over_d2, d.delta_over_d2);
      r.min_cp_margin_m = std::min(r.min_cp_margin_m, d.capture_point_margin_m);
    }
    for (int i = 0; i < 2; ++i)
      if (hand_task[i] >= 0 && d.tasks[hand_task[i]].active) hand_err.push_back(d.tasks[hand_task[i]].position_error_m);
    world->Step(cmd.tau);
    if (r.fallen && t > r.fall_time_s + 0.2) {
      r.steps = k + 1;
      break;
    }
  }
  const auto& d = cmd.diag;
  for (int f = 0; f < 2; ++f) {
    r.avatar_steps += static_cast<int>(d.feet[f].lift_offs);
    r.touch_downs += static_cast<int>(d.feet[f].touch_downs);
    r.refused += static_cast<int>(d.feet[f].refused_lift_offs);
    r.final_sole[f] = (world->LinkPose(sole_link[f]) * X_link_sole[f]).translation();
  }
  r.lcp_failures = static_cast<int>(d.lcp_failures);
  r.final_pelvis_xy = world->state().q.head<2>();
  r.final_pelvis_xy_travel_m = (r.final_pelvis_xy - r.start_pelvis_xy).norm();
  r.hand_err_p50_m = Percentile(hand_err, 0.5);
  r.hand_err_p95_m = Percentile(hand_err, 0.95);
  return r;
}

}  // namespace vh::inproc
