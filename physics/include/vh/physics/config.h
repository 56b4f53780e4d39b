#pragma once
// Configuration of the physics world and of the physics node: plain structs with defaults,
// loaded from one YAML file (physics/config/physics.yaml documents every key) and
// validated once. Errors name the file, the key and the allowed range.
#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

namespace vh::physics {

/// Bullet's constraint solver settings (sequential impulse on the multibody).
struct SolverConfig {
  int iterations = 10;             // [1, 1000]: PGS iterations per step
  double erp = 0.2;                // [0, 1]: contact error reduction (Baumgarte)
  double erp_joint_limit = 0.2;    // [0, 1]
  double cfm = 0.0;                // [0, 1]: constraint force mixing
  double split_impulse_threshold = -0.02;  // penetration [m] beyond which split impulse acts
  bool split_impulse = true;       // position correction that adds no momentum
  double least_squares_residual = 0.0;     // early exit of the iterations (0: never)
  // Friction rows per contact point: 2 = the full tangent plane (like MuJoCo's condim 3);
  // 1 = Bullet's default, only along the sliding direction (cheaper, less exact).
  int friction_directions = 2;             // 1 | 2
};

/// The simulated world.
struct WorldConfig {
  double step_s = 0.001;           // (0, 0.02]
  double gravity_z = -9.81;        // m/s^2, world z
  SolverConfig solver;
  bool self_collision = true;      // between non-adjacent manikin segments
  double collision_margin_m = 0.002;       // [0, 0.05]: Bullet contact margin of shapes
  double contact_breaking_m = 0.004;       // [0, 0.1]: contact kept while this far apart
  double manikin_friction = 0.9;   // [0, 10]: friction of the manikin's colliders
  double manikin_restitution = 0.0;        // [0, 1]
  double joint_damping_scale = 1.0;        // [0, 100]: x the model's per-joint damping
  double max_joint_velocity = 100.0;       // rad/s, Bullet's clamp (safety net)
  bool use_joint_limits = true;
  // Build each 3-revolute chain of the manikin (hips, spine, neck: two massless links and a
  // segment, orthogonal axes through one point) as ONE spherical Bullet link instead of
  // three revolutes: fewer links, so every contact and limit row costs less. The state keeps
  // the model's three angles and rates per chain, the command its three torques (mapped to
  // the joint's generalized force of equal power), each angle keeps its limit. Chains whose
  // middle-angle limits come within 20 deg of the singularity (the shoulders' abduction to
  // 180 deg) stay revolute; needs use_joint_limits. See physics/README.md.
  bool spherical_joints = false;
  // Broadphase: "dbvt" (dynamic AABB tree), "sap" (sweep and prune, 3D axis sweep in a
  // +-50 m box) or "simple" (all pairs; fine for a few dozen colliders).
  std::string broadphase = "dbvt";
};

/// Built-in posture hold: tau = kp (q_ref - q) - kd qdot + g(q) (gravity compensation from
/// the manikin's RNEA, base assumed supported). Gains are per unit of the joint's effort
/// limit so one pair of numbers fits joints of every size: kp_i = kp * effort_limit_i.
struct PostureHoldConfig {
  bool enabled = false;            // when true the node runs without a controller
  double kp_per_effort = 4.0;      // [0, 1e3] 1/rad: kp_i = kp_per_effort * effort_i
  double kd_per_effort = 0.15;     // [0, 1e2] s/rad
  bool gravity_compensation = true;
  bool stance_compensation = true; // legs carry the body: weight shared by both feet
};

/// Safe hold when commands are stale: damped hold of the posture at the time commands
/// stopped (same law as the posture hold, typically softer), then a ramp back to the
/// commands when they return (no torque jump).
struct SafeHoldConfig {
  double stale_after_s = 0.01;     // (0, 10]: no fresh command for this long -> safe hold
  double kp_per_effort = 2.0;
  double kd_per_effort = 0.2;
  double resume_ramp_s = 0.1;      // [0, 5]: blend from hold torque to commands
};

/// Physics node: the world plus its DDS edge.
struct NodeConfig {
  enum class Mode { kRealtime, kLockstep };
  Mode mode = Mode::kRealtime;
  // Manikin: a URDF file, or generated from anthropometry when urdf is empty.
  std::string urdf;                // relative to the config file
  std::string role_map;            // optional role map YAML for the URDF
  double stature_m = 1.75;         // [0.5, 2.5] when generated
  double mass_kg = 75.0;           // [10, 300]
  std::string sex = "male";        // male | female
  std::string scene;               // scene YAML, relative to the config file ("" = floor)
  // Bus: QoS profile names (deploy/qos); the profile set, file and domain come from the
  // command line (vh::bus::ServiceCli: --qos-set, --qos-file, --domain).
  std::string state_profile = "stream";
  std::string command_profile = "stream";
  // vh/physics/state_preview: the state of every step that is a multiple of
  // 1 / (step_s preview_rate_hz), for viewers; 0: not published. Key bus.preview_rate_hz.
  double preview_rate_hz = 60.0;
  // Lockstep.
  double lockstep_repeat_s = 0.002;   // re-publish state k after this wait
  double lockstep_timeout_s = 1.0;    // total wait for command k; beyond: fault
  // Lockstep start (issue 20): step 0 is not simulated before every service named here has
  // reported itself ready on vh/system/health (state running or degraded) and the state
  // writer has matched at least start_readers readers; waits at most start_timeout_s, then
  // fails with the names still missing. Empty list and 0 readers: start at once.
  std::vector<std::string> lockstep_start_after;
  int lockstep_start_readers = 0;
  double lockstep_start_timeout_s = 60.0;
  // Lockstep schedule (DESIGN section 4), key lockstep.schedule:
  //  - sequential: state k out, wait for the command answering state k, step with it;
  //  - pipelined: state k out, then step with the command answering state k - 1 while the
  //    controller computes the answer to state k (one step of command delay, as on a real
  //    robot), so physics and controller compute at the same time. Step 0 has no answer
  //    yet and applies the safe hold's torque (a function of the state alone:
  //    deterministic). Both schedules are bit-identical across runs.
  enum class Schedule { kSequential, kPipelined };
  Schedule lockstep_schedule = Schedule::kSequential;
  /// Steps between the state a command answers and the step that applies it (0 or 1).
  int CommandDelaySteps() const noexcept { return lockstep_schedule == Schedule::kPipelined ? 1 : 0; }
  // Lockstep end: after max_steps the final state is re-published (backing off like
  // repeat_s) for up to end_linger_s or until no state reader is matched or SIGINT: the
  // state topic is best effort, and a final state lost on a loaded machine left the probe
  // waiting for a run that had ended (a CI failure of scenario_locomotion_walk_mass).
  double lockstep_end_linger_s = 2.0;
  // Realtime mode: SCHED_FIFO + mlockall when permitted (vh-physics --realtime).
  bool rt_scheduling = false;
  // Run length (0 = until SIGINT/SIGTERM).
  uint64_t max_steps = 0;
  WorldConfig world;
  PostureHoldConfig posture_hold;
  SafeHoldConfig safe_hold;
  std::string source;              // config file, for messages
};

/// Error in a config file; what() names file, key and the allowed range.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Loads and validates the node config (all keys optional; unknown keys are errors).
NodeConfig LoadNodeConfig(const std::string& path);
NodeConfig ParseNodeConfig(const std::string& yaml_text, const std::string& source,
                           const std::string& base_dir = ".");

/// Throws ConfigError when a value is out of range (the loaders call it).
void Validate(const WorldConfig& c, const std::string& source = "<WorldConfig>");

}  // namespace vh::physics
