# The Panda cell with the arm swapped for robosuite's KUKA LBR iiwa 7 R800: the same table, bin,
# object region and cameras (where the demonstrations had them), so that the policy trained in the
# Panda cell sees the scene it was trained on. The cell frame: the arm's base at the origin, x away
# from it, z up, the table's top at z = 0. Schema: configs/schema/cell-profile.schema.json.
version: 1
name: iiwa-tabletop
description: "KUKA LBR iiwa 7 in the Panda cell's layout (the policy runs zero-shot)."
arm:
  model: kuka_iiwa7
  base_xyz_m: [0.0, 0.0, 0.0]
  base_yaw_rad: 0.0
  # Solved by IK for the home TCP and tool orientation below (the demonstrations' start), from
  # the seed [0, 0.6, 0, -1.4, 0, 1.1, 0]: every joint well inside its range (+-2.09 to +-3.05 rad).
  home_joints_rad: [0.0, 0.19314, 0.0, -1.63398, 0.0, 1.31452, 0.0]
  # Measured by `gadp sim check --cell` (G0 mounted, the posture above): 0.4635, 0, 0.3062.
  home_tcp_m: [0.4635, 0.0, 0.3062]
  # The tool points down (a half turn about y), its jaw closing along y.
  home_tool_quat_wxyz: [0.0, 0.0, 1.0, 0.0]
  # The iiwa 7 R800's joint speed limits: 98, 98, 100, 130, 140, 180, 180 deg/s (KUKA's data sheet).
  joint_speed_limit_rad_s: [1.710, 1.710, 1.745, 2.269, 2.443, 3.142, 3.142]
  servo:
    # The Panda cell's gains (links of like mass); the torque limits are robosuite's model's motor
    # limits (176, 110 and 40 N m, which it takes from KUKA's brochure).
    kp: [4500.0, 4500.0, 3500.0, 3500.0, 2000.0, 2000.0, 2000.0]
    kv_per_kp: 0.1
    force_limit_nm: [176.0, 176.0, 110.0, 110.0, 110.0, 40.0, 40.0]
  limits:
    # The emulated arm clamps every larger step of one 0.5 s action.
    step_m: 0.05
    # 0.1 rad per 0.5 s action is 0.2 rad/s, far under the iiwa 7's wrist joint speed limit.
    yaw_step_rad: 0.1
    # A quarter turn either way from home keeps joint 7 (home 0 rad) inside its +-3.05 rad.
    yaw_rad: 1.5707963267948966
    # What the iiwa tracks with the tool down (the object region, the bin and home inside; the
    # Panda's box reaches 0.8 m, where the iiwa 7's elbow straightens and the fingertips dipped
    # under the projection's floor in a screen). `gadp sim check --cell iiwa --target-box`: the
    # IK settles within 1.8 mm of every corner.
    target_min_m: [0.37, -0.32, 0.0]
    target_max_m: [0.62, 0.32, 0.34]
    # Measured on this arm as for the Panda: with no margin, ours w/o G* (G0..G5, block, 5
    # validation seeds from 200000) passed its fingertips 1.8 mm under the floor at the deepest
    # (lowest clearance 8.2 mm against eps_safe 10 mm), with the IK then held to the Panda's joint
    # speeds; plus 0.4 mm of margin. With this arm's own speeds the same screen dips 0.9 mm (9.1 mm):
    # the margin stands, 1.3 mm more than it needs. With robosuite's joint drive properties
    # (`sim/arms.py`) and the target box above, it dips 0.2 mm (9.8 mm): 1.6 mm more than it needs.
    tracking_margin_m: 0.0022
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
