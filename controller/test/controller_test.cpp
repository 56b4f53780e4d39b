// Controller behaviour on the generated manikin with the feet-held dynamics computed in the
// test itself (dense inverses): strict priorities, guide fade-in, passivity of the closed
// loop over 10 s, and an allocation-free Step.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"
#include "vh/testing/alloc_counter.h"

#ifdef EIGEN_RUNTIME_NO_MALLOC
#define VH_EIGEN_NO_MALLOC(x) Eigen::internal::set_is_malloc_allowed(x)
#else
#define VH_EIGEN_NO_MALLOC(x) (void)0
#endif

namespace vh::controller {
namespace {

using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;

struct Rig {
  manikin::Model model = testing::MakeManikin(1.75, 70.0);
  manikin::Data data{model};
  RobotState state;
  TargetSet targets;

  // Upper-body joints perturbed (legs straight so the soles stay flat on z = 0).
  explicit Rig(unsigned seed = 21, double amp = 0.25) {
    testing::PerturbedStandingPose(model, data, seed, amp, &state);
    // Targets: hands and head displaced from where they are.
    SetTarget(TargetRole::kLeftHand, manikin::Role::kLeftHand, Vector3d(0.08, 0.05, 0.1), 0.3);
    SetTarget(TargetRole::kRightHand, manikin::Role::kRightHand, Vector3d(0.1, -0.04, 0.05), -0.2);
    SetTarget(TargetRole::kHead, manikin::Role::kHead, Vector3d(0.0, 0.0, 0.0), 0.25);
  }
  void SetTarget(TargetRole tr, manikin::Role r, const Vector3d& dp, double angle) {
    Target& t = targets[tr];
    t.valid = true;
    t.X_world = data.X_world_link[model.RoleLink(r)];
    t.X_world.translation() += dp;
    t.X_world.linear() = Eigen::AngleAxisd(angle, Vector3d(0.3, 1, 0.2).normalized()).toRotationMatrix() *
                         t.X_world.linear();
  }
};

ControllerConfig BaseConfig() {
  ControllerConfig c = ControllerConfig::Defaults();
  c.stepping.enabled = false;
  return c;
}

// The priority and passivity properties are those of the task controller; the LCP's
// constraint torques (like contact forces, they hold and push) are outside them. The rig's
// arbitrary state has centres of pressure far outside the soles, so the contact-wrench
// rows would act at once: these tests run the task controller without the LCP.
ControllerConfig TaskConfigOnly() {
  ControllerConfig c = BaseConfig();
  c.balance.enabled = false;
  return c;
}

// Task Jacobian (6 x nv) of a role's link origin.
MatrixXd RoleJacobian(const manikin::Model& model, manikin::Data& data, manikin::Role r) {
  MatrixXd J(6, model.nv());
  manikin::PointJacobian(model, data, model.RoleLink(r), Vector3d::Zero(), J);
  return J;
}

TEST(Priorities, PostureTorqueChangesNoHigherTaskAcceleration) {
  Rig rig;
  ControllerConfig with = TaskConfigOnly(), without = TaskConfigOnly();
  with.posture.kp = 60.0;
  with.posture.kd = 0.0;
  without.posture.enabled = false;
  auto a = Controller::Create(rig.model, with);
  auto b = Controller::Create(rig.model, without);
  CommandOut oa = a->MakeCommand(), ob = b->MakeCommand();
  ASSERT_EQ(a->Step(rig.state, rig.targets, &oa), StepStatus::kOk);
  ASSERT_EQ(b->Step(rig.state, rig.targets, &ob), StepStatus::kOk);
  ASSERT_FALSE(oa.diag.lcp_active);
  ASSERT_FALSE(ob.diag.lcp_active);
  ASSERT_EQ(oa.diag.clamped_joints, 0);
  ASSERT_DOUBLE_EQ(oa.diag.passivity_scale, 1.0);
  const auto cd = testing::FeetHeld(rig.model, rig.data, rig.state.q, rig.state.v);
  const VectorXd dvdot = cd.A * (oa.generalized - ob.generalized);
  // The posture does act (in the null space)...
  EXPECT_GT(dvdot.norm(), 1e-2);
  // ... but accelerates none of the tasks above it.
  for (auto r : {manikin::Role::kLeftHand, manikin::Role::kRightHand, manikin::Role::kHead}) {
    const MatrixXd J6 = RoleJacobian(rig.model, rig.data, r);
    // The head task is orientation only (Defaults()): its rows are the angular ones.
    const MatrixXd J = r == manikin::Role::kHead ? MatrixXd(J6.bottomRows<3>()) : J6;
    const VectorXd acc = J * dvdot;
    EXPECT_LE(acc.cwiseAbs().maxCoeff(), 1e-9) << manikin::RoleName(r) << " damped rows " << oa.diag.damped_rows << " tasks active " << oa.diag.tasks[0].active << oa.diag.tasks[1].active << oa.diag.tasks[2].active << oa.diag.tasks[3].active << oa.diag.tasks[4].active;
  }
  // The head (level 3) does not disturb the hands (level 2) either, while it does act.
  ControllerConfig nohead = without;
  nohead.tasks.pop_back();
  auto c = Controller::Create(rig.model, nohead);
  CommandOut oc = c->MakeCommand();
  ASSERT_EQ(c->Step(rig.state, rig.targets, &oc), StepStatus::kOk);
  const VectorXd dh = cd.A * (ob.generalized - oc.generalized);
  EXPECT_GT((RoleJacobian(rig.model, rig.data, manikin::Role::kHead).bottomRows<3>() * dh).norm(), 1e-2);
  for (auto r : {manikin::Role::kLeftHand, manikin::Role::kRightHand}) {
    EXPECT_LE((RoleJacobian(rig.model, rig.data, r) * dh).cwiseAbs().maxCoeff(), 1e-9);
  }
}

TEST(Base, CommandedBaseTorquesAreExactlyZeroAndRealiseTheWantedMotion) {
  Rig rig;
  ControllerConfig cfg = BaseConfig();
  cfg.balance.enabled = false;
  auto ctl = Controller::Create(rig.model, cfg);
  CommandOut out = ctl->MakeCommand();
  ASSERT_EQ(ctl->Step(rig.state, rig.targets, &out), StepStatus::kOk);
  for (int i = 0; i < 6; ++i) EXPECT_EQ(out.generalized[i], 0.0);
  EXPECT_EQ(out.tau.size(), rig.model.nj());
  // The joint torques realise the wanted generalized force through the feet: the
  // difference is a wrench of the feet (in range(Jc^T)), so the feet-held system gets
  // exactly the acceleration of a fully actuated one.
  const auto cd = testing::FeetHeld(rig.model, rig.data, rig.state.q, rig.state.v);
  const VectorXd diff = out.generalized - out.wanted;
  ASSERT_GT(out.wanted.head<6>().norm(), 1e-3);  // the base does want a force
  EXPECT_LE((cd.A * diff).cwiseAbs().maxCoeff(), 1e-10 * out.wanted.norm());
  const VectorXd f = cd.Jc.transpose().colPivHouseholderQr().solve(-diff);
  EXPECT_LE((cd.Jc.transpose() * f + diff).cwiseAbs().maxCoeff(), 1e-9 * out.wanted.norm());
}

// moment_length_yaw_m makes a foot's vertical moment cheaper in the realisation: the base
// is still exactly unactuated and the wanted motion exactly realised, and a yaw moment of
// the tasks moves from opposite horizontal forces on the two feet (which a lightly loaded
// foot cannot hold by friction) into the feet's own vertical moments.
TEST(Base, YawMomentLengthKeepsTheRealisationExactAndCarriesYawByTheFeetMoments) {
  Rig rig;
  const auto cd = testing::FeetHeld(rig.model, rig.data, rig.state.q, rig.state.v);
  ASSERT_EQ(cd.Jc.rows(), 12);
  struct Split {
    double yaw_moments = 0, x_couple = 0;
  };
  auto run = [&](double yaw_length) {
    ControllerConfig cfg = BaseConfig();
    cfg.balance.enabled = false;
    cfg.moment_length_yaw_m = yaw_length;
    auto ctl = Controller::Create(rig.model, cfg);
    CommandOut out = ctl->MakeCommand();
    EXPECT_EQ(ctl->Step(rig.state, rig.targets, &out), StepStatus::kOk);
    for (int i = 0; i < 6; ++i) EXPECT_EQ(out.generalized[i], 0.0);
    const VectorXd diff = out.generalized - out.wanted;
    EXPECT_LE((cd.A * diff).cwiseAbs().maxCoeff(), 1e-10 * out.wanted.norm());
    // The feet wrench realised (world frame, at the sole points): Jc^T f = -diff.
    const VectorXd f = cd.Jc.transpose().colPivHouseholderQr().solve(-diff);
    EXPECT_LE((cd.Jc.transpose() * f + diff).cwiseAbs().maxCoeff(), 1e-9 * out.wanted.norm());
    return Split{std::abs(f[5]) + std::abs(f[11]), std::abs(f[0] - f[6])};
  };
  const Split plain = run(0.0), yaw = run(0.1);
  ASSERT_GT(plain.x_couple, 1.0);  // the rig's tasks do ask for a yaw moment
  EXPECT_GT(yaw.yaw_moments, 2.0 * plain.yaw_moments);
  EXPECT_LT(yaw.x_couple, 0.5 * plain.x_couple);
}

TEST(Guides, FadeInHasNoTorqueStep) {
  Rig rig;
  auto make = [&](double fade) {
    ControllerConfig cfg = BaseConfig();
    cfg.balance.enabled = false;  // the LCP is piecewise linear in the torque: test the fade alone
    GuideConfig g;
    g.name = "drill";
    g.task = "right_hand";
    g.active = false;
    g.fade_s = fade;
    g.position = GuideConfig::Position::kLine;
    g.point = rig.data.X_world_link[rig.model.RoleLink(manikin::Role::kRightHand)].translation() +
              Vector3d(0.1, 0.05, -0.05);
    g.direction = Vector3d::UnitX();
    g.orientation = GuideConfig::Orientation::kFixed;
    g.R_world_guide = Eigen::AngleAxisd(0.1, Vector3d::UnitY()).toRotationMatrix() *
                      rig.data.X_world_link[rig.model.RoleLink(manikin::Role::kRightHand)].linear();
    g.kp_pos = 800.0;  // soft enough that no torque reaches its limit (the clamp is nonlinear)
    g.kp_rot = 40.0;
    cfg.guides.push_back(g);
    return Controller::Create(rig.model, cfg);
  };
  const double fade = 0.2, h = 0.001;
  auto inst = make(0.0);
  CommandOut off = inst->MakeCommand(), on = inst->MakeCommand();
  inst->Step(rig.state, rig.targets, &off);
  ASSERT_TRUE(inst->SetGuideActive("drill", true));
  inst->Step(rig.state, rig.targets, &on);
  const double jump = (on.tau - off.tau).cwiseAbs().maxCoeff();
  ASSERT_GT(jump, 1.0);
  ASSERT_EQ(on.diag.clamped_joints, 0) << "off " << off.diag.clamped_joints;
  ASSERT_EQ(off.diag.clamped_joints, 0);
  auto faded = make(fade);
  CommandOut prev = faded->MakeCommand(), cur = faded->MakeCommand();
  faded->Step(rig.state, rig.targets, &prev);
  ASSERT_TRUE(faded->SetGuideActive("drill", true));
  double max_step = 0.0;
  for (int k = 0; k < 300; ++k) {
    faded->Step(rig.state, rig.targets, &cur);
    max_step = std::max(max_step, (cur.tau - prev.tau).cwiseAbs().maxCoeff());
    prev.tau = cur.tau;
  }
  EXPECT_NEAR(cur.diag.guides[0].blend, 1.0, 1e-12);
  EXPECT_LE((cur.tau - on.tau).cwiseAbs().maxCoeff(), 1e-9 * std::max(1.0, jump));
  // Smoothstep slope <= 1.5: no step above 1.5 h / fade of the instantaneous jump (+ the
  // nonlinearity of the LCP/clamp, absent here).
  EXPECT_LE(max_step, 1.5 * h / fade * jump * (1 + 1e-6) + 1e-9);
  EXPECT_FALSE(faded->SetGuideActive("no_such_guide", true));
}

// Closed loop with the manikin's own feet-held dynamics, RK4 at 1 ms for 10 s, fixed
// targets, no external input: the total energy never increases beyond numerical noise.
struct EnergyRun {
  double max_increase = 0.0;      // beyond the step's integration error estimate
  double max_raw_increase = 0.0;  // raw (for the report)
  double e0 = 0.0, e_end = 0.0;
  double min_scale = 1.0;
};
EnergyRun RunClosedLoop(const ControllerConfig& cfg, double seconds) {
  Rig rig(33, 0.3);
  auto ctl = Controller::Create(rig.model, cfg);
  CommandOut out = ctl->MakeCommand();
  const manikin::Model& m = rig.model;
  manikin::Data d(m);
  const double h = std::getenv("VH_H") ? std::atof(std::getenv("VH_H")) : 0.001;
  const int nq = m.nq(), nv = m.nv();
  RobotState s = rig.state;
  auto deriv = [&](const VectorXd& q, const VectorXd& v, VectorXd* vdot, double* scale) {
    s.q = q;
    s.v = v;
    ctl->Step(s, rig.targets, &out);
    const auto cd = testing::FeetHeld(m, d, q, v);
    *vdot = cd.A * (out.generalized - d.bias) + cd.c;
    *scale = std::min(*scale, out.diag.passivity_scale);
  };
  auto energy = [&](const VectorXd& q, const VectorXd& v) {
    s.q = q;
    s.v = v;
    ctl->Step(s, rig.targets, &out);
    manikin::ComputeAll(m, d, q, v);
    double e = 0.5 * v.dot(d.M * v) + out.diag.spring_energy_J;
    // Gravity potential; with gravity compensation the compensator is itself a conservative
    // element with potential -m g z_com, and the two cancel.
    if (!cfg.gravity_compensation) e += m.total_mass() * manikin::kGravity * d.com.z();
    return e;
  };
  // RK4 in exponential coordinates around the step's start (Munthe-Kaas): the chart
  // xi -> Integrate(q0, xi, 1) with xi_rot' = dexp^-1(xi_rot) omega (left trivialisation),
  // so the base rotation is integrated to 4th order too.
  VectorXd q = rig.state.q, v = VectorXd::Zero(nv), qt(nq);
  EnergyRun r;
  r.e0 = energy(q, v);
  double e_prev = r.e0;
  const int steps = static_cast<int>(seconds / h);
  auto stage = [&](const VectorXd& q0, const VectorXd& xi, const VectorXd& vs, VectorXd* dxi,
                   VectorXd* dv) {
    manikin::Integrate(m, q0, xi, 1.0, qt);
    deriv(qt, vs, dv, &r.min_scale);
    *dxi = vs;
    const Vector3d u = xi.segment<3>(3), w = vs.segment<3>(3);
    dxi->segment<3>(3) = w - 0.5 * u.cross(w) + (1.0 / 12.0) * u.cross(u.cross(w));
  };
  VectorXd z0 = VectorXd::Zero(nv), a1(nv), a2(nv), a3(nv), a4(nv), b1(nv), b2(nv), b3(nv), b4(nv);
  auto rk4 = [&](const VectorXd& q0, const VectorXd& v0, double dt, VectorXd* q1, VectorXd* v1) {
    stage(q0, z0, v0, &a1, &b1);
    stage(q0, 0.5 * dt * a1, v0 + 0.5 * dt * b1, &a2, &b2);
    stage(q0, 0.5 * dt * a2, v0 + 0.5 * dt * b2, &a3, &b3);
    stage(q0, dt * a3, v0 + dt * b3, &a4, &b4);
    const VectorXd xi = dt / 6.0 * (a1 + 2 * a2 + 2 * a3 + a4);
    manikin::Integrate(m, q0, xi, 1.0, *q1);
    *v1 = v0 + dt / 6.0 * (b1 + 2 * b2 + 2 * b3 + b4);
  };
  VectorXd qn(nq), vn(nv), qh(nq), vh(nv);
  for (int k = 0; k < steps; ++k) {
    rk4(q, v, h, &qn, &vn);
    const double e = energy(qn, vn);
    if (e > e_prev) {
      // Numerical noise of this step, estimated by step doubling (two half steps): an
      // increase beyond it would be energy injected by the controller.
      rk4(q, v, 0.5 * h, &qh, &vh);
      rk4(qh, vh, 0.5 * h, &qh, &vh);
      const double noise = std::abs(energy(qh, vh) - e) * 16.0 / 15.0;
      const double excess = (e - e_prev) - 2.0 * noise;
      if (excess > r.max_increase && std::getenv("VH_DEBUG_ENERGY"))
        printf("k %d dE %g noise %g E %g\n", k, e - e_prev, noise, e);
      r.max_increase = std::max(r.max_increase, excess);
      r.max_raw_increase = std::max(r.max_raw_increase, e - e_prev);
    }
    q = qn;
    v = vn;
    e_prev = e;
  }
  r.e_end = e_prev;
  return r;
}

TEST(Passivity, EnergyNeverIncreasesOverTenSecondsWithGravityCompensation) {
  ControllerConfig cfg = TaskConfigOnly();
  cfg.tank_capacity_J = 0.0;  // stateless guard: RK4 may call Step at intermediate states
  const EnergyRun r = RunClosedLoop(cfg, 10.0);
  RecordProperty("e0", std::to_string(r.e0));
  RecordProperty("e_end", std::to_string(r.e_end));
  EXPECT_LT(r.e_end, 0.5 * r.e0);  // it does move and dissipate
  EXPECT_LE(r.max_increase, 1e-9 * r.e0)
      << "e0 " << r.e0 << " e_end " << r.e_end << " raw " << r.max_raw_increase;
  std::printf("energy %.6f J -> %.6f J, largest step increase %.3g J (within the RK4 error)\n",
              r.e0, r.e_end, r.max_raw_increase);
}

TEST(Passivity, EnergyWithGravityNeverIncreasesWithoutCompensation) {
  ControllerConfig cfg = TaskConfigOnly();
  cfg.tank_capacity_J = 0.0;
  cfg.gravity_compensation = false;
  cfg.posture.kp = 800.0;  // holds the body against gravity (it sags, then settles)
  cfg.posture.kd = 20.0;
  const EnergyRun r = RunClosedLoop(cfg, 3.0);
  EXPECT_LT(r.e_end, r.e0);
  // Energy here is dominated by ~700 J of gravity potential; the spring saturation and the
  // passivity guard make the right-hand side non-smooth, where the step-doubling noise
  // estimate is unreliable: tolerance 1e-5 of the total.
  EXPECT_LE(r.max_increase, 1e-5 * std::abs(r.e0))
      << "e0 " << r.e0 << " e_end " << r.e_end << " raw " << r.max_raw_increase;
  std::printf("energy %.6f J -> %.6f J, largest step increase %.3g J (within the RK4 error)\n",
              r.e0, r.e_end, r.max_raw_increase);
}

TEST(RealTime, StepAllocatesNothing) {
  Rig rig;
  for (auto support : {BalanceConfig::Support::kEllipse, BalanceConfig::Support::kPolygon}) {
    ControllerConfig cfg = ControllerConfig::Defaults();
    cfg.balance.support = support;
    cfg.balance.brake_time_s = 0.2;
    GuideConfig g;
    g.name = "lamp";
    g.task = "left_hand";
    g.orientation = GuideConfig::Orientation::kAim;
    g.point = Vector3d(1.0, 0.3, 1.0);
    cfg.guides.push_back(g);
    auto ctl = Controller::Create(rig.model, cfg);
    CommandOut out = ctl->MakeCommand();
    RobotState s = rig.state;
    s.v.setConstant(0.3);  // moving: LCP active, passivity guard busy
    // CoM pushed toward the edge through the targets: the LCP works.
    TargetSet t = rig.targets;
    t[TargetRole::kHead].X_world.translation().x() += 0.5;
    ctl->Step(s, t, &out);  // warm-up (held targets initialised)
    vh::testing::AllocationScope scope;
    VH_EIGEN_NO_MALLOC(false);
    for (int k = 0; k < 20; ++k) {
      s.feet[1].num_points = (k % 5 == 0) ? 0 : 4;  // support changes
      ctl->Step(s, t, &out);
    }
    ctl->SetGuideActive("lamp", false);
    ctl->Step(s, t, &out);
    VH_EIGEN_NO_MALLOC(true);
    EXPECT_EQ(scope.Count(), 0u);
    EXPECT_GT(out.diag.lcp_size, 0);
  }
}


// The lean feet-held dynamics (M^-1 and A never formed: products with A through the tree's
// factor of M and the feet's columns) against the unoptimised dense path (M^-1 and A as
// dense matrices, as the controller computed them before) over a few hundred steps of a
// moving manikin with guides, the LCP active (CoM, contact and joint-limit rows), ellipse
// and polygon support, and stepping on (support phases through an unloading): the torques
// sent, the LCP's size and activity and the predictions agree to rounding.
TEST(LeanDynamics, StepsEqualTheDenseReferenceToRounding) {
  Rig rig;
  const auto& lo = rig.model.lower_limits();
  for (int variant = 0; variant < 3; ++variant) {
    ControllerConfig cfg = ControllerConfig::Defaults();
    cfg.balance.support = variant == 1 ? BalanceConfig::Support::kPolygon : BalanceConfig::Support::kEllipse;
    cfg.balance.brake_time_s = 0.3;
    GuideConfig g;
    g.name = "drill";
    g.task = "right_hand";
    g.position = GuideConfig::Position::kLine;
    g.point = Vector3d(0.4, -0.2, 0.9);
    g.orientation = GuideConfig::Orientation::kFixed;
    cfg.guides.push_back(g);
    GuideConfig l;
    l.name = "lamp";
    l.task = "left_hand";
    l.orientation = GuideConfig::Orientation::kAim;
    l.point = Vector3d(1.0, 0.2, 0.9);
    cfg.guides.push_back(l);
    if (variant == 2) {
      cfg.tasks.push_back(testing::HeldPelvisTask());
      cfg.stepping.enabled = true;
      cfg.stepping.pelvis_follow_mps = 0.4;
      cfg.balance.criterion = BalanceConfig::Criterion::kCapturePoint;
    }
    auto lean = Controller::Create(rig.model, cfg);
    auto dense = Controller::Create(rig.model, cfg);
    dense->UseDenseReference(true);
    CommandOut out_lean = lean->MakeCommand(), out_dense = lean->MakeCommand();
    RobotState s = rig.state;
    if (variant == 2) {
      // Knees bent: with straight legs, feet held, the held pelvis's vertical row is exactly
      // singular (a_kk at rounding level, pivot set to the damping floor), and both paths
      // then return their rounding noise amplified by 1 / sqrt(floor) (1e-7 apart).
      for (int j = 0; j < rig.model.nj(); ++j)
        if (rig.model.joint_names()[j].find("knee") != std::string::npos)
          s.q[7 + j] = lo[j] + 0.25 * (rig.model.upper_limits()[j] - lo[j]);
    }
    TargetSet t = rig.targets;
    manikin::Data d(rig.model);
    manikin::ComputeAll(rig.model, d, s.q, s.v);
    for (auto [tr, r] : {std::pair{TargetRole::kLeftFoot, manikin::Role::kLeftFoot},
                         std::pair{TargetRole::kRightFoot, manikin::Role::kRightFoot}}) {
      t[tr].valid = true;
      t[tr].X_world = d.X_world_link[rig.model.RoleLink(r)];
    }
    double worst = 0.0, worst_delta = 0.0;
    int active = 0, limit_rows = 0, lifted = 0;
    for (int k = 0; k < 300; ++k) {
      // A moving, changing state: the CoM moving forward (the braking rows act), joints
      // swinging, the first joints resting on their lower limits (joint-limit rows).
      s.v.setZero();
      s.v.head<3>() = Vector3d(0.4 + 0.2 * std::sin(0.05 * k), 0.1, 0.0);
      for (int j = 0; j < rig.model.nj(); ++j) s.v[6 + j] = 0.3 * std::cos(0.02 * k + j);
      for (int j = 0; j < 3; ++j) s.q[7 + j] = lo[j] + 0.001 * (k % 3);
      t[TargetRole::kHead].X_world.translation().x() = d.X_world_link[rig.model.RoleLink(manikin::Role::kHead)]
                                                           .translation().x() + 0.3 * std::sin(0.01 * k);
      if (variant == 2) {
        t.contacts.valid = true;
        t.contacts.in_contact = {k < 50 || k > 250, true};  // the actor lifts the left foot
      }
      const StepStatus st_lean = lean->Step(s, t, &out_lean);
      const StepStatus st_dense = dense->Step(s, t, &out_dense);
      ASSERT_EQ(st_lean, st_dense) << "variant " << variant << " step " << k;
      ASSERT_EQ(out_lean.diag.lcp_size, out_dense.diag.lcp_size) << "variant " << variant << " step " << k;
      ASSERT_EQ(out_lean.diag.lcp_active, out_dense.diag.lcp_active) << "variant " << variant << " step " << k;
      ASSERT_EQ(out_lean.diag.feet[0].phase, out_dense.diag.feet[0].phase) << "variant " << variant << " step " << k;
      const double scale = 1.0 + out_dense.tau.cwiseAbs().maxCoeff();
      worst = std::max(worst, (out_lean.tau - out_dense.tau).cwiseAbs().maxCoeff() / scale);
      worst_delta = std::max(worst_delta, std::abs(out_lean.diag.delta_next - out_dense.diag.delta_next));
      active += out_dense.diag.lcp_active ? 1 : 0;
      limit_rows += out_dense.diag.lcp_limit_rows;
      lifted += out_dense.diag.feet[0].phase != FootPhase::kSupport ? 1 : 0;
    }
    std::printf("variant %d: |tau_lean - tau_dense| / (1 + |tau|) <= %.2e, |delta_next| diff %.2e; LCP active in %d "
                "of 300 steps, %d joint-limit rows, left foot out of support %d steps\n",
                variant, worst, worst_delta, active, limit_rows, lifted);
    EXPECT_LT(worst, 1e-10) << "variant " << variant;
    EXPECT_LT(worst_delta, 1e-9) << "variant " << variant;
    EXPECT_GT(active, 0) << "variant " << variant;  // the LCP's rows were exercised
    EXPECT_GT(limit_rows, 0) << "variant " << variant;
    if (variant == 2) EXPECT_GT(lifted, 0);  // the support phases ran
  }
}

// ---- stepping: the followed pelvis reference (issue 13) -----------------------------------
// A standing 1.20 m manikin held still (the same state every step: the controller alone),
// stepping on, a held pelvis task, the actor's left foot up: the left foot unloads and the
// followed reference goes to the right sole's centre.
struct FollowRig {
  manikin::Model model = testing::MakeManikin(1.2, 30.0);
  manikin::Data data{model};
  RobotState s;
  TargetSet t;
  explicit FollowRig() {
    s.q = model.NeutralConfiguration();
    s.v = VectorXd::Zero(model.nv());
    manikin::ComputeAll(model, data, s.q, s.v);
    testing::FeetOnFloor(model, data, &s);
    for (auto [tr, r] : {std::pair{TargetRole::kLeftFoot, manikin::Role::kLeftFoot},
                         std::pair{TargetRole::kRightFoot, manikin::Role::kRightFoot}}) {
      t[tr].valid = true;
      t[tr].X_world = data.X_world_link[model.RoleLink(r)];
    }
    t.contacts.valid = true;
    t.contacts.in_contact = {false, true};  // the actor lifts the left foot
  }
  ControllerConfig Config(double accel, bool follow_com) const {
    ControllerConfig c = ControllerConfig::Defaults();
    c.tasks.push_back(testing::HeldPelvisTask());
    c.stepping.enabled = true;
    c.stepping.pelvis_follow_mps = 0.4;
    c.stepping.pelvis_follow_accel_mps2 = accel;
    c.stepping.pelvis_follow_com = follow_com;
    c.stepping.unload_max_s = 5.0;  // the still body never gets over the right sole
    return c;
  }
  Eigen::Vector2d RightSoleCentre() const {
    const auto& sole = model.Foot(manikin::Role::kRightFoot);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (const auto& k : sole.corners_sole) c += data.X_world_link[sole.link] * (sole.X_link_sole * k);
    return (c / static_cast<double>(sole.corners_sole.size())).head<2>();
  }
};

int PelvisTask(const Controller& ctl) {
  for (int i = 0; i < ctl.num_tasks(); ++i)
    if (ctl.task_target(i) == TargetRole::kPelvis) return i;
  return -1;
}

TEST(Stepping, FollowedReferenceAcceleratesWithinItsLimitAndArrivesWithoutOvershoot) {
  FollowRig rig;
  const double a = 2.0, vmax = 0.4, h = 0.001;
  auto ctl = Controller::Create(rig.model, rig.Config(a, false));
  CommandOut out = ctl->MakeCommand();
  const Eigen::Vector2d goal = rig.RightSoleCentre();
  Eigen::Vector2d v_prev = Eigen::Vector2d::Zero();
  double d_prev = 1e9, vpeak = 0.0;
  for (int k = 0; k < 1000; ++k) {
    ctl->Step(rig.s, rig.t, &out);
    ASSERT_EQ(out.diag.feet[0].phase, FootPhase::kUnloading) << "step " << k;
    const Eigen::Vector2d v = out.diag.pelvis_follow_velocity_xy;
    const double d = (out.diag.pelvis_follow_ref_xy - goal).norm();
    // No velocity step; the arrival stops from under 3 a h (a few mm/s: 4.5 mm/s here).
    EXPECT_LE((v - v_prev).norm(), (d < 1e-12 && v.norm() == 0.0 ? 3.0 : 1.0) * a * h + 1e-12) << "step " << k;
    EXPECT_LE(v.norm(), vmax + 1e-12);
    EXPECT_LE(d, d_prev + 1e-12) << "step " << k;  // never moves away from the goal
    d_prev = d;
    v_prev = v;
    vpeak = std::max(vpeak, v.norm());
  }
  EXPECT_LT(d_prev, 1e-3);             // arrived (0.08 m away at the start, about 0.4 s)
  EXPECT_LT(v_prev.norm(), 0.07);      // and braked: sqrt(2 a 1 mm) = 0.063 m/s at most
  EXPECT_GT(vpeak, 0.3);               // at speed in between
  // Without the limit the first step's target velocity is the full follow speed.
  auto ramp = Controller::Create(rig.model, rig.Config(0.0, false));
  CommandOut o2 = ramp->MakeCommand();
  ramp->Step(rig.s, rig.t, &o2);
  EXPECT_NEAR(o2.diag.pelvis_follow_velocity_xy.norm(), vmax, 1e-9);
}

TEST(Stepping, FollowingTheComMovesThePelvisTargetWithTheComNotTheStartOffset) {
  // The right arm raised forward after the first steps moves the CoM, not the pelvis:
  // following the CoM, the pelvis task's horizontal error is reference - CoM now; following
  // the pelvis, reference - CoM at the start.
  for (bool follow_com : {true, false}) {
    FollowRig rig;
    auto ctl = Controller::Create(rig.model, rig.Config(2.0, follow_com));
    CommandOut out = ctl->MakeCommand();
    const int pt = PelvisTask(*ctl);
    ASSERT_GE(pt, 0);
    ctl->Step(rig.s, rig.t, &out);
    const Eigen::Vector2d com0 = out.diag.com_xy;
    int shoulder = -1;
    for (int j = 0; j < rig.model.nj(); ++j)
      if (rig.model.joint_names()[j] == "r_shoulder_flexion") shoulder = j;
    ASSERT_GE(shoulder, 0);
    rig.s.q[7 + shoulder] = std::clamp(1.5, rig.model.lower_limits()[shoulder], rig.model.upper_limits()[shoulder]);
    manikin::ComputeAll(rig.model, rig.data, rig.s.q, rig.s.v);
    testing::FeetOnFloor(rig.model, rig.data, &rig.s);
    for (int k = 0; k < 50; ++k) {
      ctl->Step(rig.s, rig.t, &out);
      const Eigen::Vector2d com = out.diag.com_xy;
      ASSERT_GT((com - com0).norm(), 0.005);  // the arm moved the CoM
      const Eigen::Vector2d ref = out.diag.pelvis_follow_ref_xy;
      const double want = follow_com ? (ref - com).norm() : (ref - com0).norm();
      // The pelvis target's z and the pelvis are where they were: the error is horizontal.
      EXPECT_NEAR(out.diag.tasks[pt].position_error_m, want, 1e-9) << (follow_com ? "com" : "pelvis");
    }
  }
}

// stepping.descend_always: a swing foot that has not touched by the end of its planned
// swing keeps going down at descend_mps (here it never touches: physics reports no contact),
// so its task's error grows by descend_mps per second; without it the target stays 1 cm
// below the stance sole and a foot held a few mm above the floor by its task hovers.
TEST(Stepping, SwingPastItsPlannedTimeKeepsDescendingUntilItTouches) {
  auto run = [](bool descend, double* e_early, double* e_late) {
    const manikin::Model model = testing::MakeManikin(1.2, 25.0);
    manikin::Data data(model);
    ControllerConfig cfg = ControllerConfig::Defaults();
    cfg.stepping.enabled = true;
    cfg.stepping.scale = 1.0;
    cfg.stepping.descend_always = descend;
    cfg.balance.criterion = BalanceConfig::Criterion::kCapturePoint;
    RobotState s;
    TargetSet t;
    testing::ReadyToStepOnTheLeft(model, data, &s, &t);
    int task = -1;
    for (int i = 0; i < static_cast<int>(cfg.tasks.size()); ++i)
      if (cfg.tasks[i].target == TargetRole::kRightFoot) task = i;
    ASSERT_GE(task, 0);
    auto ctl = Controller::Create(model, cfg);
    CommandOut out = ctl->MakeCommand();
    const double z0 = t[TargetRole::kRightFoot].X_world.translation().z();
    double swing_t = -1.0;
    for (int k = 0; k < 2000 && swing_t < cfg.stepping.swing_time_s + 0.3; ++k) {
      // The actor lifts the right foot once; the avatar's foot, once it swings, never
      // reaches the floor (no contact reported).
      t[TargetRole::kRightFoot].X_world.translation().z() = z0 + (k >= 10 && k < 300 ? 0.1 : 0.0);
      if (swing_t >= 0.0) s.feet[1].num_points = 0;
      ctl->Step(s, t, &out);
      if (out.diag.feet[1].phase == FootPhase::kSwing) swing_t = swing_t < 0.0 ? 0.0 : swing_t + cfg.step_s;
      const double late = swing_t - cfg.stepping.swing_time_s;
      if (std::abs(late - 0.05) < 0.5e-3) *e_early = out.diag.tasks[task].position_error_m;
      if (std::abs(late - 0.25) < 0.5e-3) *e_late = out.diag.tasks[task].position_error_m;
    }
    ASSERT_GE(swing_t, cfg.stepping.swing_time_s + 0.25) << "the foot never swung long enough";
    EXPECT_EQ(out.diag.feet[1].phase, FootPhase::kSwing);
  };
  double e0 = -1, e1 = -1, d0 = -1, d1 = -1;
  run(false, &e0, &e1);
  run(true, &d0, &d1);
  std::printf("swing error 0.05 / 0.25 s past the planned swing: hovering %.4f / %.4f m, descending %.4f / %.4f m\n",
              e0, e1, d0, d1);
  EXPECT_NEAR(e1, e0, 1e-6);  // the target holds still: the foot would hover
  const double descend = ControllerConfig::Defaults().stepping.descend_mps;
  EXPECT_NEAR(d1 - d0, 0.2 * descend, 0.005);  // 0.2 s at descend_mps, straight down
}

}  // namespace
}  // namespace vh::controller
