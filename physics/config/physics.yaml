# vh-physics configuration. Every key is optional (defaults shown); unknown keys are errors.
# Paths are relative to this file.
mode: realtime                 # realtime (1 kHz wall clock) | lockstep (waits for command k)
manikin:                       # a URDF, or generated from anthropometry when urdf is empty
  urdf: ""
  role_map: ""
  stature_m: 1.75              # [0.5, 2.5]
  mass_kg: 75.0                # [10, 300]
  sex: male                    # male | female
scene: ../scenes/table_lean.yaml   # "" = just the floor
bus:                           # QoS profile names (deploy/qos); set/file/domain: command line
  state_profile: stream
  command_profile: stream
lockstep:
  repeat_s: 0.002              # re-publish state k after this wait (lost samples)
  timeout_s: 1.0               # no command k within this: fault (safe hold for one step)
  start_after: []              # services (health names) that must be ready before step 0
  start_readers: 0             # state readers that must be matched before step 0
  start_timeout_s: 60          # start barrier: give up (exit 2) after this
  schedule: sequential         # sequential (step k applies the answer to state k) | pipelined
                               # (step k applies the answer to state k-1: physics and
                               # controller compute at the same time; controller: node.lockstep_schedule)
  end_linger_s: 2.0            # after max_steps: re-publish the final state this long (or until no reader / SIGINT)
max_steps: 0                   # 0: run until SIGINT/SIGTERM
world:
  step_s: 0.001                # (0, 0.02]
  gravity_z: -9.81
  self_collision: true         # non-adjacent manikin segments
  collision_margin_m: 0.002    # [0, 0.05]
  contact_breaking_m: 0.004    # [0, 0.1]
  manikin_friction: 0.9        # [0, 10]
  manikin_restitution: 0.0     # [0, 1]
  joint_damping_scale: 1.0     # x the model's joint damping
  max_joint_velocity: 100.0    # rad/s
  use_joint_limits: true
  spherical_joints: false      # true: each 3-revolute chain (hips, spine, neck) is one spherical
                               # Bullet link; state/commands keep the three angles (README)
  broadphase: dbvt             # dbvt | sap | simple
  solver:
    iterations: 10             # [1, 1000] (20: joint limits tighter in violent whole-body motion)
    erp: 0.2                   # contact error reduction [0, 1]
    erp_joint_limit: 0.2
    cfm: 0.0
    split_impulse: true
    split_impulse_threshold: -0.02
    least_squares_residual: 0.0
    friction_directions: 2     # 2: full tangent plane (MuJoCo condim 3); 1: Bullet default
posture_hold:                  # built-in PD + gravity compensation: run without a controller
  enabled: false
  kp_per_effort: 4.0           # kp_i = kp_per_effort * effort_limit_i [1/rad]
  kd_per_effort: 0.15          # kd_i = kd_per_effort * effort_limit_i [s/rad]
  gravity_compensation: true
  stance_compensation: true    # the feet carry the body weight
safe_hold:                     # when commands are stale
  stale_after_s: 0.01
  kp_per_effort: 2.0
  kd_per_effort: 0.2
  resume_ramp_s: 0.1           # blend back to the commands
