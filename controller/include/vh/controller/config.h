#pragma once
// Controller configuration: plain structs with defaults, loaded from YAML and validated
// once (errors name the file, the key and the allowed range). controller/config/
// controller.yaml documents every key. Setup code only (allocates, throws ConfigError).
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <stdexcept>
#include <string>
#include <vector>

#include "vh/controller/linalg.h"

namespace vh::controller {

/// Roles a target can have (the mocap targets' roles, idl/vh.idl Role).
enum class TargetRole {
  kPelvis, kTorso, kHead, kLeftHand, kRightHand, kLeftFoot, kRightFoot, kLeftTool, kRightTool
};
inline constexpr int kNumTargetRoles = 9;
/// "pelvis", "torso", "head", "left_hand", "right_hand", "left_foot", "right_foot",
/// "left_tool", "right_tool".
const char* TargetRoleName(TargetRole r) noexcept;
/// Throws std::invalid_argument for an unknown name.
TargetRole TargetRoleFromName(const std::string& name);

/// Spring-damper gains of one task component, per axis. Position: world axes [N/m, N*s/m];
/// orientation: axes of the target frame [N*m/rad, N*m*s/rad].
struct AxisGains {
  Eigen::Vector3d kp = Eigen::Vector3d::Zero();
  Eigen::Vector3d kd = Eigen::Vector3d::Zero();
};

/// A task-space corrector F = K e - D v on a frame fixed to a link.
struct TaskConfig {
  std::string name;
  /// Link name, or a role name (pelvis, torso, head, left_hand, right_hand, left_foot,
  /// right_foot) resolved with the model's role map.
  std::string link;
  TargetRole target = TargetRole::kRightHand;
  /// Task frame in the link frame (e.g. a tool's tip and axes in the hand).
  Eigen::Isometry3d X_link_task = Eigen::Isometry3d::Identity();
  /// The target frame is target_pose * X_link_task (the actor holds the tool as the
  /// avatar does). false: the target pose is the task frame's target directly.
  bool offset_target = true;
  /// Hold the pose the task frame had at the first step (after Create/Reset) and ignore
  /// the actor's target of this role: e.g. a pelvis kept where it stands when the actor's
  /// pelvis (a much taller body, retargeted raw) is no target for the avatar.
  bool hold = false;
  /// Priority level, 0 = highest. Defaults: feet 0, hands/tools 2, head/pelvis/torso 3
  /// (balance is the unilateral constraint between level 0 and the rest; posture is last).
  int level = 2;
  bool position = true;
  bool orientation = true;
  AxisGains pos;
  AxisGains rot;
  /// Saturation of the position spring force |K e| [N] (0: none). A far target then pulls
  /// with a bounded force (the spring becomes a constant-force spring beyond F/k; exact
  /// potential for isotropic gains), so an unreachable target cannot lift the avatar off
  /// its feet. Applies to the free (actor) directions of a guided task too.
  double max_force_N = 0.0;
};

/// A virtual guide (a virtual mechanism between the target and the task frame).
struct GuideConfig {
  std::string name;
  std::string task;          ///< name of the task it guides
  bool active = true;        ///< initial state; switched at run time by name
  double fade_s = 0.5;       ///< fade-in/out time (smoothstep), [0, 60]
  enum class Position { kNone, kPoint, kLine, kPlane };
  Position position = Position::kNone;
  Eigen::Vector3d point = Eigen::Vector3d::Zero();       ///< world [m]
  Eigen::Vector3d direction = Eigen::Vector3d::UnitX();  ///< line direction / plane normal (unit)
  double kp_pos = 3000.0, kd_pos = 60.0;  ///< constrained directions [N/m, N*s/m]
  enum class Orientation { kNone, kFixed, kAim };
  Orientation orientation = Orientation::kNone;
  Eigen::Matrix3d R_world_guide = Eigen::Matrix3d::Identity();  ///< fixed orientation
  Eigen::Vector3d aim_axis = Eigen::Vector3d::UnitX();   ///< aim: axis in the task frame (unit)
  double kp_rot = 300.0, kd_rot = 10.0;   ///< [N*m/rad], [N*m*s/rad]; aim: kp in N*m
};

struct PostureConfig {
  bool enabled = true;
  double kp = 30.0;   ///< [N*m/rad], scaled per joint by effort_limit / max effort limit
  double kd = 3.0;    ///< [N*m*s/rad], same scaling
  std::vector<double> reference;  ///< nj joint angles; empty: the model's neutral pose
  /// true (default): in the dynamically consistent null space of every task. false: added
  /// as plain joint torques. With the feet held and a pelvis task, the legs have no motion
  /// left in that null space and the projected leg posture becomes an internal force loop
  /// through the glued feet; Bullet's soft contacts turn it into a step-to-step chatter.
  bool projected = true;
};

struct BalanceConfig {
  bool enabled = true;
  enum class Support { kEllipse, kPolygon };
  Support support = Support::kEllipse;
  double margin_m = 0.01;       ///< support region shrunk by this [0, 0.2]
  /// Braking time tau of the constraint [0, 1] s: the LCP row is delta evaluated at
  /// x_com + (h + 2 tau) xdot + (h + tau)^2 xddot (tau = 0: DESIGN's one-step prediction).
  double brake_time_s = 0.05;
  /// Polygon: an edge enters the LCP when its predicted margin is below this [m].
  double activation_m = 0.05;
  /// Contact-wrench rows (beyond the paper: the static CoM criterion does not see the
  /// dynamic moments of fast task motions). With the feet held, the ground wrench of each
  /// foot is linear in the joint torques; rows keep its centre of pressure inside the
  /// sole shrunk by cop_margin_m, its normal force >= min_normal_N and its tangential
  /// force inside a friction pyramid of coefficient friction, so the held feet never
  /// roll, lift or slide and the constrained-dynamics model stays true.
  bool contact_rows = true;
  /// With two feet held, before the LCP: the pressure between and within the soles (joint
  /// torques that change the feet's vertical forces and roll / pitch moments and, the feet
  /// being held, no acceleration) is moved, by the smallest weighted change of the joint
  /// torques, so that each foot pushes (min_normal_N, a landing or leaving foot's load
  /// cap), keeps its centre of pressure in its sole (cop_margin_m) and its force in the
  /// friction pyramid; the LCP then starts from feet that hold (controller/README.md,
  /// "Stepping"). false: the weighted least-norm realisation alone (a foot may be pulled;
  /// the LCP's contact rows correct it with torques that also move the body).
  bool distribute_feet_wrench = false;
  double cop_margin_m = 0.01;   ///< [0, 0.1]
  double min_normal_N = 0.0;    ///< [0, 1e4]
  /// A foot's normal force may rise at most this much above its free prediction [N]
  /// [1e-3, 1e4]: the centre-of-pressure rows are not met by pressing the foot down.
  double normal_slack_N = 20.0;
  double friction = 0.5;        ///< [0.05, 2]
  /// Joint-limit rows: a joint predicted (over joint_brake_time_s) closer than
  /// joint_margin_rad to a position limit gets a row that keeps it there, so that the
  /// simulator's own limit never has to push and the controller's model stays true. The
  /// default rows act only on joints at a limit (activation 0.002 rad, no margin, one-step
  /// prediction): a dwarf's knees locked straight and its spine leaning on its stop were
  /// pressed into their limits, Bullet's limit torques were missing from the model, the
  /// predicted braking ground force was 20 N off and delta drifted to -0.3 d^2. Wider
  /// settings (a margin, a braking time) stop joints short of their limits; on a 1.75 m
  /// avatar ~40 joints sit within 0.08 rad of a limit and such soft rows fought the
  /// contact rows.
  bool joint_limit_rows = true;
  double joint_margin_rad = 0.0;        ///< [0, 0.5]
  double joint_activation_rad = 0.002;  ///< [0, 2]: rows only for joints this close
  /// Braking time of the joint-limit rows [0, 1] s, as brake_time_s for the CoM.
  double joint_brake_time_s = 0.0;
  /// Constraint force mixing of the LCP (relative to each row's diagonal) [0, 1].
  double cfm = 0.02;
  double cfm_contact = 1e-4;  ///< the same for the contact-wrench rows [0, 1]
  /// The balance sits between level above_level and the next: tasks of higher levels
  /// (and the posture) are "lower" tasks. With priority_over_tasks, the rows the LCP finds
  /// active are removed from the lower tasks' torques and the LCP is solved again, so the
  /// lower tasks cannot push what the balance holds (paper: feet > balance > hands).
  int above_level = 1;
  bool priority_over_tasks = true;
  /// The point the static-balance rows keep inside the support: the CoM (the paper's
  /// static criterion) or the capture point xi = x + xdot / omega, omega = sqrt(g / z_com)
  /// (same rows, for walking speed).
  enum class Criterion { kCom, kCapturePoint };
  Criterion criterion = Criterion::kCom;
};

struct SteppingConfig {
  /// Support phases per foot (controller/README.md, "Stepping"). Off: both feet are held
  /// wherever physics reports them in contact (the paper's scenarios).
  bool enabled = false;
  /// Actor contact estimate from the foot targets when the source publishes no schedule
  /// (ActorContactEstimator): off above lift_height_m over the lowest foot seen, on again
  /// land_height_m lower; off_speed_mps / on_speed_mps horizontal sole speeds; dwell_s.
  double lift_height_m = 0.05;
  double land_height_m = 0.02;
  double off_speed_mps = 0.8;
  double on_speed_mps = 0.4;
  double dwell_s = 0.05;
  /// The balance point must be this far inside the stance sole for the other foot to lift.
  double single_support_margin_m = 0.01;
  double unload_s = 0.15;       ///< force bound ramp-down of the leaving foot [s]
  double unload_max_s = 0.8;    ///< a lift-off not possible by then is refused [s]
  double load_s = 0.1;          ///< force bound ramp-up after touch-down [s]
  double min_swing_s = 0.12;    ///< [s]
  double max_swing_s = 1.2;     ///< [s]
  double lift_force_N = 20.0;   ///< the leaving foot lifts below this normal force [N]
  /// Priority level of the swing foot's tracking task (below the balance: > above_level).
  int swing_level = 2;
  double swing_height_m = 0.05;  ///< clearance of the swing trajectory [m]
  double swing_time_s = 0.4;     ///< duration of the planned swing trajectory [s]
  /// Avatar / actor leg length; 0: measured at the first step from the targets (actor
  /// pelvis height above its feet) and the model (the same links at the neutral pose).
  double scale = 0.0;
  /// Placement limits in the stance sole's frame [m] (stepping.h PlacementLimits).
  double max_forward_m = 0.35;
  double max_backward_m = 0.25;
  double min_width_m = 0.0;  ///< 0: the hip width of the neutral pose less 2 cm
  double max_width_m = 0.0;  ///< 0: twice the neutral hip width
  bool use_capture_point = false;  ///< placement moved toward the capture point
  /// The pelvis hold target (a hold: true pelvis task) follows the support: over the
  /// stance sole while the other foot unloads or swings, over both soles' centre in
  /// double support, moving at most this fast [m/s] (0: the pelvis holds its start).
  double pelvis_follow_mps = 0.4;
  /// > 0: the followed pelvis target also accelerates at most this much [m/s^2] and brakes
  /// to arrive (a trapezoidal profile): a target whose velocity jumps from 0 to
  /// pelvis_follow_mps asks kd x 0.4 m/s of the pelvis at once, a lateral shove whose
  /// moment about the feet moves the weight onto the leaving foot and saturates the ankles
  /// of a small avatar. 0: the velocity-limited ramp alone.
  double pelvis_follow_accel_mps2 = 0.0;
  /// true: the followed reference is the CoM's (the pelvis target is the pelvis moved by
  /// reference - CoM), so a trunk leaning after a far hand target cannot carry the CoM
  /// past the stance sole's toe while the pelvis stays put; false: the pelvis's.
  bool pelvis_follow_com = false;
  /// > 0: the avatar's own swing: a contact lands the swing foot only once it has swung
  /// this share of swing_time_s (an earlier touch is a scuff: the swing goes on), or at
  /// once when the stance foot loses the ground; a landed foot whose contact flickers off
  /// for less than 50 ms stays loading; past the planned swing the foot's target keeps
  /// descending at descend_mps until it touches. 0: a contact lands the foot after
  /// min_swing_s when the actor's foot is down.
  double touchdown_fraction = 0.0;
  double descend_mps = 0.2;
  /// true: past the planned swing a foot that has not touched keeps descending at
  /// descend_mps whatever touchdown_fraction (a foot held a few mm above the floor by its
  /// task, below the balance, otherwise hovers while the body tips over the stance sole).
  bool descend_always = false;
  /// > 0: a support foot that has lost the ground this long [s] while the other foot
  /// stands (the body tipping over the stance foot) swings at once to the placement spot,
  /// moved under the capture point with use_capture_point: a catch step
  /// (FootPhaseDiagnostics::catch_steps). 0: the foot is held by its task where it is.
  double catch_after_s = 0.0;
};

/// Haptic feedback to an exoskeleton: guide wrenches of `task` mapped to exo joints.
struct ExoConfig {
  std::string task;                   ///< task whose guide wrench is fed back ("" = none)
  std::vector<std::string> joints;    ///< manikin joint names, one per exo joint (<= 8)
  double gain = 1.0;                  ///< exo torque = gain * (J^T W_guide) at those joints
};

struct ControllerConfig {
  /// What becomes of the base part J_b^T F of the task forces. kContacts (default, DESIGN
  /// section 7): realised through the feet like every generalized force, so the closed
  /// loop is exactly the dynamically consistent, passive one. kNone: task forces act as
  /// joint torques J_j^T F only; the base part would be a force the legs push off the
  /// ground as if an external hand pulled the avatar, which tips it over its toes when a
  /// target is out of reach (Bullet closed loop); the weight is still carried by the feet.
  enum class TaskBaseWrench { kContacts, kNone };
  TaskBaseWrench task_base_wrench = TaskBaseWrench::kContacts;
  double step_s = 0.001;                 ///< control period h (0, 0.02]
  bool gravity_compensation = true;
  /// Also compensate C(q, v) v. Off by default: it is not power-neutral and breaks the
  /// passivity of the closed loop (v^T C v = v^T Mdot v / 2 != 0).
  bool coriolis_compensation = false;
  /// Energy tank of the passivity guard [J] (0: the prioritised torque may never inject
  /// more power than the dampers dissipate at that instant).
  double tank_capacity_J = 0.5;
  double tank_initial_J = 0.0;
  /// Discrete-time stability of the explicit 1 kHz loop: every stiffness k and damping d
  /// (task axes, guides, posture joints) is limited at Create to k <= stiffness_limit *
  /// m / h^2 and d <= damping_limit * m / h, m = the smallest effective inertia of that
  /// axis (1 / (J M^-1 J^T)_ii at the neutral pose, all other joints free). Constant
  /// gains, so the springs keep their potentials. 0 disables a limit. A command that
  /// arrives a step late needs less: a delayed discrete damper needs d h / m < 1, not 2,
  /// and several dampers can act on one mode. At 0.4 the pelvis task and the posture on
  /// the lumbar and hips together made the dwarf unstable with one step of delay; the
  /// scenarios use 0.2. (The default stays 0.4: at 0.2 the passivity test without gravity
  /// compensation, posture kp 800, swings fast enough that torques reach their effort
  /// limits, and a clamped torque is not the passive one: energy rises from the first
  /// clamped step, see controller/README.md.)
  double stiffness_limit = 0.1;
  double damping_limit = 0.4;
  /// Contact wrench distribution: moments weighted by 1/length^2 against forces.
  double moment_length_m = 0.02;
  /// The same for the vertical (yaw) moment of each foot [m]; 0: moment_length_m. A yaw
  /// moment of the tasks (a head or a pelvis turning) is otherwise realised as opposite
  /// horizontal forces on the two feet, which a lightly loaded foot cannot hold by friction.
  double moment_length_yaw_m = 0.0;
  DampingOptions damping;
  std::vector<TaskConfig> tasks;
  PostureConfig posture;
  std::vector<GuideConfig> guides;
  BalanceConfig balance;
  SteppingConfig stepping;
  ExoConfig exo;
  std::string source = "<defaults>";

  /// Feet (0), hands (2), head (3) and posture tasks with moderate gains.
  static ControllerConfig Defaults();
};

class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Parses the `controller:` mapping (or the whole document when it has no such key).
/// Unknown keys are errors. Throws ConfigError("file: key: message (allowed ...)").
ControllerConfig ParseControllerConfig(const std::string& yaml_text,
                                       const std::string& source = "<string>");
ControllerConfig LoadControllerConfig(const std::string& path);
/// Range checks (the parsers call it). Throws ConfigError.
void Validate(const ControllerConfig& config);

}  // namespace vh::controller
