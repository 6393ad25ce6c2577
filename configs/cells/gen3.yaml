# The Panda cell with the arm swapped for robosuite's Kinova Gen3: the same table, bin,
# object region and cameras (where the demonstrations had them), so that the policy trained in the
# Panda cell sees the scene it was trained on. The cell frame: the arm's base at the origin, x away
# from it, z up, the table's top at z = 0. Schema: configs/schema/cell-profile.schema.json.
version: 1
name: gen3-tabletop
description: "Kinova Gen3 in the Panda cell's layout (the policy runs zero-shot)."
arm:
  model: kinova_gen3
  base_xyz_m: [0.0, 0.0, 0.0]
  base_yaw_rad: 0.0
  # Solved by IK for the home TCP and tool orientation below (the demonstrations' start), from
  # the seed [0, 0.361, 0, 1.225, 0, 1.556, 1.571]: joints 2, 4, 6 inside their +-2.41, +-2.66,
  # +-2.23 rad; 1, 3, 5 and 7 are continuous.
  home_joints_rad: [-0.04647, 0.36085, -0.01113, 1.22521, 0.00394, 1.55555, 1.51387]
  # Measured by `gadp sim check --cell` (G0 mounted, the posture above): 0.4635, 0, 0.3062.
  home_tcp_m: [0.4635, 0.0, 0.3062]
  # The tool points down (a half turn about y), its jaw closing along y.
  home_tool_quat_wxyz: [0.0, 0.0, 1.0, 0.0]
  # The Gen3's joint speed limits: 1.39 rad/s (large actuators, joints 1-4), 1.22 rad/s (small, 5-7)
  # (Kinova's user guide).
  joint_speed_limit_rad_s: [1.39, 1.39, 1.39, 1.39, 1.22, 1.22, 1.22]
  servo:
    # The Panda cell's gains; the torque limits are robosuite's model's motor limits (32 N m joints
    # 1-5, 13 N m joints 6-7).
    kp: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]
    kv_per_kp: 0.1
    force_limit_nm: [32.0, 32.0, 32.0, 32.0, 32.0, 13.0, 13.0]
  limits:
    # The emulated arm clamps every larger step of one 0.5 s action.
    step_m: 0.05
    # 0.1 rad per 0.5 s action is 0.2 rad/s, far under the Gen3's wrist joint speed limit.
    yaw_step_rad: 0.1
    # A quarter turn either way from home (joint 7 is continuous).
    yaw_rad: 1.5707963267948966
    target_min_m: [0.2, -0.45, 0.0]
    target_max_m: [0.8, 0.45, 0.6]
    # Not measurable yet: with no margin, ours w/o G* (G0..G5, block, 5 validation seeds from
    # 200000) passed the fingertips up to 10.7 mm under the floor (a pad on the table in 5 of 30
    # episodes, all on seed 200000's far-corner pose; 11.3 mm in 3 before the IK took this arm's
    # joint speeds), more than any margin a cell may state (10 mm). The Panda cell's 1.5 mm stands
    # in; the cell is not yet safe to rely on.
    tracking_margin_m: 0.0015
table:
  center_xy_m: [0.45, 0.0]
  half_size_m: [0.7, 0.7, 0.02]
bin:
  center_xy_m: [0.48, 0.2]
  inner_half_m: 0.09
  wall_height_m: 0.06
  wall_thickness_m: 0.01
objects:
  fixed_xy_m: [0.5, -0.08]
  region_min_xy_m: [0.44, -0.15]
  region_max_xy_m: [0.58, -0.02]
  yaw_range_rad: 0.3
cameras:
  front:
    position_m: [1.15, 0.05, 0.6]
    target_m: [0.5, 0.05, 0.0]
    fovy_deg: 50.0
    size_px: [240, 320]
  wrist:
    # On the hand's side, looking down along the tool (the flange frame's z).
    position_m: [0.075, 0.0, 0.03]
    quat_wxyz: [0.0, 1.0, 0.0, 0.0]
    fovy_deg: 70.0
    size_px: [120, 160]
  crop_min_m: [0.2, -0.4, 0.004]
  crop_max_m: [0.85, 0.45, 0.45]
safety:
  eps_safe_m: 0.01
  keepout_boxes: []
