# Fig. 10-11: a 1.90 m actor reaching far forward and down, retargeted raw onto a 1.20 m
# avatar: with the balance constraint the CoM stays in the support (delta >= 0) and the
# avatar stays up; without it the same motion breaks the support limit.
duration_s: 9.0
avatar: {stature_m: 1.20, mass_kg: 25, sex: m}
configs: {physics: physics.yaml, controller: controller.yaml}
clip: clip.bvh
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
  - name: balance_on
  - name: balance_off
    overrides:
      controller:
        controller:
          balance: {enabled: false}
probe:
  fall_ratio: 0.8
plots:
  - {file: delta.png, y: delta_over_d2, ylabel: "delta / d^2", title: "dwarf_balance: balance margin (Fig. 11)", ylim: [-2.0, 1.2],
     hlines: [{y: 0.0, color: r, label: "support limit"}]}
  - {file: com_x.png, y: com_x_m, ylabel: "CoM x [m]", title: "dwarf_balance: centre of mass, forward (Fig. 10)"}
  - {file: pelvis_height.png, y: pelvis_z_m, ylabel: "pelvis height [m]", title: "dwarf_balance: pelvis height"}
checks:
  - {variant: balance_on, key: min_delta_over_d2, criterion: ">=-0.001", label: "min delta/d^2 (balance on)"}
  - {variant: balance_on, key: fallen, criterion: "false", label: "fallen (pelvis below 0.8 x standing)"}
  - {variant: balance_off, key: min_delta_over_d2, criterion: "<-0.001", label: "min delta/d^2 (balance off) breaks the limit"}
report: {min_delta_over_d2: "min delta/d^2", min_pelvis_z_m: "min pelvis height [m]"}
