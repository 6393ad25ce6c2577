# G0 clocked 90 degrees about the flange (issue: SE(3) mounts). The hand's own numbers are G0's (configs/grippers/G0.yaml).
name: G0-clock90
kind: fin_ray
description: "Base gripper: Franka hand with flexible fin-ray fingertips (all demonstrations)."
tcp_length_m: 0.2
max_width_m: 0.08
min_width_m: 0.0
fingertip_below_tcp_m: 0.01
finger:
  length_m: 0.1516
  thickness_m: 0.02
  pad_length_m: 0.02
  pad_width_m: 0.02
# The Franka hand's body, measured by `gadp sim check` (its mesh's hull): its reach rounded up, its
# height rounded down. The fingers are boxes, so `finger` and the jaw give their reach.
reach:
  body_m: 0.104
  body_above_tcp_m: 0.134
calibration:
  source: nominal
  tolerance_m: 0.001
mount:
  clock_deg: 90.0
