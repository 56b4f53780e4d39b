# Lower-body gait-lab (Plug-in Gait) marker sets in C3D (no arm markers: no hand targets):
# the gateway finds the segments from the labels (--info prints the mapping). Used by
# deploy/scenarios/walk_opensim: the actor's start under the avatar, each target the segment's pose relative to its first frame (orientation: relative), lengths
# from the avatar (0: the avatar's own).
policy: raw
orientation: relative
origin: feet
avatar: {stature_m: 0, arm_length_m: 0, leg_length_m: 0}
targets:
  - {role: pelvis, segment: pelvis}
  - {role: torso, segment: thorax}
  - {role: head, segment: head}
  - {role: left_foot, segment: left_foot, limb_root: left_thigh}
  - {role: right_foot, segment: right_foot, limb_root: right_thigh}
