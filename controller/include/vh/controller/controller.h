#pragma once
// vh::controller::Controller: passive task-space control of a floating-base manikin with
// strict priorities, virtual guides and static balance as a unilateral constraint solved
// by an LCP (DESIGN section 7, paper section 3 eq. 1-8). Pure core: Eigen + vh::manikin.
//
// One step (Step()):
//  1. Model update: FK, CoM and J_com, M, b (vh::manikin).
//  2. Support: feet whose state is "support" and that physics reports in contact are held
//     (6-DoF constraint at the sole frame, Jacobian Jc). Contact-consistent inverse inertia
//     A = M^-1 - M^-1 Jc^T (Jc M^-1 Jc^T)^-1 Jc M^-1, drift term c = -M^-1 Jc^T Lc Jcdot v,
//     so that vdot = A (S^T tau - b) + c.
//  3. Tasks: F_i = K_i e_i - D_i v_i (position and co-stiffness orientation springs, guides
//     projected in their free directions), stacked by level; level l acts through
//     N_{<l}^T = I - J_{<l}^T Jbar_{<l}^T with Jbar = A J^T (J A J^T)^-1 (damped), the
//     posture last. A passivity guard (energy tank) scales the non-passive part of the
//     projection so that the closed loop never gains energy on its own.
//  4. Gravity (and optionally Coriolis) compensation.
//  5. Unactuated base: a generalized force Gamma is realised as joint torques
//     tau = Gamma_j - Jc_j^T f with Jc_b^T f = Gamma_b (weighted minimum-norm contact
//     wrench): S^T tau - Gamma lies in range(Jc^T), hence A S^T tau = A Gamma exactly.
//  6. Balance LCP (see controller/README.md): rows delta_i (ellipse: eq. 1, one row;
//     polygon: one row per active edge), J_delta (eq. 4) with J_com (eq. 8), predicted with
//     the contact-consistent dynamics, tau_lcp = T N_feet^T J_delta^T z realised as in 5,
//     0 <= w = T_a^2 J_delta A N^T J_delta^T z + delta_pred  _|_  z >= 0.
//  7. Clamp to the effort limits; delta_next (one step ahead under the torques actually
//     sent) and diagnostics.
//
// Real time: Create() allocates and throws; Step(), SetGuideActive() are noexcept and
// allocate nothing (tested with vh::alloc_counter and EIGEN_RUNTIME_NO_MALLOC). One
// Controller per thread.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "vh/controller/config.h"
#include "vh/controller/lcp.h"
#include "vh/controller/stepping.h"
#include "vh/controller/support.h"

namespace vh::manikin {
class Model;
}

namespace vh::controller {

inline constexpr int kMaxFootContactPoints = 16;
inline constexpr int kMaxTasks = 16;    // = vh::kMaxTasks of the IDL
inline constexpr int kMaxGuides = 8;    // = vh::kMaxGuides
inline constexpr int kMaxExoJoints = 8;

/// Contact points of one foot (its links) reported by physics, world frame.
struct FootContact {
  int num_points = 0;
  std::array<Eigen::Vector3d, kMaxFootContactPoints> points_world{};
};

/// Input state. q: nq, v: nv (manikin conventions, model.h).
struct RobotState {
  std::uint64_t step = 0;
  double time_s = 0.0;
  Eigen::VectorXd q;
  Eigen::VectorXd v;
  std::array<FootContact, 2> feet;  ///< [0] left, [1] right
};

/// A task-space target, world frame.
struct Target {
  bool valid = false;
  Eigen::Isometry3d X_world = Eigen::Isometry3d::Identity();
  Eigen::Vector3d linear_velocity = Eigen::Vector3d::Zero();   ///< [m/s]
  Eigen::Vector3d angular_velocity = Eigen::Vector3d::Zero();  ///< [rad/s]
};
/// The actor's foot contact schedule (vh/mocap/targets feet[], computed by the gateway).
struct ActorContacts {
  bool valid = false;          ///< false: the controller estimates it from the foot targets
  double floor_z_m = 0.0;
  std::array<bool, 2> in_contact{{true, true}};
};
struct TargetSet {
  std::array<Target, kNumTargetRoles> by_role{};
  ActorContacts contacts;
  Target& operator[](TargetRole r) noexcept { return by_role[static_cast<int>(r)]; }
  const Target& operator[](TargetRole r) const noexcept { return by_role[static_cast<int>(r)]; }
};

enum class StepStatus : int {
  kOk = 0,
  kBadInput = 1,      ///< wrong sizes or non-finite state: zero torque, nothing else done
  kNoSupport = 2,     ///< no foot held: base forces cannot be realised, joint part sent
  kLcpFailed = 3,     ///< LCP failed this step: last feasible constraint torque kept
};
const char* ToString(StepStatus s) noexcept;

struct GuideDiagnostics {
  bool active = false;        ///< switched on (target of the fade)
  double blend = 0.0;         ///< 0..1
  double position_error_m = 0.0;  ///< error left in the constrained directions
  double angle_error_rad = 0.0;   ///< fixed: angle to R_guide; aim: angle to the aim line
  Eigen::Matrix<double, 6, 1> wrench = Eigen::Matrix<double, 6, 1>::Zero();  ///< guide's
      ///< share (force; torque) on the task frame, world [N, N*m], blended
};

struct TaskDiagnostics {
  bool active = false;
  double position_error_m = 0.0;
  double orientation_error_rad = 0.0;
};

/// Support phase of one foot (ControlDiagnostics.feet of the IDL).
struct FootPhaseDiagnostics {
  FootPhase phase = FootPhase::kSupport;
  double load_ratio = 1.0;   ///< share of the support this foot may carry, 0..1
  Eigen::Vector3d landing_target = Eigen::Vector3d::Zero();  ///< world: placement rule's spot
  std::uint32_t lift_offs = 0, touch_downs = 0, refused_lift_offs = 0;
  std::uint32_t catch_steps = 0;  ///< swings of a support foot that lost the ground (catch_after_s)
  bool actor_contact = true;  ///< the actor's foot as the controller saw it
};

struct Diagnostics {
  // Balance (ellipse: delta in m^2 as eq. 1, d = semi-minor axis; polygon: the smallest
  // edge margin in m, and delta_over_d2 = that margin / the polygon's inner distance at
  // the centroid).
  bool balance_enabled = false;
  bool support_valid = false;
  double delta = 0.0;
  double delta_over_d2 = 0.0;
  double delta_next = 0.0;        ///< one step ahead, under the torques sent
  double delta_next_free = 0.0;   ///< one step ahead, without the LCP torque
  double d = 0.0;                 ///< ellipse semi-minor axis [m]
  Eigen::Vector2d com_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d com_velocity_xy = Eigen::Vector2d::Zero();
  /// CoM over the braking horizon under the free torques (the static-balance rows' point).
  Eigen::Vector2d com_predicted_xy = Eigen::Vector2d::Zero();
  int lcp_size = 0;
  LcpStatus lcp_status = LcpStatus::kOk;
  int lcp_iterations = 0;
  double lcp_residual = 0.0;
  std::uint64_t lcp_failures = 0;
  bool lcp_active = false;        ///< some z > 0 this step
  int lcp_contact_rows = 0;       ///< of lcp_size: rows on the feet's ground wrenches
  int lcp_limit_rows = 0;         ///< of lcp_size: joint-limit rows
  bool lcp_fallback = false;      ///< the full LCP failed; solved with the contact rows only
  bool lcp_reprojected = false;   ///< lower tasks taken out of the active rows (second pass)
  bool distribute_active = false;  ///< balance.distribute_feet_wrench moved the feet's pressure
  int distribute_failures = 0;     ///< its problems without a solution since the start (cumulative)
  // Feet.
  std::array<bool, 2> foot_support{};  ///< held by the controller this step
  /// Ground wrench on each held foot predicted for the torques sent (constrained
  /// dynamics), sole frame: force [N] then moment about the sole origin [N*m]; zero when
  /// the foot is not held.
  std::array<Eigen::Matrix<double, 6, 1>, 2> foot_wrench{};
  /// The same under the free torques (tasks, posture, compensation; no LCP torque).
  std::array<Eigen::Matrix<double, 6, 1>, 2> foot_wrench_free{};
  /// Contact rows of each held foot active in the LCP (z > 0), bit i = row i: 0 F_z >=
  /// min, 1-2 centre of pressure x (toe, heel), 3-4 y, 5-8 friction (+x, -x, +y, -y), 9
  /// the F_z ceiling.
  std::array<std::uint32_t, 2> foot_active_rows{};
  std::uint32_t balance_rows_active = 0;  ///< static-balance rows with z > 0 (bit per row)
  std::array<bool, 2> foot_swing{};    ///< tracking task (lifted)
  std::array<FootPhaseDiagnostics, 2> feet{};
  /// Signed distance of the capture point inside the support polygon (margin 0) [m].
  double capture_point_margin_m = 0.0;
  Eigen::Vector2d capture_point_xy = Eigen::Vector2d::Zero();
  int balance_criterion = 0;   ///< 0: CoM, 1: capture point
  double stepping_scale = 1.0; ///< avatar / actor leg length used by the placement
  /// Stepping: the followed reference (pelvis_follow_*) and its velocity, world xy.
  Eigen::Vector2d pelvis_follow_ref_xy = Eigen::Vector2d::Zero();
  Eigen::Vector2d pelvis_follow_velocity_xy = Eigen::Vector2d::Zero();
  // Tasks and guides (index = config order; posture not included).
  int num_tasks = 0;
  std::array<TaskDiagnostics, kMaxTasks> tasks{};
  int num_guides = 0;
  std::array<GuideDiagnostics, kMaxGuides> guides{};
  // Energy and priorities.
  double spring_energy_J = 0.0;   ///< potential of every virtual spring (tasks, guides, posture)
  double tank_J = 0.0;            ///< energy tank level
  double passivity_scale = 1.0;   ///< 1: strict priorities; < 1: projection scaled this step
  double dissipation_W = 0.0;     ///< power the virtual dampers dissipate at this state
  double projection_power_W = 0.0;  ///< v^T (Gamma_hier - Gamma_pass), before the scale
  int damped_rows = 0;            ///< task rows damped near a singularity
  int clamped_joints = 0;         ///< torques clamped to the effort limits
};

struct CommandOut {
  Eigen::VectorXd tau;          ///< nj joint torques [N*m]
  Eigen::VectorXd generalized;  ///< nv = S^T tau: the base entries are exactly zero
  /// nv: the generalized force the controller wants (tasks + compensation + balance) as if
  /// the base were actuated; generalized - wanted lies in range(Jc^T) (the feet's wrench),
  /// so A generalized = A wanted (before torque clamping).
  Eigen::VectorXd wanted;
  Eigen::VectorXd exo_torque;   ///< exo joints (config exo.joints) [N*m]
  Eigen::Matrix<double, 6, 1> exo_wrench = Eigen::Matrix<double, 6, 1>::Zero();  ///< on the hand
  Diagnostics diag;
};

class Controller {
 public:
  /// Resolves links and roles, checks the config against the model and preallocates
  /// everything. Throws ConfigError naming the config source and the task/guide.
  /// The model must outlive the controller.
  static std::unique_ptr<Controller> Create(const manikin::Model& model,
                                            const ControllerConfig& config);
  ~Controller();
  Controller(const Controller&) = delete;
  Controller& operator=(const Controller&) = delete;

  /// A CommandOut sized for this model (setup).
  CommandOut MakeCommand() const;

  /// Computes joint torques for `state` toward `targets`. Invalid targets hold the last
  /// valid target of that role (or the task's current pose at the first step). RT-safe.
  StepStatus Step(const RobotState& state, const TargetSet& targets, CommandOut* out) noexcept;

  /// Switches a guide (it fades in/out over fade_s). Returns false for an unknown name.
  /// RT-safe (no allocation: compares against names stored at Create).
  bool SetGuideActive(const char* name, bool active) noexcept;

  /// Resets the fades, the stepping states, the held targets, the tank and the LCP memory.
  void Reset() noexcept;

  /// For tests: true computes the feet-held dynamics the unoptimised way (M^-1 and the
  /// contact-consistent A formed as dense nv x nv matrices, every product with A a dense
  /// one); false (the default) never forms them (products with A through the tree's
  /// factor of M and the feet's nc columns). The torques agree to rounding. RT-safe.
  void UseDenseReference(bool on) noexcept;

  const ControllerConfig& config() const noexcept;
  const manikin::Model& model() const noexcept;
  int num_tasks() const noexcept;
  const std::string& task_name(int i) const noexcept;
  TargetRole task_target(int i) const noexcept;
  int guide_index(const std::string& name) const noexcept;

  struct Impl;

 private:
  explicit Controller(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace vh::controller
