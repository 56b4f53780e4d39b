// Geometry and mathematics of the controller against independent oracles: analytic
// polygons/ellipses, finite differences (delta, J_delta, J_com, spring torques), dense
// matrix inverses (null-space projectors), and the guide's constrained directions.
#include <gtest/gtest.h>

#include <random>

#include "test_util.h"
#include "vh/controller/linalg.h"
#include "vh/controller/support.h"
#include "vh/controller/task_space.h"

namespace vh::controller {
namespace {

using Eigen::MatrixXd;
using Eigen::Vector2d;
using Eigen::Vector3d;
using Eigen::VectorXd;

TEST(Support, PolygonOfTwoFeetIsTheirConvexHull) {
  // Two 0.2 x 0.1 feet at y = +-0.1: hull = rectangle [-0.1, 0.1] x [-0.15, 0.15].
  std::vector<Vector2d> p;
  for (double y0 : {0.1, -0.1})
    for (double dx : {-0.1, 0.1})
      for (double dy : {-0.05, 0.05}) p.emplace_back(dx, y0 + dy);
  p.emplace_back(0.0, 0.0);  // interior point: ignored
  const SupportPolygon poly = ConvexSupportPolygon(p.data(), static_cast<int>(p.size()), 0.01);
  ASSERT_TRUE(poly.valid());
  EXPECT_EQ(poly.num_vertices, 4);
  EXPECT_NEAR(poly.area, 0.2 * 0.3, 1e-12);
  EXPECT_NEAR(poly.centroid.norm(), 0.0, 1e-12);
  // Margin = distance to the nearest edge minus the margin.
  EXPECT_NEAR(poly.Margin(Vector2d(0, 0)), 0.1 - 0.01, 1e-12);
  EXPECT_NEAR(poly.Margin(Vector2d(0.05, 0.14)), 0.01 - 0.01, 1e-12);
  EXPECT_NEAR(poly.Margin(Vector2d(0.2, 0)), -0.1 - 0.01, 1e-12);
  for (int i = 0; i < poly.num_vertices; ++i) EXPECT_NEAR(poly.normal[i].norm(), 1.0, 1e-12);
}

TEST(Support, DegeneratePointsGiveInvalidRegions) {
  std::vector<Vector2d> p = {{0, 0}, {1, 1}, {2, 2}};
  EXPECT_FALSE(ConvexSupportPolygon(p.data(), 3, 0.0).valid());
  EXPECT_FALSE(FitSupportEllipse(ConvexSupportPolygon(p.data(), 3, 0.0), 0.0).valid());
  EXPECT_FALSE(ConvexSupportPolygon(p.data(), 2, 0.0).valid());
}

TEST(Support, EllipseOfARectangleIsCentredAlignedAndInside) {
  std::vector<Vector2d> p = {{-0.1, -0.15}, {0.1, -0.15}, {0.1, 0.15}, {-0.1, 0.15}};
  const SupportPolygon poly = ConvexSupportPolygon(p.data(), 4, 0.0);
  const SupportEllipse e = FitSupportEllipse(poly, 0.005);
  ASSERT_TRUE(e.valid());
  EXPECT_NEAR(e.center.norm(), 0.0, 1e-12);
  // Inertia-equivalent semi-axes of a rectangle: 2 sqrt(L^2/12) = L / sqrt(3); scaled to fit.
  EXPECT_NEAR(std::abs(e.major_axis.y()), 1.0, 1e-9);
  EXPECT_NEAR(e.semi_major / e.d, 0.15 / 0.1, 1e-9);
  EXPECT_LE(e.d, 0.1 - 0.005 + 1e-12);
  // delta = d^2 at the centre, 0 on the ellipse (eq. 1), and the ellipse is inside the
  // polygon shrunk by the margin.
  EXPECT_NEAR(e.Delta(e.center), e.d * e.d, 1e-15);
  const Vector2d minor(-e.major_axis.y(), e.major_axis.x());
  for (int k = 0; k < 360; ++k) {
    const double t = k * M_PI / 180;
    const Vector2d y = e.center + e.semi_major * std::cos(t) * e.major_axis + e.d * std::sin(t) * minor;
    EXPECT_NEAR(e.Delta(y), 0.0, 1e-14);
    EXPECT_GE(poly.Margin(y), 0.005 - 1e-12);
  }
}

TEST(Support, EllipseGradientMatchesFiniteDifferences) {
  std::vector<Vector2d> p = {{-0.1, -0.12}, {0.14, -0.2}, {0.12, 0.18}, {-0.08, 0.1}, {0.0, 0.22}};
  const SupportEllipse e = FitSupportEllipse(ConvexSupportPolygon(p.data(), 5, 0.0), 0.0);
  ASSERT_TRUE(e.valid());
  const Vector2d y(0.03, -0.02);
  const double eps = 1e-6;
  for (int i = 0; i < 2; ++i) {
    Vector2d dy = Vector2d::Zero();
    dy[i] = eps;
    const double fd = (e.Delta(y + dy) - e.Delta(y - dy)) / (2 * eps);
    EXPECT_NEAR(e.Gradient(y)[i], fd, 1e-9);
  }
}

// delta (eq. 1), J_delta (eq. 4) and J_com (eq. 8) of the generated manikin against finite
// differences of the configuration (Integrate along each velocity direction).
TEST(Balance, DeltaJDeltaAndJcomMatchFiniteDifferences) {
  const manikin::Model model = testing::MakeManikin(1.2, 25.0);
  manikin::Data data(model);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-0.3, 0.3);
  VectorXd q = model.NeutralConfiguration();
  for (int j = 0; j < model.nj(); ++j) q[7 + j] += u(rng);
  VectorXd zero = VectorXd::Zero(model.nv());
  manikin::ComputeAll(model, data, q, zero);
  std::vector<Vector2d> p = {{-0.1, -0.15}, {0.12, -0.13}, {0.1, 0.15}, {-0.1, 0.12}};
  const SupportEllipse e = FitSupportEllipse(ConvexSupportPolygon(p.data(), 4, 0.0), 0.0);
  const Eigen::Matrix3Xd Jcom = data.J_com;
  const Vector2d xy = data.com.head<2>();
  const Eigen::RowVectorXd Jdelta = e.Gradient(xy).transpose() * Jcom.topRows<2>();
  const double eps = 1e-6;
  VectorXd qp(model.nq()), qm(model.nq()), dv(model.nv());
  manikin::Data d2(model);
  for (int i = 0; i < model.nv(); ++i) {
    dv.setZero();
    dv[i] = 1.0;
    manikin::Integrate(model, q, dv, eps, qp);
    manikin::Integrate(model, q, dv, -eps, qm);
    manikin::ForwardKinematics(model, d2, qp);
    manikin::ComputeCom(model, d2);
    const Vector3d cp = d2.com;
    manikin::ForwardKinematics(model, d2, qm);
    manikin::ComputeCom(model, d2);
    const Vector3d cm = d2.com;
    const Vector3d fd_com = (cp - cm) / (2 * eps);
    EXPECT_LE((Jcom.col(i) - fd_com).cwiseAbs().maxCoeff(), 1e-8) << "column " << i;
    const double fd_delta = (e.Delta(cp.head<2>()) - e.Delta(cm.head<2>())) / (2 * eps);
    EXPECT_NEAR(Jdelta[i], fd_delta, 1e-9) << "column " << i;
  }
}

TEST(Priorities, ProjectorIsDynamicallyConsistentForRandomMatrices) {
  std::mt19937 rng(12);
  std::normal_distribution<double> g;
  const int n = 20, m = 9;
  MatrixXd B(n, n), J(m, n);
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j) B(i, j) = g(rng);
  for (int i = 0; i < m; ++i)
    for (int j = 0; j < n; ++j) J(i, j) = g(rng);
  const MatrixXd M = B * B.transpose() + n * MatrixXd::Identity(n, n);
  const MatrixXd W = M.inverse();
  PriorityProjector pp(m, n);
  EXPECT_EQ(pp.Compute(J, W, DampingOptions{}), 0);
  for (int r : {0, 3, 6, 9}) {
    const MatrixXd Nt = pp.NullSpaceProjectorTransposed(r);
    if (r > 0) {
      const MatrixXd Jr = J.topRows(r);
      // Oracle: Jbar = W J^T (J W J^T)^-1 from a dense inverse.
      const MatrixXd Jbar = W * Jr.transpose() * (Jr * W * Jr.transpose()).inverse();
      EXPECT_LE((pp.DynamicallyConsistentInverse(r) - Jbar).cwiseAbs().maxCoeff(), 1e-12);
      EXPECT_LE((Jr * W * Nt).cwiseAbs().maxCoeff(), 1e-12);  // no acceleration of higher rows
      EXPECT_LE((Nt * Nt - Nt).cwiseAbs().maxCoeff(), 1e-11);  // a projector
    }
    VectorXd gv(n);
    for (int i = 0; i < n; ++i) gv[i] = g(rng);
    VectorXd gp = gv;
    pp.Project(r, gp);
    EXPECT_LE((gp - Nt * gv).cwiseAbs().maxCoeff(), 1e-12);
  }
}

TEST(Priorities, DampingBoundsAConflictingRow) {
  // Row 1 nearly parallel to row 0: undamped, its task-space inverse explodes; damped it
  // stays bounded, and rows far from singular are left exact.
  const int n = 4;
  MatrixXd J(3, n);
  J << 1, 0, 0, 0, 1, 1e-7, 0, 0, 0, 0, 1, 0;
  const MatrixXd W = MatrixXd::Identity(n, n);
  PriorityProjector pp(3, n);
  EXPECT_EQ(pp.Compute(J, W, DampingOptions{}), 1);
  const MatrixXd Jbar = pp.DynamicallyConsistentInverse(3);
  EXPECT_LT(Jbar.cwiseAbs().maxCoeff(), 100.0);
  const MatrixXd Pinv = DampedPseudoInverse(J, 1e-3);
  EXPECT_LT(Pinv.cwiseAbs().maxCoeff(), 1e3);
  // The well-conditioned rows 0 and 2 alone are exact.
  MatrixXd J2(2, n);
  J2 << 1, 0, 0, 0, 0, 0, 1, 0;
  PriorityProjector p2(2, n);
  EXPECT_EQ(p2.Compute(J2, W, DampingOptions{}), 0);
  EXPECT_LE((J2 * p2.NullSpaceProjectorTransposed(2)).cwiseAbs().maxCoeff(), 1e-15);
}

TEST(Springs, OrientationTorqueIsMinusTheGradientOfItsPotential) {
  const Vector3d k(50, 20, 5);
  const Eigen::Matrix3d Rt = Eigen::AngleAxisd(0.4, Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const Eigen::Matrix3d R = Eigen::AngleAxisd(1.1, Vector3d(-1, 0.5, 2).normalized()).toRotationMatrix();
  Vector3d tau;
  const double V = OrientationSpring(k, Rt, R, &tau);
  EXPECT_GT(V, 0.0);
  const double eps = 1e-6;
  for (int i = 0; i < 3; ++i) {
    Vector3d w = Vector3d::Zero();
    w[i] = eps;
    Vector3d dummy;
    const double Vp = OrientationSpring(k, Rt, Eigen::AngleAxisd(eps, Vector3d::Unit(i)).toRotationMatrix() * R, &dummy);
    const double Vm = OrientationSpring(k, Rt, Eigen::AngleAxisd(-eps, Vector3d::Unit(i)).toRotationMatrix() * R, &dummy);
    EXPECT_NEAR(tau[i], -(Vp - Vm) / (2 * eps), 1e-6);
  }
  // Small angles: V ~ 1/2 theta^T K theta (theta in target axes).
  const Vector3d th(0.001, -0.002, 0.0015);
  const Eigen::Matrix3d Rs = Rt * Eigen::AngleAxisd(th.norm(), th.normalized()).toRotationMatrix();
  EXPECT_NEAR(OrientationSpring(k, Rt, Rs, &tau), 0.5 * th.dot(k.cwiseProduct(th)), 1e-10);
  EXPECT_NEAR((tau + Rt * k.cwiseProduct(th)).norm(), 0.0, 1e-4);  // second order in theta
}

// The saturated spring is conservative for any symmetric stiffness (the force is the
// gradient of the potential it reports, inside and beyond saturation, and for a
// projected guide stiffness), never exceeds f_max, and for K = k I is f_max e / |e|.
TEST(Springs, SaturatedSpringIsTheGradientOfItsPotentialAndBounded) {
  const double f_max = 10.0;
  const Eigen::Matrix3d Kd = Vector3d(300, 40, 120).asDiagonal();
  const Vector3d u = Vector3d(1, 2, -1).normalized();
  const Eigen::Matrix3d Pf = Eigen::Matrix3d::Identity() - u * u.transpose();
  const Eigen::Matrix3d Kp = Pf * Kd * Pf;  // a guide's free-direction stiffness
  std::mt19937 rng(5);
  std::normal_distribution<double> n(0.0, 1.0);
  int saturated = 0;
  for (const Eigen::Matrix3d* K : {&Kd, &Kp}) {
    for (int trial = 0; trial < 200; ++trial) {
      const Vector3d e = Vector3d(n(rng), n(rng), n(rng)) * (trial < 100 ? 0.01 : 0.3);
      double V = 0.0, scale = 0.0;
      const Vector3d f = SaturatedSpring(*K, e, f_max, &V, &scale);
      EXPECT_LE(f.norm(), f_max * (1 + 1e-12));
      saturated += scale < 1.0;
      const double eps = 1e-7;
      for (int i = 0; i < 3; ++i) {
        Vector3d ep = e, em = e;
        ep[i] += eps;
        em[i] -= eps;
        double Vp = 0.0, Vm = 0.0;
        SaturatedSpring(*K, ep, f_max, &Vp, nullptr);
        SaturatedSpring(*K, em, f_max, &Vm, nullptr);
        EXPECT_NEAR(f[i], (Vp - Vm) / (2 * eps), 1e-5 * f_max) << "trial " << trial << " axis " << i;
      }
    }
  }
  EXPECT_GT(saturated, 100);  // both regimes were visited
  // Isotropic: the familiar clamp.
  const Vector3d e(0.2, -0.1, 0.05);
  double V = 0.0, scale = 0.0;
  const Vector3d f = SaturatedSpring(Eigen::Matrix3d::Identity() * 300.0, e, f_max, &V, &scale);
  EXPECT_NEAR((f - f_max * e.normalized()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(V, f_max * e.norm() - 0.5 * f_max * f_max / 300.0, 1e-12);
  EXPECT_NEAR(scale, f_max / (300.0 * e.norm()), 1e-12);
}

TaskConfig ToolTask() {
  TaskConfig t;
  t.name = "drill";
  t.pos.kp = Vector3d(400, 300, 200);
  t.pos.kd = Vector3d(20, 20, 20);
  t.rot.kp = Vector3d(30, 30, 30);
  t.rot.kd = Vector3d(2, 2, 2);
  return t;
}

FrameState SomeFrame(double s) {
  FrameState x;
  x.p = Vector3d(0.3 * s, -0.2, 1.0 + 0.1 * s);
  x.R = Eigen::AngleAxisd(0.3 * s, Vector3d(0.2, 1, 0.1).normalized()).toRotationMatrix();
  x.v = Vector3d(0.1, -0.3 * s, 0.2);
  x.w = Vector3d(-0.2, 0.1, 0.3 * s);
  return x;
}

TEST(Guides, ProjectedErrorHasNoComponentInConstrainedDirections) {
  const TaskConfig t = ToolTask();
  const FrameState x = SomeFrame(1.0), tg = SomeFrame(-0.7);
  const Vector3d u = Vector3d(1, 0.2, -0.3).normalized();
  for (auto type : {GuideConfig::Position::kPoint, GuideConfig::Position::kLine, GuideConfig::Position::kPlane}) {
    GuideConfig g;
    g.position = type;
    g.point = Vector3d(0.5, 0.1, 1.2);
    g.direction = u;
    const TaskWrench w = EvaluateGuidedTask(t, g, x, tg);
    Eigen::Matrix3d Pc = type == GuideConfig::Position::kPoint ? Eigen::Matrix3d::Identity()
                         : type == GuideConfig::Position::kLine ? Eigen::Matrix3d(Eigen::Matrix3d::Identity() - u * u.transpose())
                                                                : Eigen::Matrix3d(u * u.transpose());
    EXPECT_LE((Pc * w.free_error).norm(), 1e-15);
    // The force in the constrained directions comes from the mechanism only (the target's
    // error does not leak into them): changing the target leaves it unchanged.
    const TaskWrench w2 = EvaluateGuidedTask(t, g, x, SomeFrame(0.9));
    EXPECT_LE((Pc * (w.wrench.head<3>() - w2.wrench.head<3>())).norm(), 1e-12);
    EXPECT_NEAR(w.position_error_m, (Pc * (g.point - x.p)).norm(), 1e-15);
  }
}

TEST(Guides, DrillLeavesOneDofAndLampLeavesThePosition) {
  const TaskConfig t = ToolTask();
  const FrameState x = SomeFrame(0.5);
  GuideConfig drill;  // on the drilling axis, orientation fixed
  drill.position = GuideConfig::Position::kLine;
  drill.point = Vector3d(1.0, 0.0, 1.1);
  drill.direction = Vector3d::UnitX();
  drill.orientation = GuideConfig::Orientation::kFixed;
  // Moving the target changes the wrench only along the axis: one DoF for the actor.
  const TaskWrench a = EvaluateGuidedTask(t, drill, x, SomeFrame(0.1));
  const TaskWrench b = EvaluateGuidedTask(t, drill, x, SomeFrame(-0.8));
  const Vector6d d = a.wrench - b.wrench;
  EXPECT_GT(std::abs(d[0]), 1.0);
  EXPECT_LE(d.tail<5>().norm(), 1e-12);
  GuideConfig lamp;  // axis aimed at the hole: the torque ignores the target orientation
  lamp.orientation = GuideConfig::Orientation::kAim;
  lamp.point = Vector3d(1.0, 0.0, 1.1);
  lamp.aim_axis = Vector3d::UnitX();
  const TaskWrench c = EvaluateGuidedTask(t, lamp, x, SomeFrame(0.1));
  FrameState moved = SomeFrame(0.1);
  moved.R = Eigen::AngleAxisd(1.0, Vector3d::UnitZ()).toRotationMatrix() * moved.R;
  const TaskWrench e = EvaluateGuidedTask(t, lamp, x, moved);
  EXPECT_LE((c.wrench - e.wrench).norm(), 1e-12);
  // ... while the three positional DoF still follow the target.
  FrameState shifted = SomeFrame(0.1);
  shifted.p += Vector3d(0.05, -0.04, 0.03);
  const TaskWrench f = EvaluateGuidedTask(t, lamp, x, shifted);
  EXPECT_NEAR((f.wrench.head<3>() - c.wrench.head<3>() - t.pos.kp.cwiseProduct(Vector3d(0.05, -0.04, 0.03))).norm(), 0.0, 1e-12);
  // Aim potential: its torque and force are minus its gradient.
  FrameState xs = x;
  xs.v.setZero();
  xs.w.setZero();
  TaskConfig rot_only = t;
  rot_only.pos.kp.setZero();
  rot_only.pos.kd.setZero();
  const TaskWrench w0 = EvaluateGuidedTask(rot_only, lamp, xs, xs);
  const double eps = 1e-6;
  for (int i = 0; i < 3; ++i) {
    FrameState xp = xs, xm = xs;
    xp.p[i] += eps;
    xm.p[i] -= eps;
    const double fd = (EvaluateGuidedTask(rot_only, lamp, xp, xp).energy_J -
                       EvaluateGuidedTask(rot_only, lamp, xm, xm).energy_J) / (2 * eps);
    EXPECT_NEAR(w0.wrench[i], -fd, 1e-5) << "force " << i;
    xp = xs;
    xm = xs;
    xp.R = Eigen::AngleAxisd(eps, Vector3d::Unit(i)).toRotationMatrix() * xs.R;
    xm.R = Eigen::AngleAxisd(-eps, Vector3d::Unit(i)).toRotationMatrix() * xs.R;
    FrameState tp = xs, tm = xs;
    tp.R = xp.R;
    tm.R = xm.R;
    const double fdr = (EvaluateGuidedTask(rot_only, lamp, xp, tp).energy_J -
                        EvaluateGuidedTask(rot_only, lamp, xm, tm).energy_J) / (2 * eps);
    EXPECT_NEAR(w0.wrench[3 + i], -fdr, 1e-5) << "torque " << i;
  }
}

}  // namespace
}  // namespace vh::controller
