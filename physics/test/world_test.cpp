// World: the manikin stands, touches, is stopped by contacts and limits, and is
// deterministic. Oracles: analytic statics (reaction force = applied force + weight),
// geometry (penetration), momentum balance, the model's own limits.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <set>

#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/physics/posture_hold.h"
#include "vh/physics/world.h"
#include "vh/testing/alloc_counter.h"

// Built twice: vh_physics_world_test (revolute chains) and vh_physics_world_spherical_test
// (VH_SPHERICAL_JOINTS=1: every accuracy test with WorldConfig::spherical_joints on).
#ifndef VH_SPHERICAL_JOINTS
#define VH_SPHERICAL_JOINTS 0
#endif

namespace vh::physics {
namespace {

WorldConfig Config() {
  WorldConfig c;
  c.spherical_joints = VH_SPHERICAL_JOINTS != 0;
  return c;
}

const manikin::Model& Manikin41() {
  static const manikin::Model m = [] {
    manikin::AnthropometricSpec spec;
    spec.stature_m = 1.75;
    spec.mass_kg = 75.0;
    return manikin::Model::FromUrdfString(manikin::GenerateUrdf(spec),
                                          manikin::GenerateRoleMap(spec));
  }();
  return m;
}

// A small floating tree with CoM offsets, rotated joint frames and full (non-diagonal)
// inertias: the Bullet multibody must have the manikin model's dynamics.
manikin::Model SmallTree() {
  std::vector<manikin::Link> links(4);
  auto inertia = [](double a, double b, double c, double off) {
    Eigen::Matrix3d I;
    I << a, off, 0.5 * off, off, b, -off, 0.5 * off, -off, c;
    return I;
  };
  links[0].name = "base";
  links[0].joint_type = manikin::JointType::kFloating;
  links[0].mass = 3.0;
  links[0].com_link = {0.02, -0.01, 0.05};
  links[0].inertia_com = inertia(0.05, 0.04, 0.03, 0.004);
  const Eigen::Vector3d axes[3] = {Eigen::Vector3d(0, 1, 0), Eigen::Vector3d(1, 0, 0),
                                   Eigen::Vector3d(0.6, 0, 0.8)};
  for (int i = 1; i < 4; ++i) {
    manikin::Link& l = links[static_cast<size_t>(i)];
    l.name = "l" + std::to_string(i);
    l.joint_name = "j" + std::to_string(i);
    l.parent = i == 3 ? 1 : i - 1;
    l.joint_type = manikin::JointType::kRevolute;
    l.X_parent_joint.translation() = Eigen::Vector3d(0.1 * i, 0.05, -0.2);
    l.X_parent_joint.linear() =
        Eigen::AngleAxisd(0.3 * i, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
    l.axis = axes[i - 1];
    l.lower = -3;
    l.upper = 3;
    l.effort_limit = 100;
    l.velocity_limit = 10;
    l.mass = 1.0 + 0.5 * i;
    l.com_link = {0.01 * i, -0.02, -0.1};
    l.inertia_com = inertia(0.02 * i, 0.015 * i, 0.01 * i, 0.002);
  }
  return manikin::Model::FromLinks("tree", links);
}

TEST(World, MultibodyHasTheModelsDynamics) {
  const manikin::Model m = SmallTree();
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg = Config();
  cfg.step_s = 1e-6;  // one explicit step ~ the acceleration at (q, v)
  cfg.use_joint_limits = false;
  auto world = World::Create(m, scene, cfg);
  Eigen::VectorXd q = m.NeutralConfiguration();
  q.segment<4>(3) = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, -1, 2).normalized()))
                        .coeffs();  // (x, y, z, w)
  q.tail(3) << 0.3, -0.5, 0.8;
  Eigen::VectorXd v(m.nv());
  v << 0.1, -0.2, 0.3, 0.5, -0.4, 0.2, 1.0, -0.7, 0.4;
  Eigen::VectorXd tau(3);
  tau << 2.0, -1.0, 0.5;
  world->Reset(q, v);
  // The state reads back what Reset set.
  EXPECT_LT((world->state().q - q).norm(), 1e-12);
  EXPECT_LT((world->state().v - v).norm(), 1e-12);
  ASSERT_EQ(world->Step(tau), StepStatus::kOk);
  const Eigen::VectorXd vdot_bullet = (world->state().v - v) / cfg.step_s;

  manikin::Data d(m);
  manikin::ComputeAll(m, d, q, v);
  Eigen::VectorXd rhs = -d.bias;
  rhs.tail(3) += tau;
  const Eigen::VectorXd vdot_model = d.M.ldlt().solve(rhs);
  EXPECT_LT((vdot_bullet - vdot_model).norm(), 1e-4 * (1.0 + vdot_model.norm()))
      << "bullet " << vdot_bullet.transpose() << "\nmodel  " << vdot_model.transpose();
  // Whole-body CoM agrees with the model's.
  manikin::ForwardKinematics(m, d, world->state().q);
  manikin::ComputeCom(m, d);
  EXPECT_LT((world->state().com - d.com).norm(), 1e-9);
  // Link poses agree with the model's forward kinematics.
  for (int i = 0; i < m.num_links(); ++i)
    EXPECT_LT((world->LinkPose(i).matrix() - d.X_world_link[i].matrix()).norm(), 1e-9) << i;
}

TEST(World, StandsUnderPostureHoldFor10s) {
  const manikin::Model& m = Manikin41();
  auto world = World::Create(m, Scene{}, Config());
  // The spherical build does build spherical links (hips, lumbar, thoracic, neck).
  EXPECT_EQ(world->spherical_links().size(), VH_SPHERICAL_JOINTS ? 5u : 0u);
  PostureHold hold(m, PostureHoldConfig{}.kp_per_effort, PostureHoldConfig{}.kd_per_effort, true, true);
  const Eigen::VectorXd q0 = m.NeutralConfiguration();
  hold.SetReference(q0.tail(m.nj()));
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(m.nj());
  const Eigen::Vector3d p0 = world->state().q.head<3>();
  double max_dz = 0, max_dxy = 0;
  for (int k = 0; k < 10000; ++k) {
    double l = 0.5, r = 0.5;
    if (k > 0) FootSupportShares(m, world->state(), &l, &r);
    hold.Compute(world->state().q, world->state().v, l, r, tau);
    ASSERT_EQ(world->Step(tau), StepStatus::kOk) << "step " << k;
    const Eigen::Vector3d p = world->state().q.head<3>();
    max_dz = std::max(max_dz, std::abs(p.z() - p0.z()));
    max_dxy = std::max(max_dxy, (p - p0).head<2>().norm());
  }
  EXPECT_LT(max_dz, 0.02);
  EXPECT_LT(max_dxy, 0.01);
}

// Standing under the posture hold with an optional external push; returns the world.
struct Standing {
  std::unique_ptr<World> world;
  std::unique_ptr<PostureHold> hold;
  Eigen::VectorXd tau;
  Standing(const manikin::Model& m, const Scene& scene, const Eigen::VectorXd& q,
           const WorldConfig& cfg = Config())
      : world(World::Create(m, scene, cfg)),
        hold(std::make_unique<PostureHold>(m, 4.0, 0.15, true, true)),
        tau(Eigen::VectorXd::Zero(m.nj())) {
    world->Reset(q, Eigen::VectorXd::Zero(m.nv()));
    hold->SetReference(q.tail(m.nj()));
  }
  StepStatus Step() {
    double l = 0.5, r = 0.5;
    if (world->state().step > 0) FootSupportShares(world->model(), world->state(), &l, &r);
    hold->Compute(world->state().q, world->state().v, l, r, tau);
    return world->Step(tau);
  }
};

// Lowest world z of a link's box collider at its current pose.
double LowestBoxZ(const World& w, int link) {
  const manikin::Collider& c = w.model().link(link).colliders.at(0);
  const Eigen::Isometry3d X = w.LinkPose(link) * c.X_link_shape;
  double z = 1e9;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(((i & 1) ? 0.5 : -0.5) * c.size.x(), ((i & 2) ? 0.5 : -0.5) * c.size.y(),
                                 ((i & 4) ? 0.5 : -0.5) * c.size.z());
    z = std::min(z, (X * corner).z());
  }
  return z;
}

Eigen::VectorXd ElbowBent(const manikin::Model& m) {
  Eigen::VectorXd q = m.NeutralConfiguration();
  q(7 + m.JointIndex("r_elbow_flexion")) = M_PI / 2;  // forearm forward, horizontal
  return q;
}

TEST(World, HandPressedOnATableDoesNotPenetrateAndTheTableTakesTheForce) {
  const manikin::Model& m = Manikin41();
  const int hand = m.RoleLink(manikin::Role::kRightHand);
  ASSERT_GE(hand, 0);
  const Eigen::VectorXd q = ElbowBent(m);
  // Where the hand is: a table top 1 mm below it, reaching down to the floor.
  double z_low, x_hand, y_hand;
  {
    auto probe = World::Create(m, Scene{}, Config());
    probe->Reset(q, Eigen::VectorXd::Zero(m.nv()));
    z_low = LowestBoxZ(*probe, hand);
    const Eigen::Vector3d c = probe->LinkPose(hand) * m.link(hand).colliders[0].X_link_shape.translation();
    x_hand = c.x();
    y_hand = c.y();
  }
  ASSERT_GT(x_hand, 0.15);  // in front of the body
  const double top = z_low - 0.001;
  Scene scene = ParseScene("bodies:\n  - {name: table, shape: box, size: [0.2, 0.2, " +
                           std::to_string(top) + "], pose: {xyz: [" + std::to_string(x_hand) +
                           ", " + std::to_string(y_hand) + ", " + std::to_string(top / 2) + "]}}\n");
  Standing st(m, scene, q);
  const int table = st.world->ObjectIndex("table"), floor = st.world->ObjectIndex("floor");
  const int table_id = kObjectIdBase + table;
  const double F = 400.0;  // [N] pressing down: more than half the body weight
  const int n = 1500;
  double max_pen = 0, fz_table = 0, fz_floor = 0;
  int samples = 0, hand_contacts = 0;
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector3d c = st.world->LinkPose(hand) * m.link(hand).colliders[0].X_link_shape.translation();
    // A press, not a blow: the force rises over 0.1 s.
    st.world->SetExternalForce(hand, Eigen::Vector3d(0, 0, -F * std::min(1.0, k / 100.0)), c);
    ASSERT_EQ(st.Step(), StepStatus::kOk);
    const SimState& s = st.world->state();
    for (int i = 0; i < s.num_contacts; ++i) {
      const Contact& ct = s.contacts[i];
      if ((ct.body_a == hand && ct.body_b == table_id) || (ct.body_b == hand && ct.body_a == table_id)) {
        max_pen = std::max(max_pen, ct.penetration_m);
        ++hand_contacts;
      }
    }
    if (k >= n - 500) {
      fz_table += s.objects[table].contact_force_N.z();
      fz_floor += s.objects[floor].contact_force_N.z();
      ++samples;
    }
  }
  fz_table /= samples;
  fz_floor /= samples;
  EXPECT_GT(hand_contacts, 0);
  EXPECT_LE(max_pen, 0.001);
  // The hand stays above the table top (geometry, independent of the contact report).
  EXPECT_GT(LowestBoxZ(*st.world, hand), top - 0.001);
  // Statics: the floor and the table carry the weight plus the push; the table most of it.
  const double weight = m.total_mass() * 9.81;
  EXPECT_NEAR(-(fz_table + fz_floor), weight + F, 0.02 * (weight + F));
  EXPECT_LT(fz_table, -0.9 * F);
}

TEST(World, AnArmDrivenIntoTheBodyIsStoppedByContact) {
  const manikin::Model& m = Manikin41();
  // Adduction of the hanging right arm: towards the midline, into the trunk. Which sign
  // of the abduction joint is medial comes from the model's kinematics.
  const int ja = m.JointIndex("r_shoulder_abduction");
  const int elbow_link = m.LinkIndex("r_forearm");
  ASSERT_GE(ja, 0);
  ASSERT_GE(elbow_link, 0);
  const Eigen::VectorXd q = m.NeutralConfiguration();
  manikin::Data d(m);
  auto elbow_y = [&](double a) {
    Eigen::VectorXd qa = q;
    qa(7 + ja) = a;
    manikin::ForwardKinematics(m, d, qa);
    return std::abs(d.X_world_link[elbow_link].translation().y());
  };
  const double sign = elbow_y(0.2) < elbow_y(-0.2) ? 1.0 : -1.0;
  const double limit = sign > 0 ? m.upper_limits()(ja) : m.lower_limits()(ja);
  auto run = [&](bool self_collision, double* angle, double* max_pen, int* arm_trunk) {
    Scene scene;
    scene.floor.enabled = false;
    WorldConfig cfg = Config();
    cfg.gravity_z = 0;
    cfg.self_collision = self_collision;
    auto w = World::Create(m, scene, cfg);
    // The other joints hold the neutral posture (so the arm cannot slide around the
    // trunk); the shoulder adducts at its full effort limit.
    PostureHold pd(m, 4.0, 0.15, false, false);
    pd.SetReference(q.tail(m.nj()));
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(m.nj());
    *max_pen = 0;
    *arm_trunk = 0;
    const std::set<int> arm = {m.LinkIndex("r_upper_arm"), m.LinkIndex("r_forearm"), m.LinkIndex("r_hand")};
    // Any other segment of the body (trunk, thigh, other arm) counts.
    auto body = [&](int id) { return id >= 0 && id < m.num_links() && !arm.count(id); };
    for (int k = 0; k < 800; ++k) {
      pd.Compute(w->state().q, w->state().v, 0, 0, tau);
      tau(ja) = sign * m.effort_limits()(ja);
      EXPECT_EQ(w->Step(tau), StepStatus::kOk);
      const SimState& s = w->state();
      for (int i = 0; i < s.num_contacts; ++i) {
        const Contact& c = s.contacts[i];
        if ((arm.count(c.body_a) && body(c.body_b)) || (arm.count(c.body_b) && body(c.body_a))) {
          ++*arm_trunk;
          *max_pen = std::max(*max_pen, c.penetration_m);
        }
      }
    }
    *angle = w->state().q(7 + ja);
  };
  double free_angle, free_pen, stopped_angle, pen;
  int free_contacts, contacts;
  run(false, &free_angle, &free_pen, &free_contacts);
  run(true, &stopped_angle, &pen, &contacts);
  // Without self-collision the arm swings through the body to its joint limit.
  EXPECT_NEAR(free_angle, limit, 0.02);
  EXPECT_EQ(free_contacts, 0);
  // With it, the arm stops on the body, well before the limit, barely penetrating.
  EXPECT_GT(contacts, 0);
  EXPECT_GT(sign * (limit - stopped_angle), 0.1);
  EXPECT_LT(pen, 0.005);
}

TEST(World, JointLimitsHoldUnderFullEffortTorques) {
  const manikin::Model& m = Manikin41();
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg = Config();
  cfg.gravity_z = 0;
  cfg.self_collision = false;  // so every joint can reach its limit
  auto w = World::Create(m, scene, cfg);
  PostureHold pd(m, 4.0, 0.15, false, false);
  pd.SetReference(m.NeutralConfiguration().tail(m.nj()));
  Eigen::VectorXd tau(m.nj());
  // Each joint in turn, both ways: driven at 10x its effort limit (the world clamps it to
  // the limit) while the others hold the posture; it slams into its limit and is pressed.
  int reached = 0;
  for (int j = 0; j < m.nj(); ++j) {
    for (double sign : {1.0, -1.0}) {
      w->Reset(m.NeutralConfiguration(), Eigen::VectorXd::Zero(m.nv()));
      const uint64_t clamped0 = w->counters().clamped_torques;
      const double limit = sign > 0 ? m.upper_limits()(j) : m.lower_limits()(j);
      double worst = 0;
      for (int k = 0; k < 400; ++k) {
        pd.Compute(w->state().q, w->state().v, 0, 0, tau);
        tau(j) = sign * 10.0 * m.effort_limits()(j);
        ASSERT_EQ(w->Step(tau), StepStatus::kOk);
        const double qj = w->state().q(7 + j);
        worst = std::max(worst, sign > 0 ? qj - limit : limit - qj);
      }
      EXPECT_LE(worst, 0.01) << m.joint_names()[j] << " sign " << sign;
      EXPECT_DOUBLE_EQ(w->state().tau_applied(j), sign * m.effort_limits()(j));
      EXPECT_GT(w->counters().clamped_torques, clamped0);
      reached += std::abs(w->state().q(7 + j) - limit) < 0.01;
    }
  }
  // The torques did drive the joints onto their limits (the test is not vacuous).
  EXPECT_GE(reached, 2 * m.nj() * 9 / 10);
}

// Highest world x (front) of a link's box collider at its current pose.
double FrontBoxX(const World& w, int link) {
  const manikin::Collider& c = w.model().link(link).colliders.at(0);
  const Eigen::Isometry3d X = w.LinkPose(link) * c.X_link_shape;
  double x = -1e9;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3d corner(((i & 1) ? 0.5 : -0.5) * c.size.x(), ((i & 2) ? 0.5 : -0.5) * c.size.y(),
                                 ((i & 4) ? 0.5 : -0.5) * c.size.z());
    x = std::max(x, (X * corner).x());
  }
  return x;
}

TEST(World, PushingABoxMovesItWithBalancedMomentum) {
  const manikin::Model& m = Manikin41();
  const int hand = m.RoleLink(manikin::Role::kRightHand);
  const Eigen::VectorXd q = ElbowBent(m);  // the hand forward, clear of the legs
  auto probe = World::Create(m, Scene{}, Config());
  probe->Reset(q, Eigen::VectorXd::Zero(m.nv()));
  const manikin::Collider& hc = m.link(hand).colliders[0];
  const Eigen::Vector3d c = probe->LinkPose(hand) * hc.X_link_shape.translation();
  const double front = FrontBoxX(*probe, hand), low = LowestBoxZ(*probe, hand);
  // A box on a static table top in front of the hand, pushed low (at a quarter of its
  // height) so that it slides rather than tips.
  const double mass = 3.0, half_x = 0.15, top = low - 0.003;
  const std::string y = std::to_string(c.y());
  Scene scene = ParseScene(
      "bodies:\n  - {name: top, shape: box, size: [0.8, 0.3, 0.04], pose: {xyz: [" +
      std::to_string(front + 0.002 + 0.4) + ", " + y + ", " + std::to_string(top - 0.02) +
      "]}, friction: 0.5}\n  - {name: box, mass: " + std::to_string(mass) +
      ", friction: 0.2, shape: box, size: [0.3, 0.1, 0.18], pose: {xyz: [" +
      std::to_string(front + half_x + 0.003) + ", " + y + ", " + std::to_string(top + 0.09) + "]}}\n");
  Standing st(m, scene, q);
  const int box = st.world->ObjectIndex("box");
  const Eigen::Vector3d x0 = st.world->state().objects[box].X_world_object.translation();
  const double dt = st.world->config().step_s;
  Eigen::Vector3d impulse = Eigen::Vector3d::Zero();
  const Eigen::Vector3d p0 = mass * st.world->state().objects[box].linear_velocity;
  bool touched = false;
  for (int k = 0; k < 600; ++k) {
    const Eigen::Vector3d hc_w = st.world->LinkPose(hand) * hc.X_link_shape.translation();
    if (k < 400) st.world->SetExternalForce(hand, Eigen::Vector3d(40, 0, 0), hc_w);
    else st.world->ClearExternalForces();
    ASSERT_EQ(st.Step(), StepStatus::kOk);
    const SimState& s = st.world->state();
    impulse += (s.objects[box].contact_force_N + Eigen::Vector3d(0, 0, -mass * 9.81)) * dt;
    for (int i = 0; i < s.num_contacts; ++i)
      touched |= (s.contacts[i].body_a == hand || s.contacts[i].body_b == hand) &&
                 (s.contacts[i].body_a == kObjectIdBase + box || s.contacts[i].body_b == kObjectIdBase + box);
  }
  const ObjectState& b = st.world->state().objects[box];
  EXPECT_TRUE(touched);
  EXPECT_GT(b.X_world_object.translation().x() - x0.x(), 0.01);        // it moved forward
  EXPECT_NEAR(b.X_world_object.translation().z(), x0.z(), 0.005);      // sliding, not lifted
  // Momentum: the box's momentum change equals the impulse of the contact forces reported
  // on it (hand and table) plus gravity.
  const Eigen::Vector3d dp = mass * b.linear_velocity - p0;
  EXPECT_NEAR(dp.x(), impulse.x(), 0.05 * std::max(0.1, std::abs(impulse.x())) + 0.01);
  EXPECT_NEAR(dp.z(), impulse.z(), 0.05);
  // Plausible: no more momentum than the push could give, and friction slowed it down.
  EXPECT_LT(dp.x(), 40.0 * 0.4);
}

TEST(World, SameTorquesGiveBitIdenticalStates) {
  const manikin::Model& m = Manikin41();
  Scene scene = LoadScene(std::string(VH_SOURCE_DIR) + "/physics/scenes/push_objects.yaml");
  auto run = [&](World& w) {
    Eigen::VectorXd tau = Eigen::VectorXd::Zero(m.nj());
    for (int k = 0; k < 500; ++k) {
      for (int j = 0; j < m.nj(); ++j) tau(j) = 0.3 * m.effort_limits()(j) * std::sin(0.01 * k + j);
      w.Step(tau);
    }
    return std::make_pair(w.state().q, w.state().v);
  };
  auto w1 = World::Create(m, scene, Config());
  auto w2 = World::Create(m, scene, Config());
  const auto a = run(*w1);
  const auto b = run(*w2);
  ASSERT_EQ(a.first.size(), b.first.size());
  EXPECT_EQ(std::memcmp(a.first.data(), b.first.data(), sizeof(double) * a.first.size()), 0);
  EXPECT_EQ(std::memcmp(a.second.data(), b.second.data(), sizeof(double) * a.second.size()), 0);
  // Reset brings a used world back to a fresh one's trajectory.
  w1->Reset(m.NeutralConfiguration(), Eigen::VectorXd::Zero(m.nv()));
  const auto c = run(*w1);
  EXPECT_EQ(std::memcmp(a.first.data(), c.first.data(), sizeof(double) * a.first.size()), 0);
  EXPECT_GT((a.first - m.NeutralConfiguration()).norm(), 1e-3);  // it did move
}

TEST(World, StepAllocatesNothing) {
  const manikin::Model& m = Manikin41();
  Scene scene = LoadScene(std::string(VH_SOURCE_DIR) + "/physics/scenes/table_lean.yaml");
  Standing st(m, scene, m.NeutralConfiguration());
  for (int k = 0; k < 300; ++k) st.Step();  // contacts established, caches sized
  testing::AllocationScope scope;
  for (int k = 0; k < 300; ++k) st.Step();
  EXPECT_EQ(scope.Count(), 0u);
  EXPECT_GT(st.world->state().num_contacts, 0);
}

TEST(World, RejectsNonFiniteTorquesAndBadToolLinks) {
  const manikin::Model& m = Manikin41();
  auto w = World::Create(m, Scene{}, Config());
  Eigen::VectorXd tau = Eigen::VectorXd::Zero(m.nj());
  tau(3) = std::numeric_limits<double>::infinity();
  EXPECT_EQ(w->Step(tau), StepStatus::kRejectedTorque);
  EXPECT_EQ(w->Step(Eigen::VectorXd::Zero(m.nj() - 1)), StepStatus::kRejectedTorque);
  EXPECT_EQ(w->counters().rejected_torques, 2u);
  EXPECT_TRUE(w->state().tau_applied.isZero());
  const Scene bad = ParseScene("tools:\n  - name: drill\n    link: r_hnd\n    shape: box\n    size: [0.1, 0.1, 0.1]\n",
                               "bad.yaml");
  try {
    World::Create(m, bad, Config());
    ADD_FAILURE() << "no error for an unknown tool link";
  } catch (const SceneError& e) {
    EXPECT_EQ(e.line(), 2);
    EXPECT_NE(std::string(e.what()).find("r_hnd"), std::string::npos) << e.what();
  }
}

TEST(World, ToolsMoveWithTheHand) {
  const manikin::Model& m = Manikin41();
  Scene scene = LoadScene(std::string(VH_SOURCE_DIR) + "/physics/scenes/wall_drill.yaml");
  scene.bodies.clear();  // no wall: free arm motion
  Standing st(m, scene, m.NeutralConfiguration());
  const int drill = st.world->ObjectIndex("drill"), lamp = st.world->ObjectIndex("hand_lamp");
  ASSERT_GE(drill, 0);
  ASSERT_GE(lamp, 0);
  const int hand = m.RoleLink(manikin::Role::kRightHand), lhand = m.RoleLink(manikin::Role::kLeftHand);
  const Eigen::Isometry3d X_hand_drill = scene.tools[0].X_link_tool;
  double max_err = 0, max_lamp_angle = 0;
  for (int k = 0; k < 500; ++k) {
    ASSERT_EQ(st.Step(), StepStatus::kOk);
    const Eigen::Isometry3d expect = st.world->LinkPose(hand) * X_hand_drill;
    const Eigen::Isometry3d got = st.world->state().objects[drill].X_world_object;
    max_err = std::max(max_err, (expect.matrix() - got.matrix()).norm());
    // The lamp hangs on its limited joint: its tilt relative to the hand stays in range.
    const Eigen::Isometry3d rel = (st.world->LinkPose(lhand) * scene.tools[1].X_link_tool).inverse() *
                                  st.world->state().objects[lamp].X_world_object;
    max_lamp_angle = std::max(max_lamp_angle, Eigen::AngleAxisd(rel.linear()).angle());
  }
  EXPECT_LT(max_err, 1e-3);
  EXPECT_LT(max_lamp_angle, 0.6 + 0.01);
  EXPECT_TRUE(st.world->state().objects[drill].tool);
  // The tools' weight loads the hands: the manikin still stands.
  EXPECT_NEAR(st.world->state().q(2), m.NeutralConfiguration()(2), 0.02);
}

}  // namespace
}  // namespace vh::physics
