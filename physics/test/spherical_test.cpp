// Spherical links (WorldConfig::spherical_joints). Oracles: the chain's rotation as the
// product of three axis rotations (angles round trip), finite differences of that rotation
// (E), the power balance (torque map), the manikin's forward kinematics and its dynamics
// M^-1 (tau - bias) (Bullet's spherical conventions), and the same world built with three
// revolutes (trajectories).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "spherical_chain.h"
#include "vh/manikin/anthropometry.h"
#include "vh/manikin/dynamics.h"
#include "vh/physics/posture_hold.h"
#include "vh/physics/world.h"

namespace vh::physics {
namespace {

using Eigen::Matrix3d;
using Eigen::Vector3d;
using spherical::ChainAxes;

// The generator's axis orders (left/midline: y, -x, z; right side mirrored: -y, x, -z as
// in the hips and shoulders), a general orthonormal triad and its left-handed mirror.
std::vector<ChainAxes> AxisSets() {
  std::vector<ChainAxes> out;
  auto add = [&](const Vector3d& a, const Vector3d& b, const Vector3d& c) {
    ChainAxes ax;
    EXPECT_TRUE(spherical::MakeChainAxes(a, b, c, &ax));
    out.push_back(ax);
  };
  add(Vector3d::UnitY(), -Vector3d::UnitX(), Vector3d::UnitZ());
  add(-Vector3d::UnitY(), Vector3d::UnitX(), -Vector3d::UnitZ());
  add(Vector3d::UnitY(), Vector3d::UnitX(), Vector3d::UnitZ());
  const Matrix3d Q = Eigen::AngleAxisd(0.7, Vector3d(1, -2, 0.5).normalized()).toRotationMatrix();
  add(Q.col(0), Q.col(1), Q.col(2));
  add(Q.col(1), Q.col(0), Q.col(2));  // left-handed
  return out;
}

Vector3d RandomAngles(std::mt19937& rng) {
  std::uniform_real_distribution<double> outer(-spherical::kMaxOuterAngle,
                                               spherical::kMaxOuterAngle);
  std::uniform_real_distribution<double> middle(-spherical::kMaxMiddleAngle,
                                                spherical::kMaxMiddleAngle);
  return {outer(rng), middle(rng), outer(rng)};
}

Vector3d Vee(const Matrix3d& S) {
  return {S(2, 1) - S(1, 2), S(0, 2) - S(2, 0), S(1, 0) - S(0, 1)};
}

TEST(SphericalChain, AxesMustBeOrthonormal) {
  ChainAxes ax;
  EXPECT_FALSE(
      spherical::MakeChainAxes(Vector3d::UnitY(), Vector3d::UnitY(), Vector3d::UnitZ(), &ax));
  EXPECT_FALSE(
      spherical::MakeChainAxes(Vector3d(0, 2, 0), Vector3d::UnitX(), Vector3d::UnitZ(), &ax));
  EXPECT_TRUE(
      spherical::MakeChainAxes(-Vector3d::UnitY(), Vector3d::UnitX(), -Vector3d::UnitZ(), &ax));
  EXPECT_DOUBLE_EQ(ax.lambda, -1.0);  // (-y, x, -z) is left-handed
}

TEST(SphericalChain, RotationIsTheThreeRevolutesAndAnglesRoundTrip) {
  std::mt19937 rng(7);
  for (const ChainAxes& ax : AxisSets()) {
    for (int k = 0; k < 200; ++k) {
      const Vector3d q = RandomAngles(rng);
      // Independent of ChainRotation's code: the composition of the three link frames.
      Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
      for (int i = 0; i < 3; ++i) X = X * Eigen::AngleAxisd(q(i), ax.B.col(i));
      const Matrix3d R = spherical::ChainRotation(ax, q);
      EXPECT_LT((R - X.linear()).norm(), 1e-14);
      EXPECT_LT((spherical::ChainAngles(ax, R) - q).norm(), 1e-12) << q.transpose();
    }
  }
}

TEST(SphericalChain, RateMatrixIsTheFiniteDifferenceOfTheRotation) {
  std::mt19937 rng(11);
  std::normal_distribution<double> n(0, 1);
  const double h = 1e-6;
  for (const ChainAxes& ax : AxisSets()) {
    for (int k = 0; k < 50; ++k) {
      const Vector3d q = RandomAngles(rng), qd(n(rng), n(rng), n(rng));
      const Matrix3d R = spherical::ChainRotation(ax, q);
      const Matrix3d dR =
          (spherical::ChainRotation(ax, q + h * qd) - spherical::ChainRotation(ax, q - h * qd)) /
          (2 * h);
      // omega in C: [omega]x = R^T dR/dt.
      const Vector3d omega_fd = 0.5 * Vee(R.transpose() * dR);
      EXPECT_LT((spherical::RateMatrix(ax, q) * qd - omega_fd).norm(), 1e-8 * (1 + qd.norm()));
      EXPECT_LT((spherical::InverseRateMatrix(ax, q) * spherical::RateMatrix(ax, q) -
                 Matrix3d::Identity())
                    .norm(),
                1e-12);
      EXPECT_NEAR(std::abs(spherical::RateMatrix(ax, q).determinant()), std::cos(q(1)), 1e-12);
    }
  }
}

TEST(SphericalChain, TorqueMapDoesTheSamePower) {
  std::mt19937 rng(13);
  std::normal_distribution<double> n(0, 1);
  for (const ChainAxes& ax : AxisSets()) {
    for (int k = 0; k < 50; ++k) {
      const Vector3d q = RandomAngles(rng), qd(n(rng), n(rng), n(rng)),
                     tau_rev(n(rng), n(rng), n(rng));
      const Matrix3d Einv = spherical::InverseRateMatrix(ax, q);
      const Vector3d tau_s = Einv.transpose() * tau_rev;
      const Vector3d omega = spherical::RateMatrix(ax, q) * qd;
      EXPECT_NEAR(tau_s.dot(omega), tau_rev.dot(qd), 1e-12 * (1 + tau_rev.norm() * qd.norm()));
    }
  }
}

TEST(SphericalChain, NearTheSingularityTheInverseStaysBounded) {
  const ChainAxes ax = AxisSets()[0];
  for (double q2 : {M_PI / 2, M_PI / 2 - 1e-9, -M_PI / 2, 1.6}) {
    const Matrix3d Einv = spherical::InverseRateMatrix(ax, Vector3d(0.3, q2, -0.2));
    EXPECT_TRUE(Einv.allFinite());
    EXPECT_LT(Einv.norm(), 3.0 / std::sin(0.5 * M_PI - spherical::kMaxInvertAngle));
  }
}

TEST(SphericalChain, BulletJointStateRoundTrips) {
  std::mt19937 rng(17);
  std::normal_distribution<double> n(0, 1);
  for (const ChainAxes& ax : AxisSets()) {
    spherical::ChainJoint j;
    j.axes = ax;
    j.R_C_b = Eigen::AngleAxisd(1.1, Vector3d(0.3, 1, -0.4).normalized()).toRotationMatrix();
    for (int k = 0; k < 50; ++k) {
      const Vector3d q = RandomAngles(rng), qd(n(rng), n(rng), n(rng));
      double quat[4], omega[3];
      j.ToJoint(q, qd, quat, omega);
      Vector3d q2, qd2;
      Matrix3d rows;
      j.FromJoint(quat, omega, &q2, &qd2, &rows);
      EXPECT_LT((q2 - q).norm(), 1e-12);
      EXPECT_LT((qd2 - qd).norm(), 1e-11 * (1 + qd.norm()));
      // The rotation Bullet gets is the chain's, seen in the Bullet frame.
      const Eigen::Quaterniond qb(quat[3], quat[0], quat[1], quat[2]);
      EXPECT_LT(
          (j.R_C_b * qb.toRotationMatrix() * j.R_C_b.transpose() - spherical::ChainRotation(ax, q))
              .norm(),
          1e-12);
    }
  }
}

// --- The worlds ---

manikin::Model Generated(manikin::Skeleton sk) {
  manikin::AnthropometricSpec spec;
  spec.skeleton = sk;
  return manikin::GenerateModel(spec);
}

// The same manikin with its chains' massless links at exactly zero mass and inertia, so
// the spherical world (which folds them into the segment) has exactly the model's dynamics.
manikin::Model WithoutDummyMass(const manikin::Model& m) {
  std::vector<manikin::Link> links = m.links();
  for (auto& l : links) {
    bool real = false;
    for (const auto& c : l.colliders) real |= !c.inert;
    if (!real && l.mass <= 1e-3 && l.joint_type == manikin::JointType::kRevolute) {
      l.mass = 0;
      l.inertia_com.setZero();
    }
  }
  return manikin::Model::FromLinks(m.name(), links);
}

WorldConfig Spherical(bool on) {
  WorldConfig c;
  c.spherical_joints = on;
  return c;
}

TEST(SphericalWorld, ChainsAreTheHipsSpineAndNeckNotTheShoulders) {
  Scene scene;
  const manikin::Model m41 = Generated(manikin::Skeleton::kStandard);
  auto w = World::Create(m41, scene, Spherical(true));
  const std::vector<std::string> want = {"abdomen", "torso", "head", "l_thigh", "r_thigh"};
  std::vector<std::string> got = w->spherical_links();
  std::sort(got.begin(), got.end());
  std::vector<std::string> sorted = want;
  std::sort(sorted.begin(), sorted.end());
  EXPECT_EQ(got, sorted);
  // Every converted chain's middle angle is limited to <= 70 deg: E stays invertible
  // (|det E| = cos q2 >= 0.34, 0.01 rad of limit overshoot changes nothing).
  for (const std::string& name : got) {
    const int c = m41.LinkIndex(name);
    const manikin::Link& b = m41.link(m41.link(c).parent);
    EXPECT_LE(std::max(-b.lower, b.upper), spherical::kMaxMiddleAngle) << name;
  }
  // The shoulders' abduction (middle angle) reaches 180 deg: through the singularity.
  const manikin::Link& abd = m41.link(m41.link(m41.LinkIndex("r_upper_arm")).parent);
  EXPECT_GT(abd.upper, M_PI / 2);
  EXPECT_TRUE(World::Create(m41, scene, Spherical(false))->spherical_links().empty());
  // Without joint limits nothing keeps a chain off its singularity: no spherical links.
  WorldConfig nolimits = Spherical(true);
  nolimits.use_joint_limits = false;
  EXPECT_TRUE(World::Create(m41, scene, nolimits)->spherical_links().empty());
  EXPECT_EQ(World::Create(Generated(manikin::Skeleton::kExtended), scene, Spherical(true))
                ->spherical_links()
                .size(),
            14u);  // 9 spinal, 3 cervical, 2 hips
  EXPECT_TRUE(World::Create(Generated(manikin::Skeleton::kReduced), scene, Spherical(true))
                  ->spherical_links()
                  .empty());  // no 3-revolute chain at 20 DoF
}

TEST(SphericalWorld, SelfCollisionStillSkipsEachSegmentAndItsNearestAncestor) {
  // Hips and spine driven to deep flexion (thighs into the pelvis' box, abdomen into the
  // pelvis): the overlap filter must keep excluding each segment and its nearest ancestor
  // with a collider, now the spherical link's direct parent; other pairs still collide.
  const manikin::Model m = Generated(manikin::Skeleton::kStandard);
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg = Spherical(true);
  cfg.gravity_z = 0;
  auto w = World::Create(m, scene, cfg);
  ASSERT_EQ(w->spherical_links().size(), 5u);
  // Nearest ancestor with a real collider, per link.
  auto has_collider = [&](int l) {
    for (const auto& c : m.link(l).colliders)
      if (!c.inert) return true;
    return false;
  };
  auto ancestor = [&](int l) {
    int a = m.link(l).parent;
    while (a >= 0 && !has_collider(a)) a = m.link(a).parent;
    return a;
  };
  PostureHold pd(m, 4.0, 0.15, false, false);
  Eigen::VectorXd ref = m.NeutralConfiguration().tail(m.nj());
  for (const char* j : {"l_hip_flexion", "r_hip_flexion", "lumbar_flexion", "thoracic_flexion",
                        "neck_flexion", "l_elbow_flexion", "r_elbow_flexion"}) {
    const int i = m.JointIndex(j);
    ASSERT_GE(i, 0) << j;
    ref(i) = (std::abs(m.lower_limits()(i)) > m.upper_limits()(i) ? m.lower_limits()(i)
                                                                  : m.upper_limits()(i));
  }
  pd.SetReference(ref);
  Eigen::VectorXd tau(m.nj());
  int adjacent = 0, others = 0;
  for (int k = 0; k < 1500; ++k) {
    pd.Compute(w->state().q, w->state().v, 0, 0, tau);
    ASSERT_EQ(w->Step(tau), StepStatus::kOk);
    const SimState& s = w->state();
    for (int i = 0; i < s.num_contacts; ++i) {
      const int a = s.contacts[i].body_a, b = s.contacts[i].body_b;
      if (a < 0 || b < 0 || a >= m.num_links() || b >= m.num_links()) continue;
      if (ancestor(a) == b || ancestor(b) == a)
        ++adjacent;
      else
        ++others;
    }
  }
  EXPECT_EQ(adjacent, 0);
  EXPECT_GT(others, 0);  // the folded body does touch itself (e.g. thighs and trunk/arms)
}

// A state well inside the limits, moving, for the dynamics checks.
void MovingState(const manikin::Model& m, Eigen::VectorXd* q, Eigen::VectorXd* v) {
  *q = m.NeutralConfiguration();
  q->segment<4>(3) =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Vector3d(1, -1, 2).normalized())).coeffs();
  *v = Eigen::VectorXd::Zero(m.nv());
  v->head<6>() << 0.1, -0.2, 0.3, 0.4, -0.3, 0.2;
  for (int j = 0; j < m.nj(); ++j) {
    const double lo = m.lower_limits()(j), hi = m.upper_limits()(j);
    (*q)(7 + j) = lo + (0.35 + 0.3 * std::fmod(0.37 * j, 1.0)) * (hi - lo);
    (*v)(6 + j) = 0.8 * std::sin(1.3 * j + 0.4);
  }
}

TEST(SphericalWorld, BulletSphericalVelocityIsInTheChildFrame) {
  // Reset with chain rates; one tiny step without forces. If Bullet's dof velocity were
  // not C's angular velocity in C's (Bullet) frame, the joint would turn about another
  // axis and the angles after the step would not be q + dt qdot.
  const manikin::Model m = Generated(manikin::Skeleton::kStandard);
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg = Spherical(true);
  cfg.gravity_z = 0;
  cfg.self_collision = false;
  cfg.step_s = 1e-6;
  cfg.joint_damping_scale = 0;
  auto w = World::Create(m, scene, cfg);
  Eigen::VectorXd q, v;
  MovingState(m, &q, &v);
  w->Reset(q, v);
  EXPECT_LT((w->state().q - q).norm(), 1e-12);
  EXPECT_LT((w->state().v - v).norm(), 1e-12);
  ASSERT_EQ(w->Step(Eigen::VectorXd::Zero(m.nj())), StepStatus::kOk);
  const Eigen::VectorXd dq = w->state().q.tail(m.nj()) - q.tail(m.nj());
  const Eigen::VectorXd expect = cfg.step_s * v.tail(m.nj());
  // The second-order term is (dt |qdot|)^2 ~ 1e-12; a wrong frame gives ~dt |qdot| |q| ~ 1e-7.
  EXPECT_LT((dq - expect).cwiseAbs().maxCoeff(), 1e-10);
  // Bullet's own link poses (colliders) are the model's FK at the angles read back.
  manikin::Data d(m);
  manikin::ForwardKinematics(m, d, w->state().q);
  for (int i = 0; i < m.num_links(); ++i)
    EXPECT_LT((w->LinkPose(i).matrix() - d.X_world_link[i].matrix()).norm(), 1e-9)
        << m.link(i).name;
}

TEST(SphericalWorld, HasTheModelsDynamicsInTheModelsCoordinates) {
  // vdot from one tiny step = M^-1 (S^T tau - bias) of the manikin model (CRBA/RNEA), in the
  // model's coordinates: checks the torque map (Bullet's generalized force frame), the
  // angle/rate maps and the folded masses at once.
  const manikin::Model m = WithoutDummyMass(Generated(manikin::Skeleton::kStandard));
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg = Spherical(true);
  cfg.self_collision = false;
  cfg.step_s = 1e-6;
  cfg.joint_damping_scale = 0;
  auto w = World::Create(m, scene, cfg);
  ASSERT_EQ(w->spherical_links().size(), 5u);
  Eigen::VectorXd q, v;
  MovingState(m, &q, &v);
  Eigen::VectorXd tau(m.nj());
  for (int j = 0; j < m.nj(); ++j) tau(j) = 0.2 * m.effort_limits()(j) * std::cos(0.9 * j);
  w->Reset(q, v);
  ASSERT_EQ(w->Step(tau), StepStatus::kOk);
  const Eigen::VectorXd vdot = (w->state().v - v) / cfg.step_s;
  manikin::Data d(m);
  manikin::ComputeAll(m, d, q, v);
  Eigen::VectorXd rhs = -d.bias;
  rhs.tail(m.nj()) += tau;
  const Eigen::VectorXd vdot_model = d.M.ldlt().solve(rhs);
  EXPECT_LT((vdot - vdot_model).norm(), 1e-4 * (1.0 + vdot_model.norm()))
      << "bullet " << vdot.transpose() << "\nmodel  " << vdot_model.transpose();
}

// Largest joint-angle and joint-rate difference between the two worlds after `steps`
// steps from the same state with the same torques.
struct Difference {
  double q = 0, v = 0, base = 0;
};
Difference Compare(const manikin::Model& m, const Scene& scene, WorldConfig cfg, int steps,
                   bool hold) {
  cfg.spherical_joints = false;
  auto rev = World::Create(m, scene, cfg);
  cfg.spherical_joints = true;
  auto sph = World::Create(m, scene, cfg);
  EXPECT_FALSE(sph->spherical_links().empty());
  Eigen::VectorXd q, v;
  if (hold) {
    q = m.NeutralConfiguration();
    v = Eigen::VectorXd::Zero(m.nv());
  } else {
    MovingState(m, &q, &v);
  }
  rev->Reset(q, v);
  sph->Reset(q, v);
  PostureHold pd(m, 4.0, 0.15, true, true, cfg.step_s);
  pd.SetReference(m.NeutralConfiguration().tail(m.nj()));
  Eigen::VectorXd tau(m.nj());
  Difference out;
  for (int k = 0; k < steps; ++k) {
    if (hold) {
      pd.Compute(rev->state().q, rev->state().v, 0.5, 0.5, tau);  // same torques to both
    } else {
      const double t = k * cfg.step_s;
      for (int j = 0; j < m.nj(); ++j) tau(j) = 0.01 * m.effort_limits()(j) * std::sin(20 * t + j);
    }
    EXPECT_EQ(rev->Step(tau), StepStatus::kOk);
    EXPECT_EQ(sph->Step(tau), StepStatus::kOk);
    out.q = std::max(
        out.q, (rev->state().q.tail(m.nj()) - sph->state().q.tail(m.nj())).cwiseAbs().maxCoeff());
    out.v = std::max(
        out.v, (rev->state().v.tail(m.nj()) - sph->state().v.tail(m.nj())).cwiseAbs().maxCoeff());
    out.base = std::max(out.base, (rev->state().q.head<3>() - sph->state().q.head<3>()).norm());
  }
  return out;
}

TEST(SphericalWorld, AgreesWithTheRevoluteWorldFreeFloating) {
  // Same mechanism (massless links exactly massless), two discretisations: the revolute
  // world integrates each angle (q += dt qdot), the spherical one the joint's rotation
  // (R = R exp(dt omega)); both are first order, so over a fixed time they differ by O(dt).
  // 20 ms of free fall with torques and 0.8 rad/s joint rates, self-collision off: the
  // difference must shrink ~10x with each 10x smaller step (the two worlds converge to one
  // motion; a wrong map, frame or mass would leave a difference that does not shrink), and
  // at dt = 10 us the angles agree within 1e-6 rad (measured: 2.3e-5, 2.2e-6, ~2e-7 rad at
  // dt = 1 ms, 0.1 ms, 10 us).
  const manikin::Model m = WithoutDummyMass(Generated(manikin::Skeleton::kStandard));
  Scene scene;
  scene.floor.enabled = false;
  WorldConfig cfg;
  cfg.self_collision = false;
  Difference d[3];
  for (int i = 0; i < 3; ++i) {
    cfg.step_s = 1e-3 / std::pow(10.0, i);
    d[i] = Compare(m, scene, cfg, 20 * static_cast<int>(std::pow(10.0, i)), false);
    std::printf("dt %.0e s: |dq| %.3g rad, |dv| %.3g rad/s, |dbase| %.3g m\n", cfg.step_s, d[i].q,
                d[i].v, d[i].base);
  }
  EXPECT_LT(d[1].q, 0.2 * d[0].q);
  EXPECT_LT(d[2].q, 0.2 * d[1].q);
  EXPECT_LT(d[2].v, 0.2 * d[1].v);
  EXPECT_LT(d[2].q, 1e-6);
  EXPECT_LT(d[2].base, 1e-6);
  EXPECT_LT(d[0].q, 1e-4);  // and at the 1 kHz step, 20 ms: within 1e-4 rad
}

TEST(SphericalWorld, AgreesWithTheRevoluteWorldStandingOnTheFloor) {
  // Standing under the posture hold (contacts on both soles, self-collision on), the real
  // generated manikin (dummies of 1e-4 kg folded into the segment), 1 ms steps, 200 ms
  // (measured: 1.2e-8 rad, 5e-10 m; slow motion, so the O(dt) term is small here).
  const manikin::Model m = Generated(manikin::Skeleton::kStandard);
  const Difference d = Compare(m, Scene{}, WorldConfig{}, 200, true);
  std::printf("standing 200 ms: |dq| %.3g rad |dv| %.3g rad/s |dbase| %.3g m\n", d.q, d.v, d.base);
  EXPECT_LT(d.q, 1e-6);
  EXPECT_LT(d.base, 1e-6);
}

}  // namespace
}  // namespace vh::physics
