// The balance LCP's rows beyond the paper, each checked against the test's own oracle:
//  - the predicted ground wrench of each held foot (Diagnostics::foot_wrench) against the
//    constraint force of the dense KKT system [M, -Jc^T; Jc, 0] [vdot; lambda] =
//    [S^T tau - b; -Jcdot v] solved with Eigen's LU in the test;
//  - the centre-of-pressure / normal-force / friction rows hold for the torques sent in a
//    state whose free torques put the centres of pressure outside the soles, exactly with
//    hard rows and within a bound derived from cfm_contact otherwise;
//  - the joint-limit rows keep the predicted joint position q + T_v v + T_a^2 vdot inside
//    the limits' margin (vdot from the same KKT system);
//  - every new configuration key parses and out-of-range values name their key.
//
// The CFM bound. The LCP w = (R W R^T + D) z + q, 0 <= w _|_ z >= 0 with D = cfm diag(R W
// R^T) (+1e-12) is the optimality condition of the convex QP
//     min_t,s  1/2 t^T W^-1 t + 1/2 s^T D^-1 s   s.t.  R t + q + s >= 0
// (t = W R^T z is the LCP torque, s = D z the give of each row). Any hard-feasible torque
// t_h (R t_h + q >= 0, s = 0) bounds the optimum, so sum_i s_i^2 / D_ii <= |t_h|^2_{W^-1}
// and each row gives way by at most s_i <= sqrt(D_ii) |t_h|_{W^-1}. The tests take t_h from
// the same problem solved with cfm = 0 and the row vectors r_i from their own KKT oracle.
// The bound needs the torque sent to be tau_free + W R^T z of a single LCP: the scenarios
// that check it have no task below the balance and no posture, so the second pass of
// balance.priority_over_tasks has nothing to re-project (tau_free is then the torque of
// the same configuration with the balance off).
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>
#include <string>

#include "test_util.h"

namespace vh::controller {
namespace {

using Eigen::Matrix3d;
using Eigen::MatrixXd;
using Eigen::Vector3d;
using Eigen::VectorXd;
using Wrench = Eigen::Matrix<double, 6, 1>;

const manikin::Role kFeet[2] = {manikin::Role::kLeftFoot, manikin::Role::kRightFoot};

// ---- oracle: constrained dynamics by the dense KKT system -----------------------------------
struct Kkt {
  int nv = 0, nj = 0, nc = 0;
  std::array<int, 2> block{{-1, -1}};  // row of foot f's 6 constraint rows, -1 not held
  std::array<Matrix3d, 2> Rs;          // sole frame orientation (world)
  Eigen::PartialPivLU<MatrixXd> lu;
  VectorXd b, jdv;
  MatrixXd Xj;  // nc x nj: lambda = lam0 - Xj tau
  MatrixXd Vj;  // nv x nj: d vdot / d tau

  Kkt(const manikin::Model& model, manikin::Data& data, const VectorXd& q, const VectorXd& v,
      std::array<bool, 2> held) {
    manikin::ComputeAll(model, data, q, v);
    nv = model.nv();
    nj = model.nj();
    for (int f = 0; f < 2; ++f) {
      const auto& sole = model.Foot(kFeet[f]);
      Rs[f] = (data.X_world_link[sole.link] * sole.X_link_sole).linear();
      if (held[f]) {
        block[f] = nc;
        nc += 6;
      }
    }
    MatrixXd Jc(nc, nv);
    jdv.resize(nc);
    for (int f = 0; f < 2; ++f) {
      if (block[f] < 0) continue;
      const auto& sole = model.Foot(kFeet[f]);
      MatrixXd J(6, nv);
      manikin::PointJacobian(model, data, sole.link, sole.X_link_sole.translation(), J);
      Jc.middleRows(block[f], 6) = J;
      Wrench a;
      manikin::PointJdotV(model, data, sole.link, sole.X_link_sole.translation(), a);
      jdv.segment(block[f], 6) = a;
    }
    MatrixXd K = MatrixXd::Zero(nv + nc, nv + nc);
    K.topLeftCorner(nv, nv) = data.M;
    K.topRightCorner(nv, nc) = -Jc.transpose();
    K.bottomLeftCorner(nc, nv) = Jc;
    lu.compute(K);
    b = data.bias;
    MatrixXd rhs = MatrixXd::Zero(nv + nc, nj);
    rhs.block(6, 0, nj, nj).setIdentity();  // S^T
    const MatrixXd sol = lu.solve(rhs);
    Xj = -sol.bottomRows(nc);
    Vj = sol.topRows(nv);
  }
  // vdot and lambda (world: force at the sole origin, then moment about it) under tau.
  void Solve(const VectorXd& tau, VectorXd* vdot, VectorXd* lambda) const {
    VectorXd rhs(nv + nc);
    rhs.head(nv) = -b;
    rhs.segment(6, nj) += tau;
    rhs.tail(nc) = -jdv;
    const VectorXd x = lu.solve(rhs);
    *vdot = x.head(nv);
    *lambda = x.tail(nc);
  }
  Wrench SoleWrench(const VectorXd& lambda, int f) const {
    Wrench w;
    w.head<3>() = Rs[f].transpose() * lambda.segment<3>(block[f]);
    w.tail<3>() = Rs[f].transpose() * lambda.segment<3>(block[f] + 3);
    return w;
  }
};

// ---- a manikin standing on both soles, upper body perturbed ---------------------------------
struct Stand {
  manikin::Model model = testing::MakeManikin(1.75, 70.0);
  manikin::Data data{model};
  RobotState state;
  TargetSet targets;

  explicit Stand(unsigned seed = 21, double amp = 0.25) {
    testing::PerturbedStandingPose(model, data, seed, amp, &state);
  }
  void Target(TargetRole tr, manikin::Role r, const Vector3d& dp) {
    auto& t = targets[tr];
    t.valid = true;
    t.X_world = data.X_world_link[model.RoleLink(r)];
    t.X_world.translation() += dp;
  }
  // A random velocity that keeps both soles still (null space of Jc).
  void RandomConsistentVelocity(unsigned seed, double amp) {
    manikin::ComputeAll(model, data, state.q, VectorXd::Zero(model.nv()));
    MatrixXd Jc(12, model.nv());
    for (int f = 0; f < 2; ++f) {
      const auto& sole = model.Foot(kFeet[f]);
      MatrixXd J(6, model.nv());
      manikin::PointJacobian(model, data, sole.link, sole.X_link_sole.translation(), J);
      Jc.middleRows(6 * f, 6) = J;
    }
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-amp, amp);
    VectorXd v(model.nv());
    for (int i = 0; i < v.size(); ++i) v[i] = u(rng);
    v -= Jc.completeOrthogonalDecomposition().solve(Jc * v);
    state.v = v;
  }
};

ControllerConfig StandConfig() {
  ControllerConfig c = ControllerConfig::Defaults();
  c.stepping.enabled = false;
  return c;
}

double MaxRelError(const Wrench& got, const Wrench& want) {
  return (got - want).cwiseAbs().maxCoeff() / std::max(1.0, want.cwiseAbs().maxCoeff());
}

// ---- 1. foot wrench oracle -----------------------------------------------------------------

void CheckFootWrenches(Stand& st, const ControllerConfig& cfg, const char* what, bool clamped = false) {
  auto ctl = Controller::Create(st.model, cfg);
  CommandOut out = ctl->MakeCommand();
  const StepStatus status = ctl->Step(st.state, st.targets, &out);
  ASSERT_TRUE(status == StepStatus::kOk) << what << ": " << ToString(status);
  if (clamped) ASSERT_GT(out.diag.clamped_joints, 0) << what;
  else ASSERT_EQ(out.diag.clamped_joints, 0) << what;
  const std::array<bool, 2> held{{st.state.feet[0].num_points > 0, st.state.feet[1].num_points > 0}};
  const Kkt kkt(st.model, st.data, st.state.q, st.state.v, held);
  VectorXd vdot, lambda;
  kkt.Solve(out.tau, &vdot, &lambda);
  for (int f = 0; f < 2; ++f) {
    ASSERT_EQ(out.diag.foot_support[f], held[f]) << what;
    if (!held[f]) {
      EXPECT_EQ(out.diag.foot_wrench[f], Wrench::Zero()) << what << " foot " << f;
      continue;
    }
    const Wrench want = kkt.SoleWrench(lambda, f);
    const double err = MaxRelError(out.diag.foot_wrench[f], want);
    EXPECT_LE(err, 1e-6) << what << " foot " << f << "\n got  " << out.diag.foot_wrench[f].transpose()
                         << "\n want " << want.transpose();
    std::printf("%s, foot %d: F_z %.2f N, relative error %.2e\n", what, f, want[2], err);
  }
}

TEST(FootWrench, MatchesTheKktConstraintForceOfTheTorquesSent) {
  Stand st;
  st.Target(TargetRole::kRightHand, manikin::Role::kRightHand, Vector3d(0.1, -0.04, 0.05));
  st.Target(TargetRole::kLeftHand, manikin::Role::kLeftHand, Vector3d(0.08, 0.05, 0.1));
  ControllerConfig cfg = StandConfig();
  CheckFootWrenches(st, cfg, "at rest, both feet");
  st.RandomConsistentVelocity(5, 0.4);
  CheckFootWrenches(st, cfg, "moving, both feet");
  cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kNone;
  cfg.balance.joint_limit_rows = true;
  CheckFootWrenches(st, cfg, "moving, task_base_wrench none, joint-limit rows");
  // One foot held: the other's wrench is zero. Balancing this perturbed body on one foot
  // clamps some torques to their effort limits: the prediction is that of the clamped
  // torques actually sent (the oracle is evaluated with out.tau).
  st.state.feet[0].num_points = 0;
  CheckFootWrenches(st, cfg, "moving, right foot only, torques clamped", true);
  // Unclamped on one foot: the balance LCP off (with the CoM between the feet it asks the
  // single ankle for more than its effort limit), the wrench of gravity compensation.
  Stand calm(3, 0.05);
  calm.state.feet[0].num_points = 0;
  ControllerConfig one = StandConfig();
  one.balance.enabled = false;
  CheckFootWrenches(calm, one, "at rest, nearly upright, right foot only, balance off");
}

// ---- 2. contact-wrench rows ----------------------------------------------------------------

// Sole box of foot f (sole frame) from the model's corners, shrunk by cm.
Eigen::Vector4d SoleBox(const manikin::Model& model, int f, double cm) {
  const auto& c = model.Foot(kFeet[f]).corners_sole;
  Eigen::Vector4d b(c[0].x(), c[0].x(), c[0].y(), c[0].y());
  for (const auto& p : c) {
    b[0] = std::min(b[0], p.x());
    b[1] = std::max(b[1], p.x());
    b[2] = std::min(b[2], p.y());
    b[3] = std::max(b[3], p.y());
  }
  return b + Eigen::Vector4d(cm, -cm, cm, -cm);
}

// The ten conditions of a held foot as linear functions of its sole-frame wrench
// (F_x, F_y, F_z, N_x, N_y, N_z), value = A w + c0 >= 0: F_z >= min_normal, the centre of
// pressure (-N_y / F_z, N_x / F_z) inside the shrunk box (multiplied through by F_z),
// |F_x|, |F_y| <= mu F_z, and F_z <= F_z,free + slack.
struct FootRows {
  Eigen::Matrix<double, 10, 6> A = Eigen::Matrix<double, 10, 6>::Zero();
  Eigen::Matrix<double, 10, 1> c0 = Eigen::Matrix<double, 10, 1>::Zero();
};
FootRows MakeFootRows(const Eigen::Vector4d& box, const BalanceConfig& b, double fz_free) {
  FootRows r;
  const double mu = b.friction;
  enum { Fx, Fy, Fz, Nx, Ny };
  r.A(0, Fz) = 1;  r.c0[0] = -b.min_normal_N;
  r.A(1, Fz) = box[1];  r.A(1, Ny) = 1;    // -N_y <= x1 F_z
  r.A(2, Fz) = -box[0]; r.A(2, Ny) = -1;   // -N_y >= x0 F_z
  r.A(3, Fz) = box[3];  r.A(3, Nx) = -1;   //  N_x <= y1 F_z
  r.A(4, Fz) = -box[2]; r.A(4, Nx) = 1;    //  N_x >= y0 F_z
  r.A(5, Fz) = mu; r.A(5, Fx) = -1;
  r.A(6, Fz) = mu; r.A(6, Fx) = 1;
  r.A(7, Fz) = mu; r.A(7, Fy) = -1;
  r.A(8, Fz) = mu; r.A(8, Fy) = 1;
  r.A(9, Fz) = -1; r.c0[9] = std::max(0.0, fz_free) + b.normal_slack_N;
  return r;
}
const char* kRowName[10] = {"F_z >= min", "cop_x <= x1", "cop_x >= x0", "cop_y <= y1", "cop_y >= y0",
                            "F_x <= mu F_z", "-F_x <= mu F_z", "F_y <= mu F_z", "-F_y <= mu F_z",
                            "F_z <= free + slack"};

struct Outcome {
  VectorXd tau;
  Diagnostics diag;
  std::array<Wrench, 2> w;  // oracle sole wrenches
};
Outcome RunOnce(Stand& st, const ControllerConfig& cfg, const Kkt& kkt) {
  auto ctl = Controller::Create(st.model, cfg);
  CommandOut out = ctl->MakeCommand();
  ctl->Step(st.state, st.targets, &out);
  Outcome r{out.tau, out.diag, {}};
  VectorXd vdot, lambda;
  kkt.Solve(out.tau, &vdot, &lambda);
  for (int f = 0; f < 2; ++f) r.w[f] = kkt.SoleWrench(lambda, f);
  return r;
}

double CopOutside(const Wrench& w, const Eigen::Vector4d& box) {  // > 0: outside by [m]
  const double cx = -w[4] / w[2], cy = w[3] / w[2];
  return std::max({box[0] - cx, cx - box[1], box[2] - cy, cy - box[3]});
}

// Runs `base` on `st` without the balance (the free torques), with the static-balance row
// only, with hard contact rows (cfm_contact 0) and, if `cfm_bound`, with base's
// cfm_contact, checking the ten rows of each foot on the oracle's wrench of the torques
// sent. The CFM bound assumes the torque sent is tau_free + W R^T z of one LCP.
void CheckContactRows(Stand& st, const ControllerConfig& base, bool cfm_bound, const char* label) {
  SCOPED_TRACE(label);
  std::printf("-- %s\n", label);
  const std::array<bool, 2> both{{true, true}};
  const Kkt kkt(st.model, st.data, st.state.q, st.state.v, both);
  const BalanceConfig& bc = base.balance;
  std::array<Eigen::Vector4d, 2> box{{SoleBox(st.model, 0, bc.cop_margin_m), SoleBox(st.model, 1, bc.cop_margin_m)}};

  ControllerConfig free_cfg = base;
  free_cfg.balance.enabled = false;
  const Outcome fr = RunOnce(st, free_cfg, kkt);
  ASSERT_EQ(fr.diag.clamped_joints, 0);
  ControllerConfig no_rows = base;
  no_rows.balance.contact_rows = false;
  const Outcome com_only = RunOnce(st, no_rows, kkt);
  ASSERT_EQ(com_only.diag.lcp_contact_rows, 0);
  // Meaningful: without the rows a centre of pressure is outside the shrunk sole.
  double outside = -1e9;
  for (int f = 0; f < 2; ++f) {
    outside = std::max(outside, CopOutside(com_only.w[f], box[f]));
    std::printf("without contact rows, foot %d: F_z %.1f N, cop (%.4f, %.4f) m, outside by %.4f m\n", f,
                com_only.w[f][2], -com_only.w[f][4] / com_only.w[f][2], com_only.w[f][3] / com_only.w[f][2],
                CopOutside(com_only.w[f], box[f]));
  }
  ASSERT_GT(outside, 0.01);

  // Row vectors r_i (joint-torque space) from the oracle, for the CFM bound.
  const auto& eff = st.model.effort_limits();
  const double emax = eff.maxCoeff();
  VectorXd wgt(st.model.nj());
  for (int i = 0; i < wgt.size(); ++i) wgt[i] = eff[i] > 0 ? (eff[i] / emax) * (eff[i] / emax) : 1.0;
  std::array<FootRows, 2> rows;
  std::array<Eigen::Matrix<double, 10, 1>, 2> Mii;
  for (int f = 0; f < 2; ++f) {
    rows[f] = MakeFootRows(box[f], bc, fr.w[f][2]);
    for (int i = 0; i < 10; ++i) {
      Wrench aw;
      aw.head<3>() = kkt.Rs[f] * rows[f].A.row(i).head<3>().transpose();
      aw.tail<3>() = kkt.Rs[f] * rows[f].A.row(i).tail<3>().transpose();
      const VectorXd r = -(aw.transpose() * kkt.Xj.middleRows(kkt.block[f], 6)).transpose();
      Mii[f][i] = r.dot(wgt.asDiagonal() * r);
    }
  }

  auto check = [&](const Outcome& r, double cfm, double th_norm, const char* what) {
    ASSERT_EQ(r.diag.lcp_status, LcpStatus::kOk) << what;
    ASSERT_FALSE(r.diag.lcp_fallback) << what;
    ASSERT_EQ(r.diag.lcp_contact_rows, 20) << what;
    ASSERT_EQ(r.diag.clamped_joints, 0) << what;
    double worst = 0.0, worst_N = 0.0, cop_out = -1e9;
    for (int f = 0; f < 2; ++f) {
      const Eigen::Matrix<double, 10, 1> val = rows[f].A * r.w[f] + rows[f].c0;
      for (int i = 0; i < 10; ++i) {
        const double give = std::sqrt(cfm * Mii[f][i] + 1e-12) * th_norm;
        const double tol = 1e-6 * std::abs(r.w[f][2]) + give;
        EXPECT_GE(val[i], -tol) << what << " foot " << f << " row " << kRowName[i] << " F_z " << r.w[f][2]
                                << " tolerance " << tol;
        worst = std::max(worst, -val[i] / std::max(tol, 1e-300));
        worst_N = std::max(worst_N, -val[i]);
      }
      cop_out = std::max(cop_out, CopOutside(r.w[f], box[f]));
      EXPECT_GE(r.w[f][2], bc.min_normal_N - 1e-6 * std::abs(r.w[f][2]) -
                               std::sqrt(cfm * Mii[f][0] + 1e-12) * th_norm);
      std::printf("%s, foot %d: F_z %.2f N, cop (%.4f, %.4f) m in x [%.4f, %.4f] y [%.4f, %.4f]\n", what,
                  f, r.w[f][2], -r.w[f][4] / r.w[f][2], r.w[f][3] / r.w[f][2], box[f][0], box[f][1],
                  box[f][2], box[f][3]);
    }
    std::printf("%s: largest row violation %.3g N (centre of pressure outside by %.3g m), "
                "violation / tolerance %.3g\n", what, worst_N, cop_out, worst);
  };

  ControllerConfig hard_cfg = base;
  hard_cfg.balance.cfm_contact = 0.0;
  const Outcome hard = RunOnce(st, hard_cfg, kkt);
  check(hard, 0.0, 0.0, "hard rows (cfm_contact 0)");
  const VectorXd th = hard.tau - fr.tau;
  const double th_norm = std::sqrt(th.dot(wgt.cwiseInverse().asDiagonal() * th));
  if (!cfm_bound) return;
  const Outcome soft = RunOnce(st, base, kkt);
  check(soft, base.balance.cfm_contact, th_norm, "cfm_contact 1e-4");
}

TEST(ContactRows, KeepTheCentreOfPressureInsideTheSole) {
  Stand st;
  // A far right-hand target whose base part is realised through the feet: the free
  // torques put both centres of pressure behind the heels.
  st.Target(TargetRole::kRightHand, manikin::Role::kRightHand, Vector3d(0.5, -0.1, 0.1));
  ControllerConfig cfg = StandConfig();
  cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kContacts;
  cfg.tasks[3].max_force_N = 60.0;
  cfg.balance.min_normal_N = 30.0;
  CheckContactRows(st, cfg, false, "default task levels and posture, hard rows");
  // The same drive with nothing but the hand task (level 1, no posture): the torque sent is
  // then that of one LCP on top of the free torques, which the CFM bound assumes (no task
  // below the balance whose share a second pass could re-project).
  std::erase_if(cfg.tasks, [](const TaskConfig& t) { return t.name != "right_hand"; });
  cfg.tasks[0].level = 1;
  cfg.posture.enabled = false;
  CheckContactRows(st, cfg, true, "hand task only, hard rows and cfm_contact 1e-4");
}

// ---- 2b. the feet's pressure distribution (balance.distribute_feet_wrench) ------------------

// The balance LCP off, so that the torque sent is tau_free: with the distribution the
// oracle's accelerations are those without it (the pressure moved between and within the
// soles moves nothing), each foot's horizontal force and yaw moment are unchanged, and the
// centres of pressure that the free torques put outside the soles are inside, each foot
// pressing at least min_normal_N.
TEST(FeetWrenchDistribution, MovesPressureInsideTheSolesWithoutChangingTheMotion) {
  Stand st(3, 0.05);
  // A far target to the avatar's right whose base part is realised through the feet: the
  // weighted least-norm realisation shares the roll moment between the feet, and both
  // centres of pressure leave their soles sideways while their sum stays between them.
  st.Target(TargetRole::kRightHand, manikin::Role::kRightHand, Vector3d(0.0, -0.4, 0.0));
  ControllerConfig cfg = StandConfig();
  cfg.task_base_wrench = ControllerConfig::TaskBaseWrench::kContacts;
  cfg.tasks[3].max_force_N = 60.0;
  cfg.balance.enabled = false;
  cfg.balance.min_normal_N = 30.0;
  const std::array<bool, 2> both{{true, true}};
  const Kkt kkt(st.model, st.data, st.state.q, st.state.v, both);
  std::array<Eigen::Vector4d, 2> box{{SoleBox(st.model, 0, cfg.balance.cop_margin_m),
                                      SoleBox(st.model, 1, cfg.balance.cop_margin_m)}};
  const Outcome off = RunOnce(st, cfg, kkt);
  ControllerConfig on_cfg = cfg;
  on_cfg.balance.distribute_feet_wrench = true;
  const Outcome on = RunOnce(st, on_cfg, kkt);
  ASSERT_FALSE(off.diag.distribute_active);
  ASSERT_TRUE(on.diag.distribute_active);
  EXPECT_EQ(on.diag.distribute_failures, 0);
  ASSERT_EQ(off.diag.clamped_joints, 0);
  ASSERT_EQ(on.diag.clamped_joints, 0);
  double outside_off = -1e9;
  for (int f = 0; f < 2; ++f) {
    outside_off = std::max(outside_off, CopOutside(off.w[f], box[f]));
    std::printf("foot %d: without F_z %.1f N cop (%.4f, %.4f) outside %.4f m | with F_z %.1f N cop (%.4f, %.4f) "
                "outside %.4f m\n", f, off.w[f][2], -off.w[f][4] / off.w[f][2], off.w[f][3] / off.w[f][2],
                CopOutside(off.w[f], box[f]), on.w[f][2], -on.w[f][4] / on.w[f][2], on.w[f][3] / on.w[f][2],
                CopOutside(on.w[f], box[f]));
  }
  ASSERT_GT(outside_off, 0.01);  // meaningful: without it a centre of pressure is out by > 1 cm
  VectorXd vdot_off, vdot_on, lam_off, lam_on;
  kkt.Solve(off.tau, &vdot_off, &lam_off);
  kkt.Solve(on.tau, &vdot_on, &lam_on);
  EXPECT_LE((vdot_on - vdot_off).cwiseAbs().maxCoeff(), 1e-7 * std::max(1.0, vdot_off.cwiseAbs().maxCoeff()));
  EXPECT_GT((on.tau - off.tau).cwiseAbs().maxCoeff(), 1.0);  // the torques did change
  for (int f = 0; f < 2; ++f) {
    const int k = kkt.block[f];
    // World frame: horizontal force and vertical moment untouched (no friction asked for).
    EXPECT_NEAR(lam_on[k], lam_off[k], 1e-6) << "foot " << f;
    EXPECT_NEAR(lam_on[k + 1], lam_off[k + 1], 1e-6) << "foot " << f;
    EXPECT_NEAR(lam_on[k + 5], lam_off[k + 5], 1e-6) << "foot " << f;
    EXPECT_LE(CopOutside(on.w[f], box[f]), 1e-6) << "foot " << f;
    EXPECT_GE(on.w[f][2], cfg.balance.min_normal_N - 1e-6) << "foot " << f;
    EXPECT_LE(std::abs(on.w[f][0]), cfg.balance.friction * on.w[f][2] + 1e-6) << "foot " << f;
    EXPECT_LE(std::abs(on.w[f][1]), cfg.balance.friction * on.w[f][2] + 1e-6) << "foot " << f;
  }
  // Feet that already hold: nothing is moved (the torques are those without it, exactly).
  Stand calm(3, 0.05);
  ControllerConfig calm_cfg = StandConfig();
  calm_cfg.balance.enabled = false;
  const Kkt calm_kkt(calm.model, calm.data, calm.state.q, calm.state.v, both);
  const Outcome c_off = RunOnce(calm, calm_cfg, calm_kkt);
  calm_cfg.balance.distribute_feet_wrench = true;
  const Outcome c_on = RunOnce(calm, calm_cfg, calm_kkt);
  EXPECT_FALSE(c_on.diag.distribute_active);
  EXPECT_EQ(c_on.tau, c_off.tau);
}

// ---- 3. joint-limit rows -------------------------------------------------------------------

VectorXd JointWeights(const manikin::Model& model) {
  const auto& eff = model.effort_limits();
  const double emax = eff.maxCoeff();
  VectorXd w(model.nj());
  for (int i = 0; i < w.size(); ++i) w[i] = eff[i] > 0 ? (eff[i] / emax) * (eff[i] / emax) : 1.0;
  return w;
}

int JointContaining(const manikin::Model& model, const std::string& a, const std::string& b) {
  for (int j = 0; j < model.nj(); ++j) {
    const std::string& n = model.joint_names()[j];
    if (n.find(a) != std::string::npos && n.find(b) != std::string::npos) return j;
  }
  return -1;
}

TEST(JointLimitRows, StopThePredictedJointAtItsMargin) {
  Stand st(7, 0.1);
  const manikin::Model& m = st.model;
  const int nj = m.nj();
  const auto& lo = m.lower_limits();
  const auto& hi = m.upper_limits();
  // Right elbow: inside the limits, moving toward the lower one at 1.5 rad/s (free
  // prediction well past lo + margin). Left elbow: already inside the margin, moving in.
  // Feet tasks only (held: constraints) and no posture: nothing brakes the elbows but the
  // rows, and the torque sent is that of one LCP on top of the free torques (the CFM
  // bound's assumption: no task below the balance whose share a second pass could move).
  const int re = JointContaining(m, "r_elbow", "flexion"), le = JointContaining(m, "l_elbow", "flexion");
  ASSERT_GE(re, 0);
  ASSERT_GE(le, 0);
  ASSERT_GT(hi[re], lo[re] + 0.5);
  st.state.q[7 + re] = lo[re] + 0.06;
  st.state.v[6 + re] = -1.5;
  st.state.q[7 + le] = lo[le] + 0.01;
  st.state.v[6 + le] = -0.3;
  ControllerConfig base = StandConfig();
  std::erase_if(base.tasks, [](const TaskConfig& t) { return t.name.find("foot") == std::string::npos; });
  base.posture.enabled = false;
  base.balance.joint_limit_rows = true;
  base.balance.contact_rows = false;  // the rows under test alone
  // A margin and a braking horizon (the defaults act only at a limit, one step ahead).
  base.balance.joint_margin_rad = 0.03;
  base.balance.joint_activation_rad = 0.08;
  base.balance.joint_brake_time_s = 0.05;
  const BalanceConfig& bc = base.balance;
  const double h = base.step_s, tv = h + 2 * bc.joint_brake_time_s, ta = h + bc.joint_brake_time_s;
  const double jm = bc.joint_margin_rad, act = bc.joint_activation_rad;
  const Kkt kkt(m, st.data, st.state.q, st.state.v, {{true, true}});
  const auto qj = st.state.q.tail(nj);
  const auto vj = st.state.v.tail(nj);
  auto predicted = [&](const VectorXd& tau) {
    VectorXd vdot, lambda;
    kkt.Solve(tau, &vdot, &lambda);
    return VectorXd(qj + tv * vj + ta * ta * vdot.tail(nj));
  };
  ControllerConfig free_cfg = base;
  free_cfg.balance.enabled = false;
  const Outcome fr = RunOnce(st, free_cfg, kkt);
  ASSERT_EQ(fr.diag.clamped_joints, 0);
  const VectorXd qp_free = predicted(fr.tau);
  std::printf("free prediction: r_elbow %.4f (q %.4f, lo %.4f), l_elbow %.4f (q %.4f, lo %.4f)\n",
              qp_free[re], qj[re], lo[re], qp_free[le], qj[le], lo[le]);
  ASSERT_LT(qp_free[re], lo[re] + jm - 0.02);  // meaningful: the free torques overshoot
  ASSERT_LT(qp_free[le], qj[le]);
  // Which bounds get a row (from the free prediction, as the README states it).
  std::vector<int> lower, upper;
  for (int j = 0; j < nj; ++j) {
    if (!(hi[j] > lo[j])) continue;
    if (std::min(qj[j], qp_free[j]) - lo[j] < act + jm) lower.push_back(j);
    if (hi[j] - std::max(qj[j], qp_free[j]) < act + jm) upper.push_back(j);
  }
  const VectorXd wgt = JointWeights(m);
  auto Mii = [&](int j) {
    const VectorXd r = ta * ta * kkt.Vj.row(6 + j).transpose();
    return r.dot(wgt.asDiagonal() * r);
  };
  auto check = [&](const Outcome& r, double cfm, double th_norm, const char* what) {
    ASSERT_EQ(r.diag.lcp_status, LcpStatus::kOk) << what;
    ASSERT_FALSE(r.diag.lcp_fallback) << what;
    ASSERT_EQ(r.diag.clamped_joints, 0) << what;
    EXPECT_EQ(r.diag.lcp_limit_rows, static_cast<int>(lower.size() + upper.size())) << what;
    EXPECT_GT(r.diag.lcp_limit_rows, 0) << what;
    const VectorXd qp = predicted(r.tau);
    double worst = 0.0;
    for (int j : lower) {
      const double tol = 1e-9 + std::sqrt(cfm * Mii(j) + 1e-12) * th_norm;
      const double bound = std::min(qj[j] + h * vj[j], lo[j] + jm);
      EXPECT_GE(qp[j], bound - tol) << what << " " << m.joint_names()[j] << " lower";
      worst = std::max(worst, (bound - qp[j]) / tol);
    }
    for (int j : upper) {
      const double tol = 1e-9 + std::sqrt(cfm * Mii(j) + 1e-12) * th_norm;
      const double bound = std::max(qj[j] + h * vj[j], hi[j] - jm);
      EXPECT_LE(qp[j], bound + tol) << what << " " << m.joint_names()[j] << " upper";
      worst = std::max(worst, (qp[j] - bound) / tol);
    }
    std::printf("%s: %d limit rows; r_elbow predicted %.5f (free %.5f, lo + margin %.5f); "
                "l_elbow %.5f (q %.5f); largest violation / tolerance %.3g\n",
                what, r.diag.lcp_limit_rows, qp[re], qp_free[re], lo[re] + jm, qp[le], qj[le], worst);
  };
  // Hard rows: every row (static balance included) with no CFM; its torque is the
  // hard-feasible t_h of the CFM bound.
  ControllerConfig hard_cfg = base;
  hard_cfg.balance.cfm = 0.0;
  hard_cfg.balance.cfm_contact = 0.0;
  const Outcome hard = RunOnce(st, hard_cfg, kkt);
  check(hard, 0.0, 0.0, "hard limit rows (cfm 0)");
  EXPECT_NEAR(predicted(hard.tau)[re], lo[re] + jm, 1e-9);  // held exactly at the margin
  const VectorXd th = hard.tau - fr.tau;
  const double th_norm = std::sqrt(th.dot(wgt.cwiseInverse().asDiagonal() * th));
  // Default CFM on the limit rows (cfm 0.02) and on the balance row (cfm_contact).
  ControllerConfig soft_cfg = base;
  soft_cfg.balance.cfm_contact = 0.0;  // only the limit rows give: their bound uses cfm
  const Outcome soft = RunOnce(st, soft_cfg, kkt);
  check(soft, soft_cfg.balance.cfm, th_norm, "cfm 0.02");
}

// ---- 4. configuration keys -----------------------------------------------------------------

std::string ErrorOf(const std::string& yaml) {
  try {
    ParseControllerConfig(yaml, "t.yaml");
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "";
}

TEST(ContactRowsConfig, EveryKeyParses) {
  const ControllerConfig c = ParseControllerConfig(
      "controller:\n"
      "  task_base_wrench: none\n"
      "  posture: {projected: false}\n"
      "  tasks:\n"
      "    - {name: pelvis, target: pelvis, hold: true, position: {kp: 100, kd: 10}}\n"
      "    - {name: right_hand, target: right_hand, position: {kp: 100, kd: 10}}\n"
      "  balance: {contact_rows: false, cop_margin_m: 0.02, min_normal_N: 15, friction: 0.8,\n"
      "            normal_slack_N: 40, joint_limit_rows: true, joint_margin_rad: 0.05,\n"
      "            joint_activation_rad: 0.2, cfm: 0.1, cfm_contact: 0.003,\n"
      "            distribute_feet_wrench: true}\n",
      "t.yaml");
  EXPECT_EQ(c.task_base_wrench, ControllerConfig::TaskBaseWrench::kNone);
  EXPECT_FALSE(c.posture.projected);
  ASSERT_EQ(c.tasks.size(), 2u);
  EXPECT_TRUE(c.tasks[0].hold);
  EXPECT_FALSE(c.tasks[1].hold);
  const BalanceConfig& b = c.balance;
  EXPECT_FALSE(b.contact_rows);
  EXPECT_EQ(b.cop_margin_m, 0.02);
  EXPECT_EQ(b.min_normal_N, 15.0);
  EXPECT_EQ(b.friction, 0.8);
  EXPECT_EQ(b.normal_slack_N, 40.0);
  EXPECT_TRUE(b.joint_limit_rows);
  EXPECT_EQ(b.joint_margin_rad, 0.05);
  EXPECT_EQ(b.joint_activation_rad, 0.2);
  EXPECT_EQ(b.cfm, 0.1);
  EXPECT_EQ(b.cfm_contact, 0.003);
  EXPECT_TRUE(b.distribute_feet_wrench);
  // Defaults (config.h) when the keys are absent.
  const ControllerConfig d = ParseControllerConfig("controller: {balance: {enabled: true}}\n", "t.yaml");
  EXPECT_EQ(d.task_base_wrench, ControllerConfig::TaskBaseWrench::kContacts);
  EXPECT_TRUE(d.posture.projected);
  EXPECT_TRUE(d.balance.contact_rows);
  EXPECT_TRUE(d.balance.joint_limit_rows);
  EXPECT_EQ(d.balance.joint_margin_rad, 0.0);
  EXPECT_EQ(d.balance.joint_activation_rad, 0.002);
  EXPECT_EQ(d.balance.joint_brake_time_s, 0.0);
  EXPECT_EQ(d.balance.cop_margin_m, 0.01);
  EXPECT_EQ(d.balance.normal_slack_N, 20.0);
  EXPECT_EQ(d.balance.cfm, 0.02);
  EXPECT_EQ(d.balance.cfm_contact, 1e-4);
  EXPECT_FALSE(d.balance.distribute_feet_wrench);
  // The shipped configuration file still parses.
  EXPECT_NO_THROW(LoadControllerConfig(std::string(VH_SOURCE_DIR) + "/controller/config/controller.yaml"));
}

TEST(ContactRowsConfig, BadValuesNameTheirKey) {
  const std::pair<const char*, const char*> bad[] = {
      {"balance.cop_margin_m", "balance: {cop_margin_m: 0.2}"},
      {"balance.cop_margin_m", "balance: {cop_margin_m: -0.01}"},
      {"balance.min_normal_N", "balance: {min_normal_N: -1}"},
      {"balance.min_normal_N", "balance: {min_normal_N: 2.0e4}"},
      {"balance.friction", "balance: {friction: 0.01}"},
      {"balance.friction", "balance: {friction: 3}"},
      {"balance.normal_slack_N", "balance: {normal_slack_N: 0}"},
      {"balance.normal_slack_N", "balance: {normal_slack_N: 2.0e4}"},
      {"balance.joint_margin_rad", "balance: {joint_margin_rad: 0.6}"},
      {"balance.joint_margin_rad", "balance: {joint_margin_rad: -0.1}"},
      {"balance.joint_activation_rad", "balance: {joint_activation_rad: 2.5}"},
      {"balance.joint_brake_time_s", "balance: {joint_brake_time_s: 1.5}"},
      {"balance.cfm", "balance: {cfm: -0.1}"},
      {"balance.cfm", "balance: {cfm: 1.5}"},
      {"balance.cfm_contact", "balance: {cfm_contact: 2}"},
      {"balance.cfm_contact", "balance: {cfm_contact: -1.0e-6}"},
      {"balance.contact_rows", "balance: {contact_rows: sometimes}"},
      {"balance.joint_limit_rows", "balance: {joint_limit_rows: 7}"},
      {"balance.friction", "balance: {friction: high}"},
      {"balance.cfmm", "balance: {cfmm: 0.1}"},
      {"task_base_wrench", "task_base_wrench: sideways"},
      {"posture.projected", "posture: {projected: maybe}"},
      {"tasks[0].hold", "tasks: [{name: p, target: pelvis, hold: later, position: {kp: 1, kd: 1}}]"},
  };
  for (const auto& [key, yaml] : bad) {
    const std::string err = ErrorOf(std::string("controller:\n  ") + yaml + "\n");
    EXPECT_NE(err.find(key), std::string::npos) << yaml << " -> '" << err << "'";
    EXPECT_NE(err.find("t.yaml"), std::string::npos) << yaml << " -> '" << err << "'";
  }
  // An enum error lists what is allowed.
  const std::string e = ErrorOf("controller:\n  task_base_wrench: sideways\n");
  EXPECT_NE(e.find("sideways"), std::string::npos) << e;
  EXPECT_NE(e.find("contacts"), std::string::npos) << e;
  EXPECT_NE(e.find("none"), std::string::npos) << e;
}

// A programmatic configuration goes through Validate() (Create calls it) with the same
// ranges as the parser.
TEST(ContactRowsConfig, ValidateRejectsOutOfRangeBalanceValues) {
  struct Case {
    const char* key;
    void (*set)(BalanceConfig*);
  };
  const Case cases[] = {
      {"balance.cop_margin_m", [](BalanceConfig* b) { b->cop_margin_m = 0.2; }},
      {"balance.cop_margin_m", [](BalanceConfig* b) { b->cop_margin_m = -1e-3; }},
      {"balance.min_normal_N", [](BalanceConfig* b) { b->min_normal_N = -1.0; }},
      {"balance.friction", [](BalanceConfig* b) { b->friction = 0.0; }},
      {"balance.friction", [](BalanceConfig* b) { b->friction = std::nan(""); }},
      {"balance.joint_margin_rad", [](BalanceConfig* b) { b->joint_margin_rad = 0.7; }},
      {"balance.joint_activation_rad", [](BalanceConfig* b) { b->joint_activation_rad = -0.1; }},
      {"balance.joint_brake_time_s", [](BalanceConfig* b) { b->joint_brake_time_s = -0.1; }},
  };
  for (const Case& c : cases) {
    ControllerConfig cfg = StandConfig();
    cfg.source = "prog";
    c.set(&cfg.balance);
    try {
      Validate(cfg);
      ADD_FAILURE() << c.key << " accepted";
    } catch (const ConfigError& e) {
      EXPECT_NE(std::string(e.what()).find(c.key), std::string::npos) << e.what();
      EXPECT_NE(std::string(e.what()).find("prog"), std::string::npos) << e.what();
    }
  }
  EXPECT_NO_THROW(Validate(StandConfig()));
}

TEST(ContactRowsConfig, CopMarginThatLeavesNoSoleIsRejectedAtCreate) {
  const manikin::Model model = testing::MakeManikin(1.75, 70.0);
  const Eigen::Vector4d box = SoleBox(model, 0, 0.0);
  const double half = 0.5 * std::min(box[1] - box[0], box[3] - box[2]);
  ControllerConfig cfg = StandConfig();
  cfg.source = "c.yaml";
  cfg.balance.cop_margin_m = half + 1e-3;
  ASSERT_LE(cfg.balance.cop_margin_m, 0.1);  // within the key's range: only the sole rejects it
  try {
    Controller::Create(model, cfg);
    ADD_FAILURE() << "cop_margin_m " << cfg.balance.cop_margin_m << " accepted";
  } catch (const ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("balance.cop_margin_m"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("c.yaml"), std::string::npos) << e.what();
  }
  cfg.balance.cop_margin_m = half - 1e-3;
  EXPECT_NO_THROW(Controller::Create(model, cfg));
  cfg.balance.contact_rows = false;  // the margin is then unused
  cfg.balance.cop_margin_m = half + 1e-3;
  EXPECT_NO_THROW(Controller::Create(model, cfg));
}

}  // namespace
}  // namespace vh::controller
