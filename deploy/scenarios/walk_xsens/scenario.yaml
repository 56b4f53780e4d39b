# Xsens MVN BVH export (240 Hz): stand 2 s, start, walk 4.9 m, stop, stand.
# A real clip on three avatars (issue 13): the avatar starts from its standing pose and
# follows the actor with its own steps (stepping on). Acceptance of issue 13 below; the
# locomotion measures are defined in deploy/measure/include/vh/measure/locomotion.h.
duration_s: 9.8
avatars:
  - {name: s120, stature_m: 1.20, mass_kg: 30, sex: m}
  - {name: s175, stature_m: 1.75, mass_kg: 64, sex: m}
  - {name: s195, stature_m: 1.95, mass_kg: 80, sex: m}
needs_shared_data: mocap/train/xsens_retargettoolbox_walk001_stand_start_walk_stop.bvh
bench: locomotion          # a row per avatar in ./vh bench locomotion
walking: true
configs: {physics: ../walk_cmu/physics.yaml, controller: ../walk_cmu/controller.yaml}
clip: "{shared_data}/mocap/train/xsens_retargettoolbox_walk001_stand_start_walk_stop.bvh"
gateway: "{root}/mocap_gateway/config/xsens_mvn_bvh.yaml"
services:
  - name: physics
    bin: vh-physics
    args: [--config, "{cfg_physics}"]
  - name: controller
    bin: vh-controller
    args: [--config, "{cfg_controller}"]
  - name: mocap_gateway
    bin: vh-mocap-gateway
    args: [--file, "{clip}", --config, "{gateway}", --no-progress]
    mode_flag_lockstep: [--mode, lockstep]
    mode_flag_realtime: [--mode, realtime]
variants:
  - name: walk
    overrides:
      controller:
        controller:
          # The stepping options measured best on the real clips (controller/README.md,
          # "Stepping"), the same in every real-clip scenario.
          stepping: {enabled: true, unload_max_s: 2.5, use_capture_point: true,
                     pelvis_follow_accel_mps2: 2, pelvis_follow_com: true,
                     catch_after_s: 0.02, descend_always: true}
          # The feet's pressure moved inside their soles before the LCP (controller/README.md,
          # "Stepping"): 1 fall in 162 perturbed runs of the 27 real-clip rows, 15 without.
          balance: {criterion: capture_point, distribute_feet_wrench: true}
          # A foot's yaw moment weighted as 0.05 m of force, not 0.02 m (controller/README.md,
          # "Stepping"): the tasks' yaw moments in a turn were realised as opposite
          # horizontal forces on the feet that a landing foot could not hold.
          moment_length_yaw_m: 0.05
probe:
  fall_ratio: 0.8
plots:
  - {file: pelvis_height.png, y: pelvis_z_m, ylabel: "pelvis height [m]", title: "walk_xsens: pelvis height"}
checks:  # goal: true = issue 13's acceptance, printed, not yet met (the exit code ignores it)
  - {variant: walk, key: fallen, criterion: "false", label: "fallen (pelvis < 0.8 standing or a link on the floor)", goal: true}
  - {variant: walk, key: completed, criterion: "true", label: "ran to the end"}
  - {variant: walk, key: unrequested_lift_offs, criterion: "==0", label: "no foot lifted but by the actor's step", goal: true}
  - {variant: walk, key: both_feet_airborne_s, criterion: "<=0", label: "never both feet in the air [s]", goal: true}
  - {variant: walk, key: avatar_steps, criterion: ">=key:actor_steps", label: "avatar steps >= actor steps", goal: true}
  - {variant: walk, key: landing_err_p50_m, criterion: "<=0.03", label: "landing error p50 [m]", goal: true}
  - {variant: walk, key: landing_err_p95_m, criterion: "<=0.08", label: "landing error p95 [m]", goal: true}
  - {variant: walk, key: slip_max_m, criterion: "<=0.01", label: "stance slip [m]", goal: true}
  - {variant: walk, key: lag_p50_s, criterion: "<=0.15", label: "step lag p50 [s]", goal: true}
  - {variant: walk, key: pelvis_err_p95_m, criterion: "<=0.25", label: "pelvis path error p95 [m]", goal: true}
  - {variant: walk, key: hand_err_p50_m, criterion: "<=0.15", label: "hand error p50 where in reach [m]", goal: true}
report: {actor_steps: "actor steps", avatar_steps: "avatar steps", refused_lift_offs: "refused lift-offs",
         landing_err_p95_m: "landing error p95 [m]", lag_p50_s: "step lag p50 [s]", pelvis_err_p95_m: "pelvis path error p95 [m]",
         hand_err_p95_m: "hand error p95 where in reach [m]", hand_in_reach_fraction: "share of steps with a hand in reach",
         min_delta_over_d2_double: "min delta/d^2, double support", min_delta_over_d2_single: "min delta/d^2, single support",
         min_capture_point_margin_m: "min capture-point margin [m]"}
