# vh-controller for this scenario (expanded by ./vh demo).
node:
  mode: "{mode}"
  urdf: "{urdf}"
  target_wait_s: 0.5
  state_wait_s: 2.0
controller:
  step_s: 0.001
  gravity_compensation: true
  # Task forces as joint torques only: their base part would be pushed off the ground by
  # the legs like an external pull at the hand (controller/README.md).
  task_base_wrench: none
  tasks:
    - {name: left_foot,  target: left_foot,  level: 0,
       position: {kp: 2000, kd: 80}, orientation: {kp: 200, kd: 8}}
    - {name: right_foot, target: right_foot, level: 0,
       position: {kp: 2000, kd: 80}, orientation: {kp: 200, kd: 8}}
    # The pelvis's current pose, held above the hands: with task_base_wrench none it acts
    # through the priorities only (the hands work in its dynamically consistent null
    # space, so they do not drag the pelvis); its own force has no joint part.
    - {name: pelvis, target: pelvis, level: 1, hold: true,
       position: {kp: 2000, kd: 100}, orientation: {kp: 500, kd: 40}}
    - {name: left_hand,  target: left_hand,  level: 2, max_force_N: 30,
       position: {kp: 300, kd: 25}, orientation: {kp: 5, kd: 0.2}}
    - {name: right_hand, target: right_hand, level: 2, max_force_N: 30,
       position: {kp: 300, kd: 25}, orientation: {kp: 5, kd: 0.2}}
    - {name: head, target: head, level: 3, orientation: {kp: 10, kd: 0.5}}
  posture: {enabled: true, kp: 30, kd: 3}
  guides: []
  balance:
    enabled: true
    min_normal_N: 30    # each held foot keeps pressing: no fast drop of the body
    support: ellipse
    margin_m: 0.01
