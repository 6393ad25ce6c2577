# The Panda cell with the arm swapped for robosuite's Kinova Gen3: the same table, bin,
# object region and cameras (where the demonstrations had them), so that the policy trained in the
# Panda cell sees the scene it was trained on. The cell frame: the arm's base at the origin, x away
# from it, z up, the table's top at z = 0. Schema: configs/schema/cell-profile.schema.json.
version: 1
name: gen3-tabletop
description: "Kinova Gen3 in the Panda cell's layout (the policy runs zero-shot)."
arm:
  model: kinova_gen3
  # 10 cm nearer the work than the Panda's: from the Panda's base position no target box that
  # holds the object region, the bin and home lies within the Gen3's tool-down reach (its far top
  # corners are missed by centimetres); from here the box below does (`gadp sim check --cell gen3
  # --target-box`).
  base_xyz_m: [0.1, 0.0, 0.0]
  base_yaw_rad: 0.0
  # Solved by IK for the home TCP and tool orientation below (the demonstrations' start), from
  # the seed [0, 0.6, 0, 1.7, 0, 1.0, 1.571]: joints 2, 4, 6 inside their +-2.41, +-2.66,
  # +-2.23 rad; 1, 3, 5 and 7 are continuous.
  home_joints_rad: [-0.0429, 0.11904, -0.02931, 1.54475, 0.00349, 1.47781, 1.49848]
  # The Panda cell's home TCP; the posture above gives 0.4636, 0, 0.3059 (`gadp sim check --cell
  # gen3`, G0 mounted: 0.3 mm off, inside its 1 mm).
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
    # What the Gen3 reaches with the tool down from this base (the object region, the bin and
    # home inside): its IK settles within 0.9 mm of every corner but the two far top ones
    # (4.1 mm). Outside it the wrist nears a singularity and the servos lose the tool (a screen
    # that commanded the fingertips to 0.6, -0.42 in the Panda's box put a pad on the table).
    target_min_m: [0.3, -0.32, 0.0]
    target_max_m: [0.62, 0.32, 0.32]
    # Measured on this arm as for the Panda: with no margin, ours w/o G* (G0..G5, block, 5
    # validation seeds from 200000) kept the fingertips at the floor at the deepest (lowest
    # clearance 10.0 mm against eps_safe 10 mm), with robosuite's joint drive properties
    # (`sim/arms.py`) and the target box above: it needs 0.4 mm (the dip plus the Panda's 0.4 mm);
    # the Panda cell's 1.5 mm stands, 1.1 mm more. (Before both, the wrist oscillated with these
    # gains and a pad touched the table in 5 of 30 episodes: no margin covered it.)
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
