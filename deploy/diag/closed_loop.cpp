// vh-diag-closed-loop: a developer's closed-loop diagnostic. Runs a scenario variant's
// controller and physics cores in one process (no DDS) on the configs a demo run wrote to
// out/<scenario>/<variant>/, with the scenario's clip retargeted as the gateway does
// (--mode 0; --roles keeps only some target roles) or fixed hand offsets (--mode 1), and
// prints every --every seconds: pelvis height ratio, CoM, delta/d^2, LCP size/activity,
// passivity scale and tank, per foot the contact points, the normal force and centre of
// pressure measured in Bullet next to those the controller predicted for the torques it
// sent one step earlier (in parentheses), the foot tilt, the largest torque / limit, the
// clamped joints and the hand errors; --joints adds the fast or strongly driven joints.
// It ends with a summary line: min delta/d^2, min pelvis height ratio, LCP fallbacks and
// failures, steps with joint-limit rows, and the error of the predicted horizontal foot
// force. --delay 1 applies every command one step late (a realtime period missed).
#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "vh/controller/config.h"
#include "vh/controller/contacts.h"
#include "vh/controller/controller.h"
#include "vh/manikin/model.h"
#include "vh/inproc/cosim.h"
#include "vh/physics/config.h"
#include "vh/physics/node.h"
#include "vh/physics/world.h"

namespace fs = std::filesystem;
using vh::controller::TargetRole;

int main(int argc, char** argv) {
  CLI::App app{"vh-diag-closed-loop: in-process closed-loop diagnostic of a scenario variant (see the header of deploy/diag/closed_loop.cpp)"};
  std::string vdir, scen, roles = "all";
  double duration = 3.0, every = 0.05;
  int mode = 0;  // 0 clip, 1 fixed: hands offset
  double off = 0.1, jthr = 0.5, tthr = 1e9;
  bool joints = false;
  app.add_flag("--joints", joints, "also print joints faster than --jthr or with torque above --tthr");
  app.add_option("--jthr", jthr, "[rad/s]")->capture_default_str();
  app.add_option("--tthr", tthr, "[N m]")->capture_default_str();
  app.add_option("--vdir", vdir, "directory with the variant's physics.yaml and controller.yaml (a demo run's out/<scenario>/<variant>)")->required();
  app.add_option("--scenario", scen, "scenario directory (clip.bvh, gateway.yaml)")->required();
  std::string clip_path, gateway_path;
  app.add_option("--clip", clip_path, "clip (default: <scenario>/clip.bvh)");
  app.add_option("--gateway", gateway_path, "gateway config (default: <scenario>/gateway.yaml)");
  app.add_option("--duration", duration, "simulated seconds")->capture_default_str();
  app.add_option("--every", every, "print period [s]")->capture_default_str();
  app.add_option("--mode", mode, "0: the clip; 1: hands pushed forward by --off over 1 s")->capture_default_str();
  app.add_option("--off", off, "hand offset of --mode 1 [m]")->capture_default_str();
  app.add_option("--roles", roles, "comma list of core roles kept: pelvis,torso,head,lh,rh,lf,rf");
  int delay = 0;
  app.add_option("--delay", delay, "steps of command delay: 1 steps physics with the answer to the previous state (the pipelined lockstep)")
      ->check(CLI::Range(0, 1))->capture_default_str();
  CLI11_PARSE(app, argc, argv);
  const auto pcfg = vh::physics::LoadNodeConfig((fs::path(vdir) / "physics.yaml").string());
  auto parts = vh::physics::LoadNodeParts(pcfg);
  const vh::manikin::Model& model = *parts.model;
  auto world = vh::physics::World::Create(model, parts.scene, pcfg.world);
  world->Reset(model.NeutralConfiguration(), Eigen::VectorXd::Zero(model.nv()));
  const auto ccfg = vh::controller::LoadControllerConfig((fs::path(vdir) / "controller.yaml").string());
  auto ctrl = vh::controller::Controller::Create(model, ccfg);
  auto cmd = ctrl->MakeCommand();
  if (clip_path.empty()) clip_path = (fs::path(scen) / "clip.bvh").string();
  if (gateway_path.empty()) gateway_path = (fs::path(scen) / "gateway.yaml").string();
  vh::inproc::ClipTargets clip(clip_path, gateway_path);
  vh::mocap::TargetSet mts;
  vh::inproc::RoleMask keep = vh::inproc::AllRoles();
  if (roles != "all") {
    const char* names[] = {"pelvis", "torso", "head", "lh", "rh", "lf", "rf", "tool", "tool"};
    for (int r = 0; r < vh::controller::kNumTargetRoles; ++r)
      keep[r] = ("," + roles + ",").find("," + std::string(names[r]) + ",") != std::string::npos;
  }
  const int feet[2] = {model.Foot(vh::manikin::Role::kLeftFoot).link, model.Foot(vh::manikin::Role::kRightFoot).link};
  const int lh = model.RoleLink(vh::manikin::Role::kLeftHand), rh = model.RoleLink(vh::manikin::Role::kRightHand);
  Eigen::Vector3d lh0 = world->LinkPose(lh).translation(), rh0 = world->LinkPose(rh).translation();
  std::array<Eigen::Matrix<double, 6, 1>, 2> prev_w{};
  // The tasks whose errors are printed (ehl, ehr): those targeting the hands.
  std::array<int, 2> hand_task{{-1, -1}};
  for (int i = 0; i < ctrl->num_tasks(); ++i) {
    if (ctrl->task_target(i) == TargetRole::kLeftHand && hand_task[0] < 0) hand_task[0] = i;
    if (ctrl->task_target(i) == TargetRole::kRightHand && hand_task[1] < 0) hand_task[1] = i;
  }
  vh::controller::RobotState st;
  vh::controller::TargetSet targets;
  const double h = pcfg.world.step_s;
  const int steps = static_cast<int>(duration / h);
  const int pe = std::max(1, static_cast<int>(every / h));
  const double z0 = world->state().q(2);
  double min_delta = 1e300, min_pz = 1e300, min_delta_t = 0;
  int fallbacks = 0, failed = 0, limit_steps = 0;
  std::vector<double> fx_err;
  Eigen::VectorXd prev_tau = Eigen::VectorXd::Zero(model.nj());
  fx_err.reserve(static_cast<std::size_t>(steps) * 2);
  std::printf("#  t    pz    cx     cy   d/d2  lcp alpha  tank | L: n  Fz   copx  copy tilt | R: n Fz copx copy tilt | taumax clamp | ehl ehr\n");
  for (int k = 0; k < steps; ++k) {
    const auto& s = world->state();
    const double t = s.time_s;
    if (mode == 0) {
      clip.At(t, &mts);
      vh::inproc::ToControllerTargets(mts, keep, &targets);
    } else {
      const double a = std::min(1.0, t / 1.0);
      for (int f = 0; f < 2; ++f) {
        auto& o = targets[f == 0 ? TargetRole::kLeftHand : TargetRole::kRightHand];
        o.valid = true;
        o.X_world = world->LinkPose(f == 0 ? lh : rh);
        o.X_world.translation() = (f == 0 ? lh0 : rh0) + Eigen::Vector3d(a * off, 0, 0);
        o.linear_velocity.setZero();
        o.angular_velocity.setZero();
      }
    }
    vh::inproc::ToRobotState(model, s, &st);
    double Fz[2] = {0, 0};
    Eigen::Vector3d Fxy[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    Eigen::Vector3d cop[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
    int np[2] = {0, 0};
    for (int c = 0; c < s.num_contacts; ++c) {
      const auto& ct = s.contacts[static_cast<std::size_t>(c)];
      const bool a_link = ct.body_a >= 0 && ct.body_a < model.num_links();
      const bool b_link = ct.body_b >= 0 && ct.body_b < model.num_links();
      const int link = a_link && !b_link ? ct.body_a : -1;
      if (link >= 0) {
        const int f = vh::controller::FootOfLink(model, link);
        if (f >= 0) {
          Fz[f] += ct.normal_force_N;
          Fxy[f] += ct.friction_force_N + ct.normal_force_N * ct.normal;
          cop[f] += ct.normal_force_N * ct.point;
          ++np[f];
        }
      }
    }
    const auto stc = ctrl->Step(st, targets, &cmd);
    if (cmd.diag.support_valid && cmd.diag.delta_over_d2 < min_delta) {
      min_delta = cmd.diag.delta_over_d2;
      min_delta_t = t;
    }
    min_pz = std::min(min_pz, s.q(2) / z0);
    fallbacks += cmd.diag.lcp_fallback ? 1 : 0;
    failed += cmd.diag.lcp_status != vh::controller::LcpStatus::kOk ? 1 : 0;
    limit_steps += cmd.diag.lcp_limit_rows > 0 ? 1 : 0;
    for (int f = 0; f < 2; ++f)
      if (np[f] > 0 && prev_w[f][2] > 1) fx_err.push_back(std::abs(Fxy[f].x() - prev_w[f][0]));
    if (k % pe == 0) {
      // Bullet's forces (Fz, Fxy, cop) act during the step just taken, under the torques of
      // the previous command: they are compared with that command's prediction (prev_w).
      std::printf("      lcp m=%d contact=%d limit=%d it=%d fb=%d rp=%d st=%s res=%.1e  delta %.3e next %.3e next_free %.3e d %.3f\n", cmd.diag.lcp_size,
                  cmd.diag.lcp_contact_rows, cmd.diag.lcp_limit_rows, cmd.diag.lcp_iterations, cmd.diag.lcp_fallback ? 1 : 0, cmd.diag.lcp_reprojected ? 1 : 0,
                  vh::controller::ToString(cmd.diag.lcp_status), cmd.diag.lcp_residual, cmd.diag.delta, cmd.diag.delta_next,
                  cmd.diag.delta_next_free, cmd.diag.d);
      std::printf("      com x %.4f v %.4f pred %.4f | Fx L %.1f (%.1f) R %.1f (%.1f)\n", cmd.diag.com_xy.x(),
                  cmd.diag.com_velocity_xy.x(), cmd.diag.com_predicted_xy.x(), Fxy[0].x(), prev_w[0][0], Fxy[1].x(),
                  prev_w[1][0]);
      const auto& d = cmd.diag;
      double taumax = 0;
      for (int i = 0; i < cmd.tau.size(); ++i)
        if (model.effort_limits()[i] > 0) taumax = std::max(taumax, std::abs(cmd.tau[i]) / model.effort_limits()[i]);
      std::printf("%5.2f %5.3f %6.3f %6.3f %6.2f %d%d %5.2f %5.2f |", t, s.q(2) / z0, d.com_xy.x(), d.com_xy.y(),
                  d.delta_over_d2, d.lcp_size, d.lcp_active ? 1 : 0, d.passivity_scale, d.tank_J);
      for (int f = 0; f < 2; ++f) {
        Eigen::Vector3d c = Fz[f] > 0 ? Eigen::Vector3d(cop[f] / Fz[f]) : Eigen::Vector3d::Zero();
        const Eigen::Isometry3d X = world->LinkPose(feet[f]) * model.Foot(f == 0 ? vh::manikin::Role::kLeftFoot : vh::manikin::Role::kRightFoot).X_link_sole;
        const Eigen::Vector3d cl = X.inverse() * c;
        const auto& pw = prev_w[f];
        std::printf(" %2d %6.1f(%6.1f) %6.3f(%6.3f) %6.3f %5.2f |", np[f], Fz[f], pw[2], cl.x(), pw[2] > 1 ? -pw[4] / pw[2] : 0.0, cl.y(),
                    std::acos(std::clamp(X.linear()(2, 2), -1.0, 1.0)) * 57.3);
      }
      std::printf(" %4.2f %2d | %5.3f %5.3f st=%s\n", taumax, d.clamped_joints,
                  hand_task[0] >= 0 ? d.tasks[hand_task[0]].position_error_m : 0.0,
                  hand_task[1] >= 0 ? d.tasks[hand_task[1]].position_error_m : 0.0, vh::controller::ToString(stc));
      if (joints) {
        std::printf("   base v %6.2f %6.2f %6.2f w %6.2f %6.2f %6.2f\n", s.v[0], s.v[1], s.v[2], s.v[3], s.v[4], s.v[5]);
        for (int j = 0; j < model.nj(); ++j) {
          if (std::abs(s.v[6 + j]) > jthr || std::abs(cmd.tau[j]) > tthr)
            std::printf("   %-24s q %6.3f v %6.2f tau %7.2f (lim %5.1f)\n", model.joint_names()[j].c_str(), s.q[7 + j], s.v[6 + j], cmd.tau[j], model.effort_limits()[j]);
        }
      }
    }
    prev_w = cmd.diag.foot_wrench;
    world->Step(delay > 0 && k > 0 ? prev_tau : cmd.tau);
    prev_tau = cmd.tau;
  }
  std::sort(fx_err.begin(), fx_err.end());
  auto pct = [&](double p) {
    return fx_err.empty() ? 0.0 : fx_err[static_cast<std::size_t>(p * static_cast<double>(fx_err.size() - 1))];
  };
  std::printf("# summary over %d steps: min delta/d^2 %.4f at t=%.3f s, min pelvis height ratio %.3f, LCP fallbacks %d, "
              "failures %d, steps with joint-limit rows %d, |Fx Bullet - predicted| per foot p50 %.2f p99 %.2f max %.2f N\n",
              steps, min_delta, min_delta_t, min_pz, fallbacks, failed, limit_steps, pct(0.5), pct(0.99), pct(1.0));
  return 0;
}
