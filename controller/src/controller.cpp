#include "vh/controller/controller.h"

#include <Eigen/Cholesky>
#include <algorithm>
#include <cmath>
#include <cstring>
#include <numeric>

#include "vh/controller/linalg.h"
#include "vh/controller/task_space.h"
#include "vh/manikin/dynamics.h"
#include "vh/manikin/model.h"
#include "vh/manikin/tree_inverse.h"

namespace vh::controller {

const char* ToString(StepStatus s) noexcept {
  switch (s) {
    case StepStatus::kOk: return "ok";
    case StepStatus::kBadInput: return "bad_input";
    case StepStatus::kNoSupport: return "no_support";
    case StepStatus::kLcpFailed: return "lcp_failed";
  }
  return "unknown";
}

namespace {
using Eigen::MatrixXd;
using Eigen::VectorXd;
using manikin::Role;

struct TaskRt {
  TaskConfig cfg;
  int link = -1;
  int foot = -1;       // 0 left, 1 right, -1 not a foot task
  int guide = -1;      // index into guides
  int rows = 0;        // 3 or 6
  bool realise_base = true;  // base part J_b^T F realised through the feet
  Target held;
  bool have_held = false;
};

constexpr int kFootRows = 10;

struct GuideRt {
  GuideConfig cfg;
  int task = -1;
  bool on = false;
  double ramp = 0.0;   // linear 0..1
};
}  // namespace

struct Controller::Impl {
  const manikin::Model& model;
  ControllerConfig cfg;
  manikin::Data data;
  int nv, nj;
  double h;

  std::vector<TaskRt> tasks;     // config order
  std::vector<int> order;        // tasks sorted by level (stable)
  std::vector<GuideRt> guides;
  std::vector<std::string> task_names;
  std::array<int, 2> sole_link{{-1, -1}};
  std::array<Eigen::Isometry3d, 2> X_link_sole;
  std::array<double, 2> rest_z{{0, 0}};
  // Stepping (stepping.h): support phases, the actor's contacts, placement and swing.
  SupportPhases phases;
  ActorContactEstimator actor_est;
  std::array<int, 2> foot_task{{-1, -1}};  // task of each foot (-1: none)
  int pelvis_task = -1;                    // a hold: true pelvis task follows the support
  std::array<bool, 2> contact{}, held{}, in_polygon{};
  std::array<bool, 2> actor_contact{{true, true}};
  std::array<FootPhase, 2> prev_phase{{FootPhase::kSupport, FootPhase::kSupport}};
  std::array<double, 2> last_fz{{0.0, 0.0}};       // predicted normal force sent last step
  std::array<Eigen::Vector3d, 2> swing_start, landing;
  std::array<double, 2> swing_yaw{{0.0, 0.0}};
  double leg_avatar = 0.0, hip_width = 0.2, scale = 1.0;
  bool have_origin = false;
  Eigen::Vector2d actor_origin = Eigen::Vector2d::Zero(), avatar_origin = Eigen::Vector2d::Zero();
  Eigen::Vector2d pelvis_ref = Eigen::Vector2d::Zero(), pelvis_offset = Eigen::Vector2d::Zero();
  Eigen::Vector2d pelvis_vel = Eigen::Vector2d::Zero();
  bool have_pelvis_ref = false;
  double floor_z = 0.0;
  std::array<int, kMaxTasks> level_eff{};  // task levels this step (swing feet: swing_level)
  std::array<Eigen::Vector4d, 2> sole_box;  // x_min, x_max, y_min, y_max in the sole frame
  std::array<std::array<Eigen::Vector3d, 4>, 2> sole_corners;  // sole frame
  std::array<Eigen::Isometry3d, 2> X_world_sole;  // this step's sole frames (after FK)
  std::array<int, 2> foot_block{{-1, -1}};  // row of the foot's 6 rows in Jc, -1 not held
  int exo_task = -1;
  std::vector<int> exo_dofs;
  VectorXd posture_ref, posture_kp, posture_kd;

  // Dynamics workspace.
  Eigen::LLT<MatrixXd> llt;
  manikin::TreeInverse tree;
  using RowMatrix = manikin::TreeInverse::RowMajorMatrix;
  bool dense_reference = false;  // UseDenseReference: M^-1 and A formed (tests)
  bool tree_ok = true;           // this step's M factored through the tree (else dense M^-1)
  RowMatrix Bsolve;              // nv x max(12, task rows): right-hand sides of M^-1 B
  MatrixXd JW, XJt;              // lean projector: J A (rows x nv), X J^T (12 x rows)
  VectorXd tmp_nc2, acol, ecol;  // ApplyA's X x; a column of A; its unit vector
  MatrixXd Minv, A, Jc, MinvJcT, Lc, X, Jtmp, J_all, Jd, Mlcp;
  VectorXd JcdotV, c, F_all, gamma_pass, gamma_hier, gamma_free, gvec, tau_free,
      tau_lcp, last_tau_lcp, gen, vdot, vdot_free, tmp_nv, qlcp, zlcp, wlcp, tmp_nc, lam0, gamma_low_pass,
      gamma_low_hier, tau_low, tau_shift, yact;
  MatrixXd RA, RAW, Gact;  // active rows of the first LCP pass, R_A W and R_A W R_A^T
  MatrixXd Gall;           // R W R^T of every row (each LCP solve takes its block)
  Eigen::VectorXi act;
  MatrixXd R;  // LCP rows in joint-torque space (max_lcp_rows x nj)
  MatrixXd RW;  // R W (W = lcp_weight)
  VectorXd lcp_weight;  // joint weights of the constraint torque: (effort limit / max)^2
  Eigen::Matrix<double, 6, 6> K6;
  Eigen::LLT<Eigen::Matrix<double, 6, 6>> llt6;
  int nc = 0;
  PriorityProjector projector;
  int max_lcp_rows = 0;  // support edges + 2 feet + 2 limits per joint
  LcpSolver lcp{1};
  LcpSolver dist_lcp{1};                     // StageDistribute: 2 kFootRows rows
  MatrixXd Tdist, TdistW;                    // nj x 6: joint torques of a unit internal wrench (/ W)
  int dist_failures = 0;
  std::array<int, kMaxTasks + 1> level_row_start{};
  std::array<int, kMaxTasks> task_row{};
  std::array<TaskWrench, kMaxTasks> wrenches{};
  double tank = 0.0;
  std::uint64_t lcp_failures = 0;
  std::array<Eigen::Vector2d, 2 * kMaxFootContactPoints> pts;

  Impl(const manikin::Model& m, const ControllerConfig& c)
      : model(m), cfg(c), data(m), nv(m.nv()), nj(m.nj()), h(c.step_s),
        phases(Timing(c.stepping)), actor_est(EstimatorParams(c.stepping)), llt(m.nv()), tree(m) {}

  static PhaseTiming Timing(const SteppingConfig& s) noexcept {
    PhaseTiming t;
    t.unload_s = s.unload_s;
    t.unload_max_s = s.unload_max_s;
    t.load_s = s.load_s;
    t.min_swing_s = s.min_swing_s;
    t.max_swing_s = s.max_swing_s;
    t.catch_after_s = s.catch_after_s;
    t.lift_force_N = s.lift_force_N;
    if (s.touchdown_fraction > 0) {  // the avatar's own swing (stepping.h PhaseTiming)
      t.touchdown_s = s.touchdown_fraction * s.swing_time_s;
      t.bounce_s = 0.05;
      t.swing_s = s.swing_time_s;
    }
    return t;
  }
  static ActorContactEstimator::Params EstimatorParams(const SteppingConfig& s) noexcept {
    ActorContactEstimator::Params p;
    p.lift_height_m = s.lift_height_m;
    p.hysteresis_m = s.land_height_m;
    p.off_speed_mps = s.off_speed_mps;
    p.on_speed_mps = s.on_speed_mps;
    p.dwell_s = s.dwell_s;
    return p;
  }

  Eigen::Vector2d SoleCentre(int f) const noexcept {
    const Eigen::Vector4d& b = sole_box[f];
    return (X_world_sole[f] * Eigen::Vector3d(0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3]), 0.0)).head<2>();
  }
  double SoleYaw(int f) const noexcept {
    const Eigen::Vector3d x = X_world_sole[f].linear().col(0);
    return std::atan2(x.y(), x.x());
  }

  // ---- workspace shared by the stages of one step (set in stage order) --------------------
  Eigen::Vector2d com_xy = Eigen::Vector2d::Zero();      // StageBalancePoint
  Eigen::Vector2d balance_xy = Eigen::Vector2d::Zero();  // CoM or capture point
  double omega = 3.0;                                    // sqrt(g / z) of the pendulum
  bool cp_rows = false;                                  // criterion capture_point
  double alpha = 1.0;                                    // StageTasks: passivity scale
  StepStatus status = StepStatus::kOk;                   // StageRealise, StageBalance
  SupportPolygon poly;                                   // StageBalance: support region
  SupportEllipse ell;
  bool ellipse = true, support_ok = false;
  Eigen::Vector3d jdv_com = Eigen::Vector3d::Zero();

  // ---- the stages (Controller::Step calls them in this order) -----------------------------
  // Validates the input, FK, CoM, J_com, M, b, the sole frames. false: bad input.
  bool StageModel(const RobotState& s, CommandOut* out) noexcept;
  // The balance point: CoM, pendulum height above the lowest sole in contact, capture point.
  void StageBalancePoint(const RobotState& s, Diagnostics& dg) noexcept;
  // The held feet's constraint: Jc, Jcdot v, A, c, the ground wrench map (X, lam0).
  void StageContacts(Diagnostics& dg) noexcept;
  // Guides' fades, the task stack by level, the posture, the passivity guard, compensation.
  void StageTasks(const RobotState& s, const TargetSet& targets, Diagnostics& dg) noexcept;
  // tau_free and tau_low: the generalized forces realised through the feet.
  void StageRealise() noexcept;
  // balance.distribute_feet_wrench: the pressure between and within two held soles (joint
  // torques that change the feet's wrenches and no acceleration) moved so that each foot
  // pushes, keeps its centre of pressure in its sole and its force in the friction pyramid.
  void StageDistribute(Diagnostics& dg) noexcept;
  // The balance LCP (CoM / capture-point, contact-wrench and joint-limit rows).
  void StageBalance(const RobotState& s, Diagnostics& dg) noexcept;
  // Clamp, the one-step prediction under the torques sent, foot wrenches, haptic feedback.
  void StageOutput(CommandOut* out) noexcept;

  // ---- products with the contact-consistent inverse inertia A = M^-1 - M^-1 Jc^T X ----------
  // (X = (Jc M^-1 Jc^T)^-1 Jc M^-1). Lean: A is never formed; M^-1 through the tree's factor
  // of M and the feet's nc columns. dense_reference: the dense A of StageContacts.
  // B <- M^-1 B (the columns of B).
  void MinvSolve(Eigen::Ref<RowMatrix> B) noexcept {
    if (tree_ok) {
      tree.SolveColumnsInPlace(B);
      return;
    }
    auto T = JW.topLeftCorner(B.cols(), nv);  // free here: JW is written after every use
    T.noalias() = B.transpose() * Minv;       // Minv symmetric
    B = T.transpose();
  }
  // out = A x (out and x distinct).
  void ApplyA(const VectorXd& x, VectorXd& out) noexcept {
    if (dense_reference) {
      out.noalias() = A * x;
      return;
    }
    out = x;
    if (tree_ok) tree.SolveInPlace(out);
    else out.noalias() = Minv * x;
    if (nc > 0) {
      auto t = tmp_nc2.head(nc);
      t.noalias() = X.topRows(nc) * x;
      out.noalias() -= MinvJcT.leftCols(nc) * t;
    }
  }
  // Column (= row) i of A, in acol.
  const VectorXd& AColumn(int i) noexcept {
    if (dense_reference) {
      acol = A.col(i);
    } else {
      ecol.setZero();
      ecol[i] = 1.0;
      ApplyA(ecol, acol);
    }
    return acol;
  }
  // JW.topRows(m) = J A for the m stacked task rows J (A symmetric: (A J^T)^T).
  void TaskRowsTimesA(const Eigen::Ref<const MatrixXd>& J) noexcept {
    const int m = static_cast<int>(J.rows());
    auto B = Bsolve.topLeftCorner(nv, m);
    B = J.transpose();
    MinvSolve(B);
    if (nc > 0) {
      auto T = XJt.topLeftCorner(nc, m);
      T.noalias() = X.topRows(nc) * J.transpose();
      B.noalias() -= MinvJcT.leftCols(nc) * T;
    }
    JW.topRows(m) = B.transpose();
  }

  // Feet-held acceleration under joint torques tau.
  void Accel(const VectorXd& tau, VectorXd& vdot) noexcept {
    gen.head<6>().setZero();
    gen.tail(nj) = tau;
    tmp_nv = gen - data.bias;
    ApplyA(tmp_nv, vdot);
    vdot += c;
  }
  // The balance point predicted over (tv, ta): the CoM, or its capture point
  // xi = x + xdot / omega with xdot predicted over ta (criterion capture_point).
  Eigen::Vector2d Predict(const VectorXd& vdot, double tv, double ta) const noexcept {
    const Eigen::Vector2d xd = data.com_velocity.head<2>();
    const Eigen::Vector2d xdd = data.J_com.topRows<2>() * vdot;
    Eigen::Vector2d p = com_xy + tv * xd + ta * ta * xdd + 0.5 * tv * tv * jdv_com.head<2>();
    if (cp_rows) p += (xd + ta * (xdd + jdv_com.head<2>())) / omega;
    return p;
  }
  // d(point)/d(xddot) over ta: the rows' coefficient on the CoM acceleration.
  double Kacc(double ta) const noexcept { return ta * ta + (cp_rows ? ta / omega : 0.0); }
  double DeltaAt(const Eigen::Vector2d& y) const noexcept { return ellipse ? ell.Delta(y) : poly.Margin(y); }

  // ---- stage: support phases and contacts -------------------------------------------------
  // Which feet are held this step (held), which carry the balance (in_polygon), and the
  // swing feet's targets. Stepping off: every foot physics reports in contact is held.
  void StageSupport(const RobotState& s, const TargetSet& targets, const Eigen::Vector2d& balance_xy,
                    Diagnostics& dg) noexcept;
  // The swing trajectory of foot f toward its landing spot, as the foot task's target.
  void SwingTarget(int f, TaskRt& t) noexcept;
  // A held pelvis target that follows the support (stepping on).
  // pelvis_xy: where the held frame is now (pelvis_follow_com).
  void FollowPelvis(TaskRt& t, const Eigen::Vector2d& com_xy, const Eigen::Vector2d& pelvis_xy) noexcept;
  // Task order by this step's levels (insertion sort: no allocation).
  void SortTasks() noexcept {
    for (std::size_t i = 0; i < tasks.size(); ++i) {
      const int ti = static_cast<int>(i);
      level_eff[i] = tasks[i].cfg.level;
      if (tasks[i].foot >= 0 && cfg.stepping.enabled && phases.phase(tasks[i].foot) == FootPhase::kSwing)
        level_eff[i] = cfg.stepping.swing_level;
      order[i] = ti;
    }
    for (std::size_t i = 1; i < order.size(); ++i) {
      const int o = order[i];
      std::size_t j = i;
      while (j > 0 && level_eff[order[j - 1]] > level_eff[o]) {
        order[j] = order[j - 1];
        --j;
      }
      order[j] = o;
    }
  }

  void Allocate() {
    const int max_rows = 6 * static_cast<int>(tasks.size()) + 1;
    Minv.setZero(nv, nv);
    A.setZero(nv, nv);
    Bsolve.setZero(nv, std::max(12, max_rows));
    JW.setZero(std::max(12, max_rows), nv);
    XJt.setZero(12, max_rows);
    tmp_nc2.setZero(12);
    acol.setZero(nv);
    ecol.setZero(nv);
    Jc.setZero(12, nv);
    MinvJcT.setZero(nv, 12);
    Lc.setZero(12, 12);
    X.setZero(12, nv);
    Jtmp.setZero(6, nv);
    J_all.setZero(max_rows, nv);
    Jd.setZero(kMaxSupportEdges, nv);
    max_lcp_rows = kMaxSupportEdges + 2 * kFootRows + 2 * nj;
    lcp = LcpSolver(max_lcp_rows);
    dist_lcp = LcpSolver(2 * kFootRows);
    Tdist.setZero(nj, 6);
    TdistW.setZero(nj, 6);
    R.setZero(max_lcp_rows, nj);
    RW.setZero(max_lcp_rows, nj);
    RA.setZero(max_lcp_rows, nj);
    RAW.setZero(max_lcp_rows, nj);
    Gall.setZero(max_lcp_rows, max_lcp_rows);
    Gact.setZero(max_lcp_rows, max_lcp_rows);
    yact.setZero(max_lcp_rows);
    act.setZero(max_lcp_rows);
    lcp_weight.setOnes(nj);
    {
      const auto& lim = model.effort_limits();
      const double emax = nj > 0 ? std::max(1e-9, lim.maxCoeff()) : 1.0;
      for (int i = 0; i < nj; ++i) {
        const double s = lim[i] > 0 ? lim[i] / emax : 1.0;
        lcp_weight[i] = s * s;
      }
    }
    Mlcp.setZero(max_lcp_rows, max_lcp_rows);
    JcdotV.setZero(12);
    tmp_nc.setZero(12);
    lam0.setZero(12);
    c.setZero(nv);
    F_all.setZero(max_rows);
    for (VectorXd* v : {&gamma_low_pass, &gamma_low_hier, &gamma_pass, &gamma_hier, &gamma_free, &gvec, &gen, &vdot, &vdot_free, &tmp_nv})
      v->setZero(nv);
    for (VectorXd* v : {&tau_free, &tau_lcp, &last_tau_lcp, &tau_low, &tau_shift}) v->setZero(nj);
    qlcp.setZero(max_lcp_rows);
    zlcp.setZero(max_lcp_rows);
    wlcp.setZero(max_lcp_rows);
    projector = PriorityProjector(max_rows, nv);
    tank = cfg.tank_initial_J;
  }

  // tau = Gamma_j - Jc_j^T f with Jc_b^T f = Gamma_b, f = W^-1 Jc_b (Jc_b^T W^-1 Jc_b)^-1 Gamma_b.
  void Realise(const VectorXd& gamma, VectorXd& tau) noexcept {
    tau = gamma.tail(nj);
    if (nc == 0) return;
    Eigen::Matrix<double, 6, 1> y = llt6.solve(gamma.head<6>());
    auto f = tmp_nc.head(nc);
    f.noalias() = Jc.topRows(nc).leftCols<6>() * y;
    const double L2 = cfg.moment_length_m * cfg.moment_length_m, Lz2 = MomentLengthYaw2();
    for (int k = 0; k < nc; k += 6) {
      f.segment<2>(k + 3) *= L2;
      f[k + 5] *= Lz2;
    }
    tau.noalias() -= Jc.topRows(nc).rightCols(nj).transpose() * f;
  }

  void PrepareRealisation() noexcept {
    if (nc == 0) return;
    const double L2 = cfg.moment_length_m * cfg.moment_length_m, Lz2 = MomentLengthYaw2();
    K6.setZero();
    for (int k = 0; k < nc; k += 6) {
      auto Jb = Jc.block<6, 6>(k, 0);
      K6.noalias() += Jb.topRows<3>().transpose() * Jb.topRows<3>();
      if (Lz2 == L2) {
        K6.noalias() += L2 * Jb.bottomRows<3>().transpose() * Jb.bottomRows<3>();
      } else {
        K6.noalias() += L2 * Jb.middleRows<2>(3).transpose() * Jb.middleRows<2>(3);
        K6.noalias() += Lz2 * Jb.row(5).transpose() * Jb.row(5);
      }
    }
    llt6.compute(K6);
  }

  // The realisation's weight on a foot's vertical (yaw) moment, 1/Lz^2 (the moments are
  // in world axes: Jc's angular rows; the soles are level while held).
  double MomentLengthYaw2() const noexcept {
    const double l = cfg.moment_length_yaw_m > 0 ? cfg.moment_length_yaw_m : cfg.moment_length_m;
    return l * l;
  }

  // The conditions of a held foot f on its sole-frame wrench (F, N), value a w + c0 >= 0:
  // F_z >= fz_min, the centre of pressure inside the sole shrunk by cop_margin_m (exact
  // rows, x0 F_z <= -N_y <= x1 F_z, ...), the friction pyramid and, in row 9, F_z <= fz_max.
  void FootRows(int f, double fz_min, double fz_max, Eigen::Matrix<double, kFootRows, 6>& a,
                Eigen::Matrix<double, kFootRows, 1>& c0) const noexcept {
    const double mu = cfg.balance.friction, cm = cfg.balance.cop_margin_m;
    const Eigen::Vector4d& bx = sole_box[f];
    const double x0 = bx[0] + cm, x1 = bx[1] - cm, y0 = bx[2] + cm, y1 = bx[3] - cm;
    a.setZero();
    c0.setZero();
    a(0, 2) = 1.0;  c0[0] = -fz_min;                      // F_z >= min_normal
    a(1, 2) = x1;  a(1, 4) = 1.0;                         // cop_x <= x1:  x1 F_z + N_y >= 0
    a(2, 2) = -x0; a(2, 4) = -1.0;                        // cop_x >= x0: -x0 F_z - N_y >= 0
    a(3, 2) = y1;  a(3, 3) = -1.0;                        // cop_y <= y1:  y1 F_z - N_x >= 0
    a(4, 2) = -y0; a(4, 3) = 1.0;                         // cop_y >= y0:  N_x - y0 F_z >= 0
    a(5, 2) = mu;  a(5, 0) = -1.0;                        // |F_x| <= mu F_z
    a(6, 2) = mu;  a(6, 0) = 1.0;
    a(7, 2) = mu;  a(7, 1) = -1.0;                        // |F_y| <= mu F_z
    a(8, 2) = mu;  a(8, 1) = 1.0;
    a(9, 2) = -1.0; c0[9] = fz_max;                       // F_z <= fz_max
  }

  // Appends the xy of foot f's sole corners (after FK) to pts. The support region comes
  // from the geometry of the soles in contact, not from the contact points: those
  // flicker between 3 and 4 per foot as contact forces vanish at a corner, and a support
  // that changes shape every step jolts the balance rows.
  void SoleCorners(int f, int* n) noexcept {
    const Eigen::Isometry3d& X = X_world_sole[f];
    for (const auto& c : sole_corners[f]) {
      if (*n >= kMaxSupportPoints) return;
      pts[(*n)++] = (X * c).head<2>();
    }
  }

  FrameState TaskFrame(const TaskRt& t, const VectorXd& v) noexcept {
    FrameState x;
    const Eigen::Isometry3d X_w = data.X_world_link[t.link] * t.cfg.X_link_task;
    x.p = X_w.translation();
    x.R = X_w.linear();
    manikin::PointJacobian(model, data, t.link, t.cfg.X_link_task.translation(), Jtmp);
    x.v.noalias() = Jtmp.topRows<3>() * v;
    x.w.noalias() = Jtmp.bottomRows<3>() * v;
    return x;
  }

  FrameState TargetFrame(const TaskRt& t) const noexcept {
    FrameState g;
    const Target& tg = t.held;
    if (t.cfg.offset_target) {
      const Eigen::Isometry3d X = tg.X_world * t.cfg.X_link_task;
      g.p = X.translation();
      g.R = X.linear();
      g.v = tg.linear_velocity + tg.angular_velocity.cross(g.p - tg.X_world.translation());
    } else {
      g.p = tg.X_world.translation();
      g.R = tg.X_world.linear();
      g.v = tg.linear_velocity;
    }
    g.w = tg.angular_velocity;
    return g;
  }
};

void Controller::Impl::StageSupport(const RobotState& s, const TargetSet& targets,
                                    const Eigen::Vector2d& bxy, Diagnostics& dg) noexcept {
  const SteppingConfig& st = cfg.stepping;
  for (int f = 0; f < 2; ++f) contact[f] = s.feet[f].num_points > 0 && sole_link[f] >= 0;
  if (!st.enabled) {
    for (int f = 0; f < 2; ++f) {
      held[f] = in_polygon[f] = contact[f];
      FootPhaseDiagnostics& fd = dg.feet[f];
      fd = FootPhaseDiagnostics{};
      fd.landing_target = X_world_sole[f].translation();
    }
    return;
  }
  // The actor's contacts: the source's schedule, else estimated from the foot targets.
  const Target& lf = targets[TargetRole::kLeftFoot];
  const Target& rf = targets[TargetRole::kRightFoot];
  if (targets.contacts.valid) {
    actor_contact = targets.contacts.in_contact;
  } else if (lf.valid && rf.valid) {
    const std::array<double, 2> z{{lf.X_world.translation().z(), rf.X_world.translation().z()}};
    const std::array<double, 2> sp{{lf.linear_velocity.head<2>().norm(), rf.linear_velocity.head<2>().norm()}};
    actor_contact = actor_est.Update(z, sp, h);
  }
  // The actor's start and the leg-length ratio, once, at the first step with foot targets.
  if (!have_origin && lf.valid && rf.valid) {
    actor_origin = 0.5 * (lf.X_world.translation().head<2>() + rf.X_world.translation().head<2>());
    avatar_origin = 0.5 * (SoleCentre(0) + SoleCentre(1));
    scale = st.scale;
    if (!(scale > 0)) {
      scale = 1.0;
      const Target& pv = targets[TargetRole::kPelvis];
      const double la = pv.X_world.translation().z() - 0.5 * (lf.X_world.translation().z() + rf.X_world.translation().z());
      if (pv.valid && leg_avatar > 0 && la > 0.1) scale = std::clamp(leg_avatar / la, 0.2, 5.0);
    }
    have_origin = true;
  }
  PhaseInput in;
  in.actor_contact = actor_contact;
  in.contact = contact;
  for (int f = 0; f < 2; ++f) {
    in.normal_force_N[f] = last_fz[f];
    if (!contact[f]) continue;
    int n = 0;
    SoleCorners(f, &n);
    const SupportPolygon sole = ConvexSupportPolygon(pts.data(), n, st.single_support_margin_m);
    in.can_carry[f] = sole.valid() && sole.Margin(bxy) > 0.0;
  }
  phases.Update(in, h);
  for (int f = 0; f < 2; ++f) {
    const FootPhase p = phases.phase(f);
    if (p == FootPhase::kSwing && prev_phase[f] != FootPhase::kSwing) {
      swing_start[f] = X_world_sole[f].translation();
      swing_yaw[f] = SoleYaw(f);
    }
    prev_phase[f] = p;
    held[f] = contact[f] && phases.Supports(f);
    // A leaving foot stays in the balance's support until its force bound starts ramping
    // down (the pelvis first brings the balance point over the other sole), so the support
    // region never jumps away from the balance point.
    const bool leaving = p == FootPhase::kSwing || (p == FootPhase::kUnloading && phases.foot(f).load < 1.0);
    in_polygon[f] = held[f] && !leaving;
  }
  if (!in_polygon[0] && !in_polygon[1]) in_polygon = held;  // never an empty support
  // Landing spots of the leaving feet (the placement rule), else where the foot is.
  PlacementLimits lim;
  lim.max_forward_m = st.max_forward_m;
  lim.max_backward_m = st.max_backward_m;
  lim.min_width_m = st.min_width_m > 0 ? st.min_width_m : std::max(0.05, hip_width - 0.02);
  lim.max_width_m = st.max_width_m > 0 ? st.max_width_m : std::max(lim.min_width_m, 2.0 * hip_width);
  for (int f = 0; f < 2; ++f) {
    const Target& af = f == 0 ? lf : rf;
    if (phases.Leaving(f) && have_origin && af.valid) {
      PlacementInput pi;
      pi.actor_foot = af.X_world.translation().head<2>();
      pi.actor_origin = actor_origin;
      pi.avatar_origin = avatar_origin;
      pi.scale = scale;
      pi.stance = SoleCentre(1 - f);
      pi.stance_yaw = SoleYaw(1 - f);
      pi.side = f == 0 ? 1 : -1;
      pi.use_capture_point = st.use_capture_point;
      pi.capture_point = dg.capture_point_xy;
      const Eigen::Vector2d xy = PlaceFoot(pi, lim);
      // The placement is for the sole's centre; the swing trajectory moves the sole origin.
      const Eigen::Vector2d off = SoleCentre(f) - X_world_sole[f].translation().head<2>();
      landing[f] << xy - off, X_world_sole[1 - f].translation().z();
    } else if (!phases.Leaving(f)) {
      landing[f] = X_world_sole[f].translation();
    }
    FootPhaseDiagnostics& fd = dg.feet[f];
    const auto& ft = phases.foot(f);
    fd.phase = ft.phase;
    fd.load_ratio = ft.load;
    fd.landing_target = landing[f];
    fd.lift_offs = ft.lift_offs;
    fd.touch_downs = ft.touch_downs;
    fd.refused_lift_offs = ft.refused;
    fd.catch_steps = ft.catches;
    fd.actor_contact = actor_contact[f];
  }
  dg.stepping_scale = scale;
}

void Controller::Impl::SwingTarget(int f, TaskRt& t) noexcept {
  const SteppingConfig& st = cfg.stepping;
  const double T = st.swing_time_s;
  const double u = std::min(1.0, phases.foot(f).time_s / T);
  const double sm = u * u * (3.0 - 2.0 * u), dsm = u < 1.0 ? 6.0 * u * (1.0 - u) / T : 0.0;
  const Eigen::Vector3d d = landing[f] - swing_start[f];
  const double z0 = landing[f].z();
  Eigen::Vector3d p;
  p.head<2>() = swing_start[f].head<2>() + sm * d.head<2>();
  // Clearance over the swing, from the lift-off height down to the stance sole's height
  // and 1 cm below it at the end, so the foot reaches the ground.
  p.z() = swing_start[f].z() + sm * (z0 - 0.01 - swing_start[f].z()) + st.swing_height_m * std::sin(M_PI * u);
  Eigen::Vector3d vel;
  vel.head<2>() = dsm * d.head<2>();
  vel.z() = dsm * (z0 - 0.01 - swing_start[f].z()) + (u < 1.0 ? st.swing_height_m * M_PI / T * std::cos(M_PI * u) : 0.0);
  const double late = phases.foot(f).time_s - T;
  if (late > 0.0 && (st.touchdown_fraction > 0.0 || st.descend_always)) {
    // Past the planned swing and still in the air: the target keeps going down until the
    // foot touches (a floor lower than the stance sole, a foot held up by its task).
    p.z() -= st.descend_mps * late;
    vel.z() = -st.descend_mps;
  }
  Eigen::Isometry3d X_sole = Eigen::Isometry3d::Identity();
  X_sole.linear() = Eigen::AngleAxisd(swing_yaw[f], Eigen::Vector3d::UnitZ()).toRotationMatrix();
  X_sole.translation() = p;
  const Eigen::Isometry3d X_link = X_sole * X_link_sole[f].inverse();
  t.held.valid = true;
  t.held.X_world = t.cfg.offset_target ? X_link : X_link * t.cfg.X_link_task;
  t.held.linear_velocity = vel;
  t.held.angular_velocity.setZero();
  t.have_held = true;
}

void Controller::Impl::FollowPelvis(TaskRt& t, const Eigen::Vector2d& com_xy, const Eigen::Vector2d& pelvis_xy) noexcept {
  if (!have_pelvis_ref) {
    pelvis_ref = com_xy;
    pelvis_offset = t.held.X_world.translation().head<2>() - com_xy;
    have_pelvis_ref = true;
  }
  Eigen::Vector2d goal = pelvis_ref;
  if (phases.Leaving(0) && held[1]) goal = SoleCentre(1);
  else if (phases.Leaving(1) && held[0]) goal = SoleCentre(0);
  else if (in_polygon[0] && in_polygon[1]) goal = 0.5 * (SoleCentre(0) + SoleCentre(1));
  else if (in_polygon[0]) goal = SoleCentre(0);
  else if (in_polygon[1]) goal = SoleCentre(1);
  const double vmax = cfg.stepping.pelvis_follow_mps, amax = cfg.stepping.pelvis_follow_accel_mps2;
  Eigen::Vector2d step = goal - pelvis_ref;
  if (amax > 0.0) {
    // Trapezoidal: toward the goal at the speed from which it can still brake to a stop
    // there, the velocity changing by at most amax h per step.
    const double e = step.norm(), ah = amax * h;
    if (e <= ah * h || e <= pelvis_vel.norm() * h) {
      // The goal is within this step: arrive and stop (on the braking profile below, the
      // speed there is a few amax h, a stop of a few mm/s).
      pelvis_vel.setZero();
    } else {
      // The fastest speed that still stops within e in steps of h braking at amax:
      // e = v^2 / (2 amax) + v h / 2 (the continuous sqrt(2 amax e) overshoots by a step).
      const double v_stop = ah * (std::sqrt(0.25 + 2.0 * e / (ah * h)) - 0.5);
      Eigen::Vector2d dv = step * (std::min(vmax, v_stop) / e) - pelvis_vel;
      const double dn = dv.norm();
      if (dn > ah) dv *= ah / dn;
      pelvis_vel += dv;
      const Eigen::Vector2d to_goal = step;
      step = pelvis_vel * h;
      if (step.dot(to_goal) > e * e) {  // never past the goal
        step = to_goal;
        pelvis_vel = step / h;
      }
    }
  } else {
    const double mx = vmax * h, n = step.norm();
    if (n > mx) step *= mx / n;
    pelvis_vel = step / h;
  }
  pelvis_ref += step;
  // The held target: the reference moved by the held frame's offset from the CoM, at the
  // start (following the pelvis) or now (following the CoM).
  t.held.X_world.translation().head<2>() =
      cfg.stepping.pelvis_follow_com ? Eigen::Vector2d(pelvis_xy + pelvis_ref - com_xy) : Eigen::Vector2d(pelvis_ref + pelvis_offset);
  t.held.linear_velocity.head<2>() = pelvis_vel;
}

Controller::Controller(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Controller::~Controller() = default;

std::unique_ptr<Controller> Controller::Create(const manikin::Model& model,
                                               const ControllerConfig& config) {
  Validate(config);
  auto im = std::make_unique<Impl>(model, config);
  const std::string& src = config.source;
  auto resolve_link = [&](const std::string& name, const std::string& what) {
    int l = model.LinkIndex(name);
    if (l < 0) {
      for (int r = 0; r < manikin::kNumRoles; ++r) {
        if (name == manikin::RoleName(static_cast<Role>(r))) l = model.RoleLink(static_cast<Role>(r));
      }
    }
    if (l < 0) throw ConfigError(src + ": " + what + ": unknown link or role '" + name + "'");
    return l;
  };
  // Feet.
  const Role feet[2] = {Role::kLeftFoot, Role::kRightFoot};
  const VectorXd q0 = model.NeutralConfiguration();
  manikin::ForwardKinematics(model, im->data, q0);
  for (int f = 0; f < 2; ++f) {
    const auto& sole = model.Foot(feet[f]);
    im->sole_link[f] = sole.link;
    im->X_link_sole[f] = sole.X_link_sole;
    if (sole.link >= 0) im->rest_z[f] = im->data.X_world_link[sole.link].translation().z();
    Eigen::Vector4d box(1e300, -1e300, 1e300, -1e300);
    for (const auto& c : sole.corners_sole) {
      box[0] = std::min(box[0], c.x());
      box[1] = std::max(box[1], c.x());
      box[2] = std::min(box[2], c.y());
      box[3] = std::max(box[3], c.y());
    }
    const double m = config.balance.cop_margin_m;
    if (sole.link >= 0 && config.balance.contact_rows && (box[1] - box[0] <= 2 * m || box[3] - box[2] <= 2 * m))
      throw ConfigError(src + ": balance.cop_margin_m: " + std::to_string(m) + " m leaves no room in the " +
                        (f == 0 ? "left" : "right") + " sole");
    im->sole_box[f] = box;
    im->sole_corners[f] = sole.corners_sole;
  }
  // Gain limits from the effective inertias at the neutral pose (see config.h).
  manikin::ComputeAll(model, im->data, q0, VectorXd::Zero(model.nv()));
  const MatrixXd Minv0 = im->data.M.inverse();
  const double h = config.step_s;
  auto limit = [&](double* k, double* d, double m_eff) {
    if (config.stiffness_limit > 0) *k = std::min(*k, config.stiffness_limit * m_eff / (h * h));
    if (config.damping_limit > 0) *d = std::min(*d, config.damping_limit * m_eff / h);
  };
  std::vector<double> task_min_mass;
  for (const auto& t0 : config.tasks) {
    TaskRt rt;
    rt.cfg = t0;
    const TaskConfig& t = rt.cfg;
    rt.link = resolve_link(t.link, "tasks." + t.name + ".link");
    {
      MatrixXd J(6, model.nv());
      manikin::PointJacobian(model, im->data, rt.link, t.X_link_task.translation(), J);
      const MatrixXd Li = J * Minv0 * J.transpose();
      double mmin = 1e300;
      for (int a = 0; a < 3; ++a) {
        const double mp = 1.0 / std::max(Li(a, a), 1e-300), mr = 1.0 / std::max(Li(3 + a, 3 + a), 1e-300);
        limit(&rt.cfg.pos.kp[a], &rt.cfg.pos.kd[a], mp);
        limit(&rt.cfg.rot.kp[a], &rt.cfg.rot.kd[a], mr);
        mmin = std::min(mmin, mp);
      }
      task_min_mass.push_back(mmin);
    }
    rt.rows = (t.position ? 3 : 0) + (t.orientation ? 3 : 0);
    for (int f = 0; f < 2; ++f) {
      if (rt.link == im->sole_link[f] &&
          (t.target == TargetRole::kLeftFoot || t.target == TargetRole::kRightFoot)) {
        rt.foot = f;
      }
    }
    rt.realise_base = config.task_base_wrench == ControllerConfig::TaskBaseWrench::kContacts ||
                      t.target == TargetRole::kPelvis || t.target == TargetRole::kTorso ||
                      t.target == TargetRole::kLeftFoot || t.target == TargetRole::kRightFoot;
    im->tasks.push_back(rt);
    im->task_names.push_back(t.name);
  }
  if (im->tasks.size() > static_cast<std::size_t>(kMaxTasks)) throw ConfigError(src + ": tasks: at most 16");
  // Stepping: the feet's and the held pelvis's tasks, the avatar's leg length (pelvis above
  // the feet's links at the neutral pose: the actor's is the pelvis target above the foot
  // targets) and its hip width (the soles' centres apart).
  for (std::size_t i = 0; i < im->tasks.size(); ++i) {
    const TaskRt& t = im->tasks[i];
    if (t.foot >= 0 && im->foot_task[t.foot] < 0) im->foot_task[t.foot] = static_cast<int>(i);
    if (t.cfg.target == TargetRole::kPelvis && t.cfg.hold && t.cfg.position && im->pelvis_task < 0)
      im->pelvis_task = static_cast<int>(i);
  }
  if (config.stepping.enabled) {
    for (int f = 0; f < 2; ++f)
      if (im->foot_task[f] < 0)
        throw ConfigError(src + ": stepping.enabled: needs a task on the " + std::string(f == 0 ? "left" : "right") +
                          "_foot link with target " + (f == 0 ? "left_foot" : "right_foot"));
  }
  {
    const int pl = model.RoleLink(Role::kPelvis);
    if (pl >= 0 && im->sole_link[0] >= 0 && im->sole_link[1] >= 0) {
      im->leg_avatar = im->data.X_world_link[pl].translation().z() -
                       0.5 * (im->data.X_world_link[im->sole_link[0]].translation().z() +
                              im->data.X_world_link[im->sole_link[1]].translation().z());
      for (int f = 0; f < 2; ++f) im->X_world_sole[f] = im->data.X_world_link[im->sole_link[f]] * im->X_link_sole[f];
      im->hip_width = std::abs(im->SoleCentre(0).y() - im->SoleCentre(1).y());
    }
  }
  for (const auto& g : config.guides) {
    GuideRt rt;
    rt.cfg = g;
    for (std::size_t i = 0; i < im->tasks.size(); ++i)
      if (im->tasks[i].cfg.name == g.task) rt.task = static_cast<int>(i);
    TaskRt& t = im->tasks[rt.task];
    if (t.guide >= 0)
      throw ConfigError(src + ": guides." + g.name + ": task '" + g.task + "' already has a guide");
    if (g.position != GuideConfig::Position::kNone && !t.cfg.position)
      throw ConfigError(src + ": guides." + g.name + ": position guide on task '" + g.task + "' without position");
    if (g.orientation != GuideConfig::Orientation::kNone && !t.cfg.orientation)
      throw ConfigError(src + ": guides." + g.name + ": orientation guide on task '" + g.task + "' without orientation");
    t.guide = static_cast<int>(im->guides.size());
    limit(&rt.cfg.kp_pos, &rt.cfg.kd_pos, task_min_mass[rt.task]);
    {
      MatrixXd J(6, model.nv());
      manikin::PointJacobian(model, im->data, t.link, t.cfg.X_link_task.translation(), J);
      const MatrixXd Li = J.bottomRows<3>() * Minv0 * J.bottomRows<3>().transpose();
      limit(&rt.cfg.kp_rot, &rt.cfg.kd_rot, 1.0 / Li.diagonal().maxCoeff());
    }
    rt.on = g.active;
    rt.ramp = g.active ? 1.0 : 0.0;
    im->guides.push_back(rt);
  }
  im->order.resize(im->tasks.size());
  std::iota(im->order.begin(), im->order.end(), 0);
  std::stable_sort(im->order.begin(), im->order.end(), [&](int a, int b) {
    return im->tasks[a].cfg.level < im->tasks[b].cfg.level;
  });
  // Posture.
  const int nj = model.nj();
  im->posture_ref = q0.tail(nj);
  if (!config.posture.reference.empty()) {
    if (static_cast<int>(config.posture.reference.size()) != nj)
      throw ConfigError(src + ": posture.reference: " + std::to_string(config.posture.reference.size()) +
                        " values, the model has " + std::to_string(nj) + " joints");
    for (int i = 0; i < nj; ++i) im->posture_ref[i] = config.posture.reference[i];
  }
  const double emax = nj > 0 ? std::max(1e-9, model.effort_limits().maxCoeff()) : 1.0;
  im->posture_kp.setZero(nj);
  im->posture_kd.setZero(nj);
  for (int i = 0; i < nj; ++i) {
    const double s = model.effort_limits()[i] > 0 ? model.effort_limits()[i] / emax : 1.0;
    im->posture_kp[i] = config.posture.enabled ? config.posture.kp * s : 0.0;
    im->posture_kd[i] = config.posture.enabled ? config.posture.kd * s : 0.0;
    limit(&im->posture_kp[i], &im->posture_kd[i], 1.0 / Minv0(6 + i, 6 + i));
  }
  // Exo mapping.
  if (!config.exo.task.empty()) {
    for (std::size_t i = 0; i < im->tasks.size(); ++i)
      if (im->tasks[i].cfg.name == config.exo.task) im->exo_task = static_cast<int>(i);
    for (const auto& j : config.exo.joints) {
      const int d = model.JointIndex(j);
      if (d < 0) throw ConfigError(src + ": exo.joints: unknown joint '" + j + "'");
      im->exo_dofs.push_back(d);
    }
  }
  im->Allocate();
  return std::unique_ptr<Controller>(new Controller(std::move(im)));
}

CommandOut Controller::MakeCommand() const {
  CommandOut out;
  out.tau.setZero(impl_->nj);
  out.generalized.setZero(impl_->nv);
  out.wanted.setZero(impl_->nv);
  out.exo_torque.setZero(static_cast<int>(impl_->exo_dofs.size()));
  return out;
}

const ControllerConfig& Controller::config() const noexcept { return impl_->cfg; }
const manikin::Model& Controller::model() const noexcept { return impl_->model; }
int Controller::num_tasks() const noexcept { return static_cast<int>(impl_->tasks.size()); }
const std::string& Controller::task_name(int i) const noexcept { return impl_->task_names[i]; }
TargetRole Controller::task_target(int i) const noexcept { return impl_->tasks[i].cfg.target; }
int Controller::guide_index(const std::string& name) const noexcept {
  for (std::size_t i = 0; i < impl_->guides.size(); ++i)
    if (impl_->guides[i].cfg.name == name) return static_cast<int>(i);
  return -1;
}

bool Controller::SetGuideActive(const char* name, bool active) noexcept {
  for (auto& g : impl_->guides) {
    if (std::strcmp(g.cfg.name.c_str(), name) == 0) {
      g.on = active;
      return true;
    }
  }
  return false;
}

void Controller::UseDenseReference(bool on) noexcept { impl_->dense_reference = on; }

void Controller::Reset() noexcept {
  auto& im = *impl_;
  for (auto& g : im.guides) {
    g.on = g.cfg.active;
    g.ramp = g.on ? 1.0 : 0.0;
  }
  for (auto& t : im.tasks) t.have_held = false;
  im.phases.Reset();
  im.actor_est.Reset();
  im.actor_contact = {true, true};
  im.prev_phase = {FootPhase::kSupport, FootPhase::kSupport};
  im.last_fz = {0.0, 0.0};
  im.have_origin = false;
  im.have_pelvis_ref = false;
  im.pelvis_vel.setZero();
  im.tank = im.cfg.tank_initial_J;
  im.last_tau_lcp.setZero();
  im.lcp_failures = 0;
  im.dist_failures = 0;
}

// ---- the stages of one step (Controller::Step), over the workspace of Impl ----------------

bool Controller::Impl::StageModel(const RobotState& s, CommandOut* out) noexcept {
  Impl& im = *this;
  auto& data = im.data;
  out->tau.setZero();
  out->generalized.setZero();
  if (s.q.size() != im.model.nq() || s.v.size() != nv || out->tau.size() != nj ||
      out->generalized.size() != nv || !s.q.allFinite() || !s.v.allFinite()) {
    return false;
  }
  manikin::ComputeAll(im.model, data, s.q, s.v);
  for (int f = 0; f < 2; ++f)
    if (im.sole_link[f] >= 0) im.X_world_sole[f] = data.X_world_link[im.sole_link[f]] * im.X_link_sole[f];
  return true;
}

void Controller::Impl::StageBalancePoint(const RobotState& s, Diagnostics& dg) noexcept {
  Impl& im = *this;
  const auto& cfg = im.cfg;
  auto& data = im.data;
  // ---- stage: support phases and contacts --------------------------------------------
  im.com_xy = data.com.head<2>();
  const Eigen::Vector2d& com_xy = im.com_xy;
  // Height of the linear inverted pendulum: the CoM above the lowest sole in contact.
  {
    double zf = 1e300;
    for (int f = 0; f < 2; ++f)
      if (s.feet[f].num_points > 0 && im.sole_link[f] >= 0) zf = std::min(zf, im.X_world_sole[f].translation().z());
    if (zf > 1e299) zf = std::min(im.X_world_sole[0].translation().z(), im.X_world_sole[1].translation().z());
    im.floor_z = zf;
  }
  im.omega = PendulumOmega(data.com.z() - im.floor_z);
  im.cp_rows = cfg.balance.criterion == BalanceConfig::Criterion::kCapturePoint;
  dg.balance_criterion = im.cp_rows ? 1 : 0;
  dg.capture_point_xy = CapturePoint(com_xy, data.com_velocity.head<2>(), im.omega);
  im.balance_xy = im.cp_rows ? dg.capture_point_xy : com_xy;
}

void Controller::Impl::StageContacts(Diagnostics& dg) noexcept {
  Impl& im = *this;
  const auto& cfg = im.cfg;
  auto& data = im.data;
  std::array<bool, 2>& held = im.held;
  im.nc = 0;
  for (int f = 0; f < 2; ++f) {
    im.foot_block[f] = held[f] ? im.nc : -1;
    dg.foot_support[f] = held[f];
    dg.foot_swing[f] = cfg.stepping.enabled && im.phases.phase(f) == FootPhase::kSwing;
    if (!held[f]) continue;
    manikin::PointJacobian(im.model, data, im.sole_link[f], im.X_link_sole[f].translation(),
                           im.Jc.middleRows<6>(im.nc));
    Eigen::Matrix<double, 6, 1> jdv;
    manikin::PointJdotV(im.model, data, im.sole_link[f], im.X_link_sole[f].translation(), jdv);
    im.JcdotV.segment<6>(im.nc) = jdv;
    im.nc += 6;
  }
  const int nc = im.nc;

  // ---- contact-consistent inverse inertia A and drift c -----------------------------------
  // M = L^T D L through the tree (manikin::TreeInverse: no fill-in). Lean: M^-1 and A are
  // never formed; M^-1 Jc^T is nc tree solves (ApplyA and TaskRowsTimesA do the rest). A
  // dense M^-1 only if a pivot is not positive, or for the dense reference.
  im.tree_ok = im.tree.Factor(data.M);
  if (!im.tree_ok) {
    im.llt.compute(data.M);
    im.Minv.setIdentity();
    im.llt.solveInPlace(im.Minv);
  } else if (im.dense_reference) {
    im.tree.Inverse(im.Minv);
  }
  if (im.dense_reference) im.A = im.Minv;
  im.c.setZero();
  if (nc > 0) {
    auto MJ = im.MinvJcT.leftCols(nc);
    if (im.dense_reference) {
      MJ.noalias() = im.Minv * im.Jc.topRows(nc).transpose();
    } else {
      auto B = im.Bsolve.topLeftCorner(nv, nc);
      B = im.Jc.topRows(nc).transpose();
      im.MinvSolve(B);
      MJ = B;
    }
    auto Lc = im.Lc.topLeftCorner(nc, nc);
    Lc.noalias() = im.Jc.topRows(nc) * MJ;
    DampedCholesky(Lc, cfg.damping, Lc.diagonal().maxCoeff());
    auto X = im.X.topRows(nc);
    X = MJ.transpose();
    Lc.triangularView<Eigen::Lower>().solveInPlace(X);
    Lc.transpose().triangularView<Eigen::Upper>().solveInPlace(X);
    if (im.dense_reference) im.A.noalias() -= MJ * X;
    auto y = im.tmp_nc.head(nc);
    y = im.JcdotV.head(nc);
    Lc.triangularView<Eigen::Lower>().solveInPlace(y);
    Lc.transpose().triangularView<Eigen::Upper>().solveInPlace(y);
    im.c.noalias() = -MJ * y;
    // Ground wrench under joint torques tau (feet held): lambda = lam0 - X_j tau, with
    // lam0 = X b - (Jc M^-1 Jc^T)^-1 Jcdot v (M vdot + b = S^T tau + Jc^T lambda).
    im.lam0.head(nc).noalias() = X * data.bias;
    im.lam0.head(nc) -= y;
  }
  im.PrepareRealisation();
}

void Controller::Impl::StageTasks(const RobotState& s, const TargetSet& targets, Diagnostics& dg) noexcept {
  Impl& im = *this;
  const auto& cfg = im.cfg;
  auto& data = im.data;
  const VectorXd& v = s.v;
  const Eigen::Vector2d& com_xy = im.com_xy;
  std::array<bool, 2>& held = im.held;
  // ---- guides' fades ------------------------------------------------------------------------
  for (auto& g : im.guides) {
    const double rate = g.cfg.fade_s > 0 ? h / g.cfg.fade_s : 1.0;
    g.ramp = std::clamp(g.ramp + (g.on ? rate : -rate), 0.0, 1.0);
  }

  // ---- tasks, stacked by level --------------------------------------------------------------
  int rows = 0;
  int num_levels = 0;
  int prev_level = -1;
  double energy = 0.0, dissipation = 0.0;
  im.gamma_pass.setZero();
  dg.num_tasks = static_cast<int>(im.tasks.size());
  std::array<int, kMaxTasks> level_of_task{};
  if (cfg.stepping.enabled) im.SortTasks();
  else
    for (std::size_t i = 0; i < im.tasks.size(); ++i) im.level_eff[i] = im.tasks[i].cfg.level;
  for (int oi = 0; oi < static_cast<int>(im.order.size()); ++oi) {
    const int ti = im.order[oi];
    TaskRt& t = im.tasks[ti];
    TaskDiagnostics& td = dg.tasks[ti];
    td = TaskDiagnostics{};
    im.task_row[ti] = -1;
    if (t.foot >= 0 && held[t.foot]) continue;  // a held foot is a constraint, not a task
    // Target: hold the last valid one (or the current pose at the first step).
    const Target& in = targets[t.cfg.target];
    const FrameState x = im.TaskFrame(t, v);
    if (in.valid && !t.cfg.hold) {
      t.held = in;
      t.have_held = true;
    } else if (!t.have_held) {
      t.held.valid = true;
      t.held.X_world = data.X_world_link[t.link];
      if (!t.cfg.offset_target) t.held.X_world = t.held.X_world * t.cfg.X_link_task;
      t.held.linear_velocity.setZero();
      t.held.angular_velocity.setZero();
      t.have_held = true;
    }
    if (cfg.stepping.enabled) {
      if (t.foot >= 0 && im.phases.phase(t.foot) == FootPhase::kSwing) im.SwingTarget(t.foot, t);
      if (ti == im.pelvis_task && cfg.stepping.pelvis_follow_mps > 0) {
        // The held frame now: the link (targets offset by X_link_task) or the task frame.
        const Eigen::Vector3d& now = t.cfg.offset_target ? data.X_world_link[t.link].translation() : x.p;
        im.FollowPelvis(t, com_xy, now.head<2>());
        dg.pelvis_follow_ref_xy = im.pelvis_ref;
        dg.pelvis_follow_velocity_xy = im.pelvis_vel;
      }
    }
    const FrameState tg = im.TargetFrame(t);
    TaskWrench w = EvaluateTask(t.cfg, x, tg);
    td.position_error_m = w.position_error_m;
    td.orientation_error_rad = w.angle_error_rad;
    if (t.guide >= 0) {
      GuideRt& g = im.guides[t.guide];
      const double b = SmoothStep(g.ramp);
      GuideDiagnostics& gd = dg.guides[t.guide];
      gd.active = g.on;
      gd.blend = b;
      if (b > 0.0) {
        const TaskWrench wg = EvaluateGuidedTask(t.cfg, g.cfg, x, tg);
        gd.position_error_m = wg.position_error_m;
        gd.angle_error_rad = wg.angle_error_rad;
        gd.wrench = b * wg.guide_wrench;
        w.wrench = (1.0 - b) * w.wrench + b * wg.wrench;
        w.energy_J = (1.0 - b) * w.energy_J + b * wg.energy_J;
        w.dissipation_W = (1.0 - b) * w.dissipation_W + b * wg.dissipation_W;
      } else {
        gd.position_error_m = 0.0;
        gd.angle_error_rad = 0.0;
        gd.wrench.setZero();
      }
    }
    im.wrenches[ti] = w;
    energy += w.energy_J;
    dissipation += w.dissipation_W;
    td.active = true;
    if (im.level_eff[ti] != prev_level) {
      im.level_row_start[num_levels++] = rows;
      prev_level = im.level_eff[ti];
    }
    level_of_task[ti] = num_levels - 1;
    im.task_row[ti] = rows;
    if (t.cfg.position) {
      im.J_all.middleRows<3>(rows) = im.Jtmp.topRows<3>();
      im.F_all.segment<3>(rows) = w.wrench.head<3>();
      rows += 3;
    }
    if (t.cfg.orientation) {
      im.J_all.middleRows<3>(rows) = im.Jtmp.bottomRows<3>();
      im.F_all.segment<3>(rows) = w.wrench.tail<3>();
      rows += 3;
    }
  }
  im.level_row_start[num_levels] = rows;
  dg.damped_rows = 0;
  if (rows > 0 && im.dense_reference) {
    dg.damped_rows = im.projector.Compute(im.J_all.topRows(rows), im.A, cfg.damping);
  } else if (rows > 0) {
    im.TaskRowsTimesA(im.J_all.topRows(rows));
    dg.damped_rows = im.projector.ComputeWithJW(im.J_all.topRows(rows), im.JW.topRows(rows), cfg.damping);
  }
  im.gamma_hier.setZero();
  im.gamma_low_pass.setZero();
  im.gamma_low_hier.setZero();
  for (int oi = 0; oi < static_cast<int>(im.order.size()); ++oi) {
    // Task by task (the projection is linear). task_base_wrench none: a hand/head/tool
    // task's force acts through its joints only, [0; J_j^T F], and the projection then adds
    // what keeps the higher levels (the pelvis) unaccelerated; all of it is realised
    // through the feet below.
    const int ti = im.order[oi];
    const int r = im.task_row[ti];
    if (r < 0) continue;
    const int n = im.tasks[ti].rows;
    const int r0 = im.level_row_start[level_of_task[ti]];
    im.gvec.noalias() = im.J_all.middleRows(r, n).transpose() * im.F_all.segment(r, n);
    if (!im.tasks[ti].realise_base) im.gvec.head<6>().setZero();
    const bool low = im.level_eff[ti] > cfg.balance.above_level;
    im.gamma_pass += im.gvec;
    if (low) im.gamma_low_pass += im.gvec;
    im.projector.Project(r0, im.gvec);
    im.gamma_hier += im.gvec;
    if (low) im.gamma_low_hier += im.gvec;
  }
  // Posture, last: joint-space spring-damper in the null space of every task.
  {
    const auto qj = s.q.tail(nj);
    const auto vj = v.tail(nj);
    im.gvec.head<6>().setZero();
    im.gvec.tail(nj) = im.posture_kp.cwiseProduct(im.posture_ref - qj) - im.posture_kd.cwiseProduct(vj);
    const VectorXd& e = im.posture_ref;
    for (int i = 0; i < nj; ++i) {
      const double d = e[i] - qj[i];
      energy += 0.5 * im.posture_kp[i] * d * d;
      dissipation += im.posture_kd[i] * vj[i] * vj[i];
    }
    im.gamma_pass += im.gvec;
    im.gamma_low_pass += im.gvec;
    if (cfg.posture.projected) im.projector.Project(rows, im.gvec);
    im.gamma_hier += im.gvec;
    im.gamma_low_hier += im.gvec;
  }
  // Passivity guard: the projections' extra power p_x = v^T (Gamma_hier - Gamma_pass) is
  // paid from the dampers' dissipation and the tank; beyond that it is scaled down.
  im.tmp_nv = im.gamma_hier - im.gamma_pass;
  const double p_x = v.dot(im.tmp_nv);
  double& alpha = im.alpha;
  alpha = 1.0;
  const double budget = im.tank + h * dissipation;
  if (p_x * h > budget) alpha = std::max(0.0, budget / (p_x * h));
  im.tank = std::clamp(im.tank + h * (dissipation - alpha * p_x), 0.0, cfg.tank_capacity_J);
  dg.passivity_scale = alpha;
  dg.dissipation_W = dissipation;
  dg.projection_power_W = p_x;
  dg.tank_J = im.tank;
  dg.spring_energy_J = energy;
  im.gamma_free = im.gamma_pass + alpha * im.tmp_nv;
  if (cfg.coriolis_compensation) im.gamma_free += data.bias;
  else if (cfg.gravity_compensation) im.gamma_free += data.gravity;
}

void Controller::Impl::StageRealise() noexcept {
  Impl& im = *this;
  const int nc = im.nc;
  const double alpha = im.alpha;
  // ---- realisation through the feet and the free prediction --------------------------------
  im.Realise(im.gamma_free, im.tau_free);
  // The share of the tasks below the balance (levels > balance.above_level, and the
  // posture), realised the same way (Realise is linear).
  im.gamma_low_hier -= im.gamma_low_pass;
  im.gamma_low_pass += alpha * im.gamma_low_hier;
  im.Realise(im.gamma_low_pass, im.tau_low);
  im.status = nc > 0 ? StepStatus::kOk : StepStatus::kNoSupport;
}

void Controller::Impl::StageDistribute(Diagnostics& dg) noexcept {
  dg.distribute_active = false;
  dg.distribute_failures = dist_failures;
  if (!cfg.balance.distribute_feet_wrench || foot_block[0] < 0 || foot_block[1] < 0) return;
  using M6 = Eigen::Matrix<double, 6, 6>;
  using V6 = Eigen::Matrix<double, 6, 1>;
  const int k0 = foot_block[0], k1 = foot_block[1];
  // Internal wrenches: y on the first foot, -JbR^-T JbL^T y on the second, so that the base
  // sees none (Jc_b^T N = 0). Joint torques tau += Tdist y = -Jc_j^T N y change the feet's
  // wrenches by D y = -X_j Tdist y and, the feet being held, no acceleration.
  const M6 JbL = Jc.block<6, 6>(k0, 0), JbR = Jc.block<6, 6>(k1, 0);
  const Eigen::PartialPivLU<M6> luR(JbR.transpose());
  const M6 N1 = -luR.solve(JbL.transpose());
  Tdist.noalias() = -Jc.block(k0, 6, 6, nj).transpose();
  Tdist.noalias() -= Jc.block(k1, 6, 6, nj).transpose() * N1;
  // Only pressure moves between and within the soles: the vertical force and the roll and
  // pitch moments of y. A horizontal force pair (legs squeezing) or a yaw moment pair is
  // held by friction alone, and in soft contacts (Bullet) it became slip that fed itself
  // (the violations grew to hundreds of N within 20 ms and the 1.20 m avatar fell while
  // standing).
  Tdist.col(0).setZero();
  Tdist.col(1).setZero();
  Tdist.col(5).setZero();
  Eigen::Matrix<double, 12, 6> D;
  D.topRows<6>().noalias() = X.block(k0, 6, 6, nj) * Tdist;
  D.bottomRows<6>().noalias() = X.block(k1, 6, 6, nj) * Tdist;
  D = -D;
  // Rows g^T y + g0 >= 0 of each foot (sole frame, as the LCP's contact rows): pushing
  // (F_z >= min_normal), centre of pressure in the sole shrunk by cop_margin_m, friction
  // pyramid, and a landing or leaving foot's load cap.
  constexpr int kMax = 2 * kFootRows;
  Eigen::Matrix<double, kMax, 6> G;
  Eigen::Matrix<double, kMax, 1> g0;
  int m = 0;
  for (int f = 0; f < 2; ++f) {
    const int k = foot_block[f];
    const Eigen::Matrix3d& Rs = X_world_sole[f].linear();
    V6 wf = lam0.segment<6>(k);
    wf.noalias() -= X.block(k, 6, 6, nj) * tau_free;
    double fz_min = cfg.balance.min_normal_N, cap = -1.0;
    const double load = cfg.stepping.enabled ? phases.foot(f).load : 1.0;
    if (load < 1.0) {
      cap = load * model.total_mass() * 9.81;
      fz_min = std::min(fz_min, cap);
    }
    Eigen::Matrix<double, kFootRows, 6> a;
    Eigen::Matrix<double, kFootRows, 1> c0;
    FootRows(f, fz_min, cap, a, c0);
    const int nr = cap >= 0.0 ? kFootRows : kFootRows - 1;  // no ceiling but a load cap
    for (int i = 0; i < nr; ++i) {
      V6 aw;
      aw.head<3>() = Rs * a.row(i).head<3>().transpose();
      aw.tail<3>() = Rs * a.row(i).tail<3>().transpose();
      G.row(m).noalias() = aw.transpose() * D.middleRows<6>(6 * f);
      g0[m] = aw.dot(wf) + c0[i];
      ++m;
    }
  }
  if (g0.head(m).minCoeff() >= 0.0) return;  // already inside: nothing to move
  // min 1/2 |Tdist y|_W^2 (the smallest change of the joint torques, weighted as the LCP's
  // torques) subject to G y + g0 >= 0; its dual is an LCP in the rows' multipliers:
  // y = H^-1 G^T z, w = G H^-1 G^T z + g0.
  TdistW = lcp_weight.cwiseInverse().asDiagonal() * Tdist;
  M6 H;
  H.noalias() = Tdist.transpose() * TdistW;
  H.diagonal().array() += 1e-9 * std::max(1.0, H.diagonal().maxCoeff());
  // Fixed sizes throughout (the unused rows zero): nothing is allocated.
  G.bottomRows(kMax - m).setZero();
  const Eigen::LLT<M6> llt(H);
  const Eigen::Matrix<double, 6, kMax> HiGt = llt.solve(G.transpose());
  Eigen::Matrix<double, kMax, kMax> Md = G * HiGt;
  for (int i = 0; i < m; ++i) Md(i, i) += 1e-6 * Md(i, i) + 1e-12;
  Eigen::Matrix<double, kMax, 1> z = Eigen::Matrix<double, kMax, 1>::Zero(), w;
  const LcpResult r = dist_lcp.Solve(Md.topLeftCorner(m, m), g0.head(m), z.head(m), w.head(m));
  if (r.status != LcpStatus::kOk) {
    dg.distribute_failures = ++dist_failures;
    return;
  }
  const V6 y = HiGt * z;
  tau_free.noalias() += Tdist * y;
  dg.distribute_active = true;
}

void Controller::Impl::StageBalance(const RobotState& s, Diagnostics& dg) noexcept {
  Impl& im = *this;
  const auto& cfg = im.cfg;
  auto& data = im.data;
  const VectorXd& v = s.v;
  const int nc = im.nc;
  StepStatus& status = im.status;
  // ---- balance LCP ---------------------------------------------------------------------------
  im.tau_lcp.setZero();
  dg.balance_enabled = cfg.balance.enabled;
  dg.lcp_size = 0;
  dg.lcp_iterations = 0;
  dg.lcp_residual = 0.0;
  dg.lcp_status = LcpStatus::kOk;
  dg.lcp_active = false;
  dg.com_xy = im.com_xy;
  dg.com_velocity_xy = data.com_velocity.head<2>();
  int npts = 0;
  for (int f = 0; f < 2; ++f) {
    if (!im.in_polygon[f]) continue;  // a leaving foot no longer carries the balance
    im.SoleCorners(f, &npts);
  }
  im.ellipse = cfg.balance.support == BalanceConfig::Support::kEllipse;
  const bool ellipse = im.ellipse;
  im.poly = ConvexSupportPolygon(im.pts.data(), npts, ellipse ? 0.0 : cfg.balance.margin_m);
  const SupportPolygon& poly = im.poly;
  im.ell = ellipse ? FitSupportEllipse(poly, cfg.balance.margin_m) : SupportEllipse{};
  const SupportEllipse& ell = im.ell;
  im.support_ok = nc > 0 && poly.valid() && (!ellipse || ell.valid());
  const bool support_ok = im.support_ok;
  dg.support_valid = support_ok;
  const auto Jxy = data.J_com.topRows<2>();
  manikin::ComJdotV(im.model, data, im.jdv_com);
  // The free motion (no LCP torque), shared by delta_next_free and the rows below.
  im.Accel(im.tau_free, im.vdot_free);
  if (support_ok) {
    const double m0 = ellipse ? 0.0 : cfg.balance.margin_m;
    dg.capture_point_margin_m = poly.Margin(dg.capture_point_xy) + m0;
  } else {
    dg.capture_point_margin_m = 0.0;
  }
  if (!std::isfinite(dg.capture_point_margin_m)) dg.capture_point_margin_m = 0.0;
  if (support_ok) {
    dg.delta = im.DeltaAt(balance_xy);
    dg.d = ellipse ? ell.d : 0.0;
    const double ref = ellipse ? ell.d * ell.d : poly.Margin(poly.centroid);
    dg.delta_over_d2 = ref > 0 ? dg.delta / ref : 0.0;
    dg.delta_next_free = im.DeltaAt(im.Predict(im.vdot_free, h, h));
  }
  // Rows of the LCP, all in joint-torque space: w_i = r_i^T (tau_free + tau_lcp) + s_i
  // with tau_lcp = W R^T z (the minimum weighted-norm joint torque acting on the rows), so
  // that R W R^T is symmetric positive semi-definite (Lemke terminates) and every row sees
  // the torques actually sent.
  dg.lcp_contact_rows = 0;
  dg.lcp_fallback = false;
  for (int f = 0; f < 2; ++f) {
    dg.foot_wrench_free[f].setZero();
    dg.foot_active_rows[f] = 0;
  }
  dg.balance_rows_active = 0;
  if (cfg.balance.enabled && nc > 0) {
    int m = 0;
    // (a) Static balance (paper eq. 1-4): delta of the CoM predicted over the braking
    //     horizon, r = T_a^2 S A J_delta^T.
    const double tb = cfg.balance.brake_time_s;
    const double tv = h + 2.0 * tb, ta = h + tb;
    if (support_ok) {
      const Eigen::Vector2d xp = im.Predict(im.vdot_free, tv, ta);
      dg.com_predicted_xy = xp;
      int nd = 0;
      if (ellipse) {
        // delta >= 0 (eq. 1) written as d - ||P(x_p - x_c)||_Q >= 0: the same set, but a
        // row that grows linearly outside the ellipse. The quadratic delta linearised far
        // outside overstates its slope, and the LCP braked too little, step after step.
        const Eigen::Vector2d rr = xp - ell.center;
        const double nq = std::sqrt(std::max(0.0, rr.dot(ell.Q * rr)));
        im.qlcp[0] = ell.d - nq;
        if (nq > 1e-12) im.Jd.row(0).noalias() = -(ell.Q * rr / nq).transpose() * Jxy;
        else im.Jd.row(0).setZero();
        nd = 1;
      } else {
        for (int i = 0; i < poly.num_vertices; ++i) {
          const double mg = poly.offset[i] - poly.normal[i].dot(xp);
          if (mg < cfg.balance.activation_m) {
            im.qlcp[nd] = mg;
            im.Jd.row(nd).noalias() = -poly.normal[i].transpose() * Jxy;
            ++nd;
          }
        }
      }
      for (int r = 0; r < nd; ++r) {
        im.gen = im.Jd.row(r).transpose();
        im.ApplyA(im.gen, im.tmp_nv);  // A symmetric
        im.R.row(r) = im.Kacc(ta) * im.tmp_nv.tail(nj).transpose();
      }
      m = nd;
    }
    const int m_com = m;
    // (b) Contact wrench of each held foot (beyond the paper): lambda_f = lam0_f - X_j,f tau
    //     kept with its centre of pressure in the sole, pushing, inside the friction pyramid.
    if (cfg.balance.contact_rows) {
      for (int f = 0; f < 2; ++f) {
        const int k = im.foot_block[f];
        if (k < 0) continue;
        const Eigen::Matrix3d& Rs = im.X_world_sole[f].linear();
        // Ground wrench of this foot under tau_free, sole frame.
        Eigen::Matrix<double, 6, 1> wf = im.lam0.segment<6>(k);
        wf.noalias() -= im.X.block(k, 6, 6, nj) * im.tau_free;
        dg.foot_wrench_free[f].head<3>() = Rs.transpose() * wf.head<3>();
        dg.foot_wrench_free[f].tail<3>() = Rs.transpose() * wf.tail<3>();
        const double fz = std::max(0.0, Rs.col(2).dot(wf.head<3>()));
        // Coefficients on (F_s, N_s) in the sole frame, and constants: exact centre-of-
        // pressure rows (x0 F_z <= -N_y <= x1 F_z, ...) and an upper bound on F_z: without
        // it the LCP met a centre-of-pressure row by pressing the foot harder (a jump)
        // instead of taking the moment away.
        double fz_max = fz + cfg.balance.normal_slack_N;
        double fz_min = cfg.balance.min_normal_N;
        // Support phases: the foot's force bound follows its load ratio (ramped to zero
        // before a lift-off, up again after a touch-down).
        const double load = cfg.stepping.enabled ? im.phases.foot(f).load : 1.0;
        if (load < 1.0) {
          const double cap = load * im.model.total_mass() * 9.81;
          fz_max = std::min(fz_max, cap);
          fz_min = std::min(fz_min, cap);
        }
        Eigen::Matrix<double, kFootRows, 6> a;
        Eigen::Matrix<double, kFootRows, 1> c0;
        im.FootRows(f, fz_min, fz_max, a, c0);  // row 9: F_z <= F_z,free + slack
        for (int i = 0; i < kFootRows; ++i) {
          Eigen::Matrix<double, 6, 1> aw;
          aw.head<3>() = Rs * a.row(i).head<3>().transpose();
          aw.tail<3>() = Rs * a.row(i).tail<3>().transpose();
          im.R.row(m).noalias() = -aw.transpose() * im.X.block(k, 6, 6, nj);
          im.qlcp[m] = aw.dot(wf) + c0[i];
          ++m;
        }
      }
    }
    const int m_contact = m - m_com;
    // (c) Joint limits: q_j + T_v v_j + T_a^2 vdot_j stays inside [lo + margin, hi - margin]
    //     (T from joint_brake_time_s; the default, 0, is the one-step prediction).
    dg.lcp_limit_rows = 0;
    if (cfg.balance.joint_limit_rows) {
      const auto& lo = im.model.lower_limits();
      const auto& hi = im.model.upper_limits();
      const double jm = cfg.balance.joint_margin_rad, act = cfg.balance.joint_activation_rad;
      const double tbj = cfg.balance.joint_brake_time_s;
      const double tvj = h + 2.0 * tbj, taj = h + tbj;
      for (int j = 0; j < nj && m + 2 <= im.max_lcp_rows; ++j) {
        if (!(hi[j] > lo[j])) continue;
        const double qj = s.q[7 + j];
        const double qp = qj + tvj * v[6 + j] + taj * taj * im.vdot_free[6 + j];
        const double near = std::min(std::min(qj, qp) - lo[j], hi[j] - std::max(qj, qp));
        if (near > act + jm) continue;
        if (std::min(qj, qp) - lo[j] < act + jm) {
          im.R.row(m) = (taj * taj) * im.AColumn(6 + j).tail(nj).transpose();
          // Never pushed away from where it coasts to in one step: q' >= min(q + h v,
          // lo + margin). A joint resting on its limit (a knee locked straight, a spine
          // leaning back on its stop) is not pressed into it: the simulator's limit would
          // take that push with a torque the model does not know, and every prediction
          // (CoM, foot wrenches) would be off by it. A joint hitting its limit is not asked
          // to stop within a step: the impact is the simulator's.
          im.qlcp[m] = qp - std::min(qj + h * v[6 + j], lo[j] + jm);
          ++m;
          ++dg.lcp_limit_rows;
        }
        if (hi[j] - std::max(qj, qp) < act + jm) {
          im.R.row(m) = -(taj * taj) * im.AColumn(6 + j).tail(nj).transpose();
          im.qlcp[m] = std::max(qj + h * v[6 + j], hi[j] - jm) - qp;
          ++m;
          ++dg.lcp_limit_rows;
        }
      }
    }
    dg.lcp_size = m;
    dg.lcp_contact_rows = m_contact;
    if (m > 0) {
      // R W and R W R^T once for all rows: every solve below (the fallback, the second pass,
      // the restored first pass) and the re-projection take their rows' blocks.
      im.RW.topRows(m) = im.R.topRows(m) * im.lcp_weight.asDiagonal();
      im.Gall.topLeftCorner(m, m).noalias() = im.RW.topRows(m) * im.R.topRows(m).transpose();
      auto solve = [&](int r0, int n) {
        auto Ml = im.Mlcp.topLeftCorner(n, n);
        if (im.dense_reference) {  // the unoptimised path: formed again for each solve
          im.RAW.topRows(n) = im.R.middleRows(r0, n) * im.lcp_weight.asDiagonal();
          Ml.noalias() = im.RAW.topRows(n) * im.R.middleRows(r0, n).transpose();
        } else {
          Ml = im.Gall.block(r0, r0, n, n);
        }
        // Constraint force mixing: W + eps diag(W) is positive definite, so the LCP always
        // has a solution; a row that cannot hold with the others gives way by
        // eps W_ii z_i instead of making the whole problem infeasible.
        // The balance and contact rows are kept nearly hard (cfm_contact): a foot that rolls
        // breaks the model every other row relies on; the joint-limit rows give way first.
        for (int i = 0; i < n; ++i) {
          const int row = r0 + i;
          const bool hard_row = row < m_com + m_contact;  // static balance and contacts
          Ml(i, i) += (hard_row ? cfg.balance.cfm_contact : cfg.balance.cfm) * Ml(i, i) + 1e-12;
        }
        return im.lcp.Solve(Ml, im.qlcp.segment(r0, n), im.zlcp.head(n), im.wlcp.head(n));
      };
      LcpResult r = solve(0, m);
      int r0 = 0, n = m;
      if (r.status != LcpStatus::kOk && m_com > 0 && m > m_com) {
        // Static balance and the contact wrenches cannot all hold (the CoM moves out
        // faster than the feet can brake it): keep the feet on the ground.
        r0 = m_com;
        n = m - m_com;
        r = solve(r0, n);
        dg.lcp_fallback = true;
      }
      // Balance above the lower tasks (paper: feet > balance > hands): the rows active in
      // this first pass are taken out of the lower tasks' torques, tau_low - W R_A^T
      // (R_A W R_A^T)^-1 R_A tau_low, so the hands cannot push the quantities the balance
      // holds, and the LCP is solved again on what is left. Without it the LCP had to
      // out-push a hand dragging the CoM over a saturated toe, and gave way.
      dg.lcp_reprojected = false;
      if (r.status == LcpStatus::kOk && cfg.balance.priority_over_tasks) {
        int na = 0;
        for (int i = 0; i < n; ++i)
          if (im.zlcp[i] > 0.0) im.act[na++] = r0 + i;
        if (na > 0) {
          for (int a = 0; a < na; ++a) {
            im.RA.row(a) = im.R.row(im.act[a]);
            im.RAW.row(a) = im.RW.row(im.act[a]);
          }
          auto RAa = im.RA.topRows(na);
          auto RAW = im.RAW.topRows(na);
          auto G = im.Gact.topLeftCorner(na, na);
          for (int a = 0; a < na; ++a)
            for (int b = 0; b < na; ++b) G(a, b) = im.Gall(im.act[a], im.act[b]);
          auto y = im.yact.head(na);
          y.noalias() = RAa * im.tau_low;
          DampedCholesky(G, cfg.damping, G.diagonal().maxCoeff());
          G.triangularView<Eigen::Lower>().solveInPlace(y);
          G.transpose().triangularView<Eigen::Upper>().solveInPlace(y);
          im.tau_shift.noalias() = RAW.transpose() * y;
          im.tau_shift = -im.tau_shift;
          im.tau_free += im.tau_shift;
          for (int i = 0; i < m; ++i) im.qlcp[i] += im.R.row(i).dot(im.tau_shift);
          const LcpResult r2 = solve(r0, n);
          if (r2.status == LcpStatus::kOk) {
            r = r2;
            dg.lcp_reprojected = true;
          } else {
            im.tau_free -= im.tau_shift;  // keep the first pass
            for (int i = 0; i < m; ++i) im.qlcp[i] -= im.R.row(i).dot(im.tau_shift);
            solve(r0, n);
          }
        }
      }
      dg.lcp_status = r.status;
      dg.lcp_iterations = r.pivots;
      dg.lcp_residual = r.residual;
      if (r.status == LcpStatus::kOk) {
        im.tau_lcp.noalias() = im.RW.middleRows(r0, n).transpose() * im.zlcp.head(n);
        for (int i = 0; i < n; ++i) {
          if (!(im.zlcp[i] > 0.0)) continue;
          const int row = r0 + i;
          if (row < m_com) {
            dg.balance_rows_active |= 1u << std::min(row, 31);
          } else if (row < m_com + m_contact) {
            const int c = row - m_com;
            const int f =
                im.foot_block[0] >= 0 && c >= kFootRows ? 1 : (im.foot_block[0] >= 0 ? 0 : 1);
            dg.foot_active_rows[f] |= 1u << (c % kFootRows);
          }
        }
        im.last_tau_lcp = im.tau_lcp;
        dg.lcp_active = im.zlcp.head(n).maxCoeff() > 0.0;
        if (dg.lcp_fallback) {
          ++im.lcp_failures;
          status = StepStatus::kLcpFailed;
        }
      } else {
        im.tau_lcp = im.last_tau_lcp;
        ++im.lcp_failures;
        status = StepStatus::kLcpFailed;
      }
    } else {
      im.last_tau_lcp.setZero();
    }
  }
  dg.lcp_failures = im.lcp_failures;
}

void Controller::Impl::StageOutput(CommandOut* out) noexcept {
  Impl& im = *this;
  const auto& cfg = im.cfg;
  auto& data = im.data;
  Diagnostics& dg = out->diag;
  // ---- output: clamp, final prediction, feedback --------------------------------------------
  out->tau = im.tau_free + im.tau_lcp;
  if (out->wanted.size() == nv) {
    out->wanted = im.gamma_free;
    out->wanted.tail(nj) += im.tau_lcp;
  }
  int clamped = 0;
  const auto& lim = im.model.effort_limits();
  for (int i = 0; i < nj; ++i) {
    if (lim[i] > 0 && std::abs(out->tau[i]) > lim[i]) {
      out->tau[i] = std::clamp(out->tau[i], -lim[i], lim[i]);
      ++clamped;
    }
  }
  dg.clamped_joints = clamped;
  out->generalized.head<6>().setZero();
  out->generalized.tail(nj) = out->tau;
  for (int f = 0; f < 2; ++f) {
    dg.foot_wrench[f].setZero();
    const int k = im.foot_block[f];
    if (k < 0) continue;
    Eigen::Matrix<double, 6, 1> lw = im.lam0.segment<6>(k);
    lw.noalias() -= im.X.block(k, 6, 6, nj) * out->tau;
    const Eigen::Matrix3d& Rs = im.X_world_sole[f].linear();
    dg.foot_wrench[f].head<3>() = Rs.transpose() * lw.head<3>();
    dg.foot_wrench[f].tail<3>() = Rs.transpose() * lw.tail<3>();
  }
  for (int f = 0; f < 2; ++f) im.last_fz[f] = im.foot_block[f] >= 0 ? dg.foot_wrench[f][2] : 0.0;
  if (im.support_ok) {
    im.Accel(out->tau, im.vdot);
    dg.delta_next = im.DeltaAt(im.Predict(im.vdot, h, h));
  }
  else dg.delta_next = dg.delta = dg.delta_over_d2 = dg.delta_next_free = 0.0;
  dg.num_guides = static_cast<int>(im.guides.size());
  // Haptic feedback: the guide wrench of the exo's task, and its joint-space image.
  out->exo_wrench.setZero();
  if (out->exo_torque.size() == static_cast<int>(im.exo_dofs.size())) out->exo_torque.setZero();
  if (im.exo_task >= 0) {
    const TaskRt& t = im.tasks[im.exo_task];
    if (t.guide >= 0 && im.task_row[im.exo_task] >= 0) {
      out->exo_wrench = dg.guides[t.guide].wrench;
      manikin::PointJacobian(im.model, data, t.link, t.cfg.X_link_task.translation(), im.Jtmp);
      for (std::size_t k = 0; k < im.exo_dofs.size() && static_cast<int>(k) < out->exo_torque.size(); ++k) {
        out->exo_torque[k] = cfg.exo.gain * im.Jtmp.col(6 + im.exo_dofs[k]).dot(out->exo_wrench);
      }
    }
  }
}

StepStatus Controller::Step(const RobotState& s, const TargetSet& targets, CommandOut* out) noexcept {
  Impl& im = *impl_;
  Diagnostics& dg = out->diag;
  if (!im.StageModel(s, out)) return StepStatus::kBadInput;  // model update
  im.StageBalancePoint(s, dg);          // CoM, pendulum, capture point: the balance point
  im.StageSupport(s, targets, im.balance_xy, dg);  // support phases and contacts
  im.StageContacts(dg);                 // held feet: Jc, A, c, the ground wrench map
  im.StageTasks(s, targets, dg);        // task stack, priorities, posture, passivity
  im.StageRealise();                    // realisation through the feet
  im.StageDistribute(dg);               // the feet's pressure inside their soles
  im.StageBalance(s, dg);               // balance LCP
  im.StageOutput(out);                  // clamp, predictions, feedback, diagnostics
  return im.status;
}

}  // namespace vh::controller
