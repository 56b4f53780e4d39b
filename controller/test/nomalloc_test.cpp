// Step() under Eigen's own allocation guard (EIGEN_RUNTIME_NO_MALLOC with eigen_assert
// active in the core and here) and the operator-new counter, with the LCP active, guides
// fading and the support changing.
#include <gtest/gtest.h>

#include "test_util.h"
#include "vh/testing/alloc_counter.h"

namespace vh::controller {
namespace {

TEST(RealTime, StepAllocatesNothingUnderEigenNoMalloc) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  for (auto support : {BalanceConfig::Support::kEllipse, BalanceConfig::Support::kPolygon}) {
    ControllerConfig cfg = ControllerConfig::Defaults();
    cfg.balance.support = support;
    cfg.balance.brake_time_s = 0.3;
    GuideConfig g;
    g.name = "drill";
    g.task = "right_hand";
    g.fade_s = 0.01;
    g.position = GuideConfig::Position::kLine;
    g.orientation = GuideConfig::Orientation::kFixed;
    cfg.guides.push_back(g);
    auto ctl = Controller::Create(model, cfg);
    CommandOut out = ctl->MakeCommand();
    RobotState s;
    s.q = model.NeutralConfiguration();
    s.v = Eigen::VectorXd::Zero(model.nv());
    manikin::ComputeAll(model, data, s.q, s.v);
    testing::FeetOnFloor(model, data, &s);
    s.v.head<3>() = Eigen::Vector3d(0.6, 0.1, 0.0);  // CoM heading out: the LCP works
    TargetSet t;
    t[TargetRole::kRightHand].valid = true;
    t[TargetRole::kRightHand].X_world.translation() = Eigen::Vector3d(0.5, -0.2, 0.9);
    ctl->Step(s, t, &out);
    vh::testing::AllocationScope scope;
    Eigen::internal::set_is_malloc_allowed(false);
    bool active = false;
    for (int k = 0; k < 50; ++k) {
      if (k == 10) ctl->SetGuideActive("drill", false);
      if (k == 30) ctl->SetGuideActive("drill", true);
      s.feet[0].num_points = (k % 7 == 3) ? 0 : 4;
      ctl->Step(s, t, &out);
      active = active || out.diag.lcp_active;
    }
    Eigen::internal::set_is_malloc_allowed(true);
    EXPECT_EQ(scope.Count(), 0u);
    EXPECT_TRUE(active);
  }
}

// The neutral pose with the feet on the floor, joint j (if >= 0) at q_j moving at v_j.
RobotState NeutralOnTheFloor(const manikin::Model& model, manikin::Data& data, int j, double q_j, double v_j) {
  RobotState s;
  s.q = model.NeutralConfiguration();
  s.v = Eigen::VectorXd::Zero(model.nv());
  if (j >= 0) {
    s.q[7 + j] = q_j;
    s.v[6 + j] = v_j;
  }
  manikin::ComputeAll(model, data, s.q, s.v);
  testing::FeetOnFloor(model, data, &s);
  return s;
}

// The right hand's target: where the hand is (after FK), moved by d.
TargetSet RightHandMoved(const manikin::Model& model, const manikin::Data& data, const Eigen::Vector3d& d) {
  TargetSet t;
  t[TargetRole::kRightHand].valid = true;
  t[TargetRole::kRightHand].X_world = data.X_world_link[model.RoleLink(manikin::Role::kRightHand)];
  t[TargetRole::kRightHand].X_world.translation() += d;
  return t;
}

// The same with the contact-wrench rows and the joint-limit rows both present and binding:
// a far hand target (its base part through the feet) rolls the feet without the rows, and
// an elbow at its lower limit moves fast into it.
TEST(RealTime, StepWithContactAndJointLimitRowsAllocatesNothing) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  ControllerConfig cfg = ControllerConfig::Defaults();
  cfg.stepping.enabled = false;
  cfg.balance.contact_rows = true;
  cfg.balance.joint_limit_rows = true;
  cfg.balance.min_normal_N = 10.0;
  cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kContacts;
  cfg.tasks[3].max_force_N = 40.0;
  int elbow = -1;
  for (int j = 0; j < model.nj(); ++j)
    if (model.joint_names()[j].find("r_elbow") != std::string::npos && elbow < 0) elbow = j;
  ASSERT_GE(elbow, 0);
  // The elbow at its limit (default rows), moving fast into it.
  RobotState s = NeutralOnTheFloor(model, data, elbow, model.lower_limits()[elbow] + 0.0005, -1.5);
  const TargetSet t = RightHandMoved(model, data, Eigen::Vector3d(0.6, -0.1, 0.0));
  // Shrunk sole boxes (sole frame), and how far a centre of pressure leaves them.
  std::array<Eigen::Vector4d, 2> box;
  for (int f = 0; f < 2; ++f) {
    const auto& c = model.Foot(f == 0 ? manikin::Role::kLeftFoot : manikin::Role::kRightFoot).corners_sole;
    box[f] = Eigen::Vector4d(1e9, -1e9, 1e9, -1e9);
    for (const auto& p : c) {
      box[f] = Eigen::Vector4d(std::min(box[f][0], p.x()), std::max(box[f][1], p.x()),
                               std::min(box[f][2], p.y()), std::max(box[f][3], p.y()));
    }
    box[f] += Eigen::Vector4d(1, -1, 1, -1) * cfg.balance.cop_margin_m;
  }
  auto outside = [&](const Diagnostics& d) {
    double o = -1e9;
    for (int f = 0; f < 2; ++f) {
      const auto& w = d.foot_wrench[f];
      const double cx = -w[4] / w[2], cy = w[3] / w[2];
      o = std::max({o, box[f][0] - cx, cx - box[f][1], box[f][2] - cy, cy - box[f][3]});
    }
    return o;
  };
  {
    ControllerConfig off = cfg;
    off.balance.contact_rows = false;
    auto ctl = Controller::Create(model, off);
    CommandOut out = ctl->MakeCommand();
    ctl->Step(s, t, &out);
    ASSERT_GT(outside(out.diag), 0.005) << "the state must need the contact rows";
  }
  auto ctl = Controller::Create(model, cfg);
  CommandOut out = ctl->MakeCommand();
  ctl->Step(s, t, &out);  // warm-up (held targets initialised)
  vh::testing::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  int with_contact = 0, with_limits = 0, ok = 0;
  double worst_outside = -1e9;
  for (int k = 0; k < 30; ++k) {
    s.feet[1].num_points = (k % 10 == 9) ? 0 : 4;  // one foot down now and then
    const StepStatus st = ctl->Step(s, t, &out);
    with_contact += out.diag.lcp_contact_rows > 0 && out.diag.lcp_active;
    with_limits += out.diag.lcp_limit_rows > 0;
    if (st == StepStatus::kOk && s.feet[1].num_points > 0) {
      ++ok;
      worst_outside = std::max(worst_outside, outside(out.diag));
    }
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.Count(), 0u);
  EXPECT_EQ(with_contact, 30);
  EXPECT_EQ(with_limits, 30);
  EXPECT_GT(ok, 0);
  // The rows did bind: the centres of pressure are back inside (CFM give below 1 mm).
  EXPECT_LT(worst_outside, 1e-3);
}

// balance.distribute_feet_wrench: the pressure moved between the soles (a small LCP over
// fixed-size matrices) allocates nothing. A far target to the right puts the centres of
// pressure outside the soles sideways, so the distribution acts at every step with both feet.
TEST(RealTime, StepWithTheFeetWrenchDistributionAllocatesNothing) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  ControllerConfig cfg = ControllerConfig::Defaults();
  cfg.stepping.enabled = false;
  cfg.balance.distribute_feet_wrench = true;
  cfg.balance.min_normal_N = 10.0;
  cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kContacts;
  cfg.tasks[3].max_force_N = 40.0;
  RobotState s = NeutralOnTheFloor(model, data, -1, 0.0, 0.0);
  const TargetSet t = RightHandMoved(model, data, Eigen::Vector3d(0.0, -0.6, 0.0));
  auto ctl = Controller::Create(model, cfg);
  CommandOut out = ctl->MakeCommand();
  ctl->Step(s, t, &out);  // warm-up (held targets initialised)
  vh::testing::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  int active = 0;
  for (int k = 0; k < 30; ++k) {
    s.feet[1].num_points = (k % 10 == 9) ? 0 : 4;  // one foot down now and then
    ctl->Step(s, t, &out);
    active += out.diag.distribute_active;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.Count(), 0u);
  EXPECT_EQ(active, 27);  // every step with both feet down
  EXPECT_EQ(out.diag.distribute_failures, 0);
}

// Stepping on, capture-point rows: the support phases go through unloading, swing (the foot
// a tracking task, the task order re-sorted), touch-down and loading without allocating.
// The base moves toward the left foot so the capture point is over the left sole.
TEST(RealTime, StepWithSupportPhasesAllocatesNothing) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  ControllerConfig cfg = ControllerConfig::Defaults();
  cfg.stepping.enabled = true;
  cfg.stepping.scale = 1.0;
  cfg.balance.criterion = BalanceConfig::Criterion::kCapturePoint;
  RobotState s;
  TargetSet t;
  testing::ReadyToStepOnTheLeft(model, data, &s, &t);
  const manikin::Role fr[2] = {manikin::Role::kLeftFoot, manikin::Role::kRightFoot};
  auto ctl = Controller::Create(model, cfg);
  CommandOut out = ctl->MakeCommand();
  ctl->Step(s, t, &out);  // warm-up (held targets initialised)
  std::array<bool, 5> seen{};
  vh::testing::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 800; ++k) {
    const bool up = k >= 10 && k < 400;  // the actor lifts the right foot
    t[TargetRole::kRightFoot].X_world.translation().z() =
        data.X_world_link[model.Foot(fr[1]).link].translation().z() + (up ? 0.1 : 0.0);
    ctl->Step(s, t, &out);
    seen[static_cast<int>(out.diag.feet[1].phase)] = true;
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.Count(), 0u);
  for (int p = 0; p < 5; ++p) EXPECT_TRUE(seen[p]) << ToString(static_cast<FootPhase>(p));
  EXPECT_EQ(out.diag.feet[1].lift_offs, 1u);
  EXPECT_EQ(out.diag.feet[1].touch_downs, 1u);
  EXPECT_EQ(out.diag.balance_criterion, 1);
}


// Stepping with a held pelvis task followed by the trapezoidal, CoM-following profile
// (stepping.pelvis_follow_accel_mps2, pelvis_follow_com) through an unloading: no allocation.
TEST(RealTime, StepWithTheFollowedPelvisAllocatesNothing) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  ControllerConfig cfg = ControllerConfig::Defaults();
  cfg.tasks.push_back(testing::HeldPelvisTask());
  cfg.stepping.enabled = true;
  cfg.stepping.pelvis_follow_accel_mps2 = 2.0;
  cfg.stepping.pelvis_follow_com = true;
  cfg.stepping.unload_max_s = 5.0;
  RobotState s;
  s.q = model.NeutralConfiguration();
  s.v = Eigen::VectorXd::Zero(model.nv());
  manikin::ComputeAll(model, data, s.q, s.v);
  testing::FeetOnFloor(model, data, &s);
  TargetSet t;
  t.contacts.valid = true;
  t.contacts.in_contact = {false, true};  // the actor lifts the left foot
  auto ctl = Controller::Create(model, cfg);
  CommandOut out = ctl->MakeCommand();
  ctl->Step(s, t, &out);  // warm-up (held targets initialised)
  double vmax = 0.0;
  vh::testing::AllocationScope scope;
  Eigen::internal::set_is_malloc_allowed(false);
  for (int k = 0; k < 300; ++k) {
    ctl->Step(s, t, &out);
    vmax = std::max(vmax, out.diag.pelvis_follow_velocity_xy.norm());
  }
  Eigen::internal::set_is_malloc_allowed(true);
  EXPECT_EQ(scope.Count(), 0u);
  EXPECT_EQ(out.diag.feet[0].phase, FootPhase::kUnloading);
  EXPECT_GT(vmax, 0.1);  // the reference did move
}

}  // namespace
}  // namespace vh::controller
