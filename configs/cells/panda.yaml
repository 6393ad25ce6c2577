# The emulated tabletop cell the shipped policy was trained in: MuJoCo Menagerie's Franka Panda on
# a table, a bin to place objects in, a fixed depth camera (stands for the paper's D455) and a wrist
# RGB-D camera (stands for its Kinect). The cell frame: the arm's base at the origin, x away from
# it, z up, the table's top at z = 0. Schema: configs/schema/cell-profile.schema.json.
version: 1
name: panda-tabletop
description: "Franka Panda tabletop pick-and-place cell (the demonstrations' cell)."
arm:
  model: franka_panda
  base_xyz_m: [0.0, 0.0, 0.0]
  base_yaw_rad: 0.0
  # Menagerie's ready posture, joint 7 turned a quarter of its range (0.785 rad of +-2.90, datasheet).
  home_joints_rad: [0.0, -0.3, 0.0, -2.2, 0.0, 1.9, 0.7853]
  # Measured by `gadp sim check --cell` (G0 mounted, the posture above): 0.4635, 0, 0.3062.
  home_tcp_m: [0.4635, 0.0, 0.3062]
  # The tool points down (a half turn about y), its jaw closing along y.
  home_tool_quat_wxyz: [0.0, 0.0, 1.0, 0.0]
  # The Panda's joint speed limits (datasheet).
  joint_speed_limit_rad_s: [2.175, 2.175, 2.175, 2.175, 2.61, 2.61, 2.61]
  servo:
    # Menagerie's Panda joint servo gains; its torque limits: 87 N m (joints 1-4), 12 N m (5-7),
    # the datasheet's.
    kp: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]
    kv_per_kp: 0.1
    force_limit_nm: [87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0]
  limits:
    # The emulated arm clamps every larger step of one 0.5 s action.
    step_m: 0.05
    # 0.1 rad per 0.5 s action is 0.2 rad/s, under a tenth of the Panda's wrist joint speed limit
    # (2.61 rad/s, datasheet).
    yaw_step_rad: 0.1
    # A quarter turn either way from home keeps joint 7 (home 0.785 rad) inside its +-2.90 rad.
    yaw_rad: 1.5707963267948966
    target_min_m: [0.2, -0.45, 0.0]
    target_max_m: [0.8, 0.45, 0.6]
    # Measured on this emulator: 1.1 mm at the deepest (the results' "ours w/o G*" section, its
    # lowest clearance 8.9 mm against eps_safe 10 mm: the TCP settles 0.2-0.3 mm under each
    # commanded waypoint and dips 0.7 mm more within an action), plus 0.4 mm of margin.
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
