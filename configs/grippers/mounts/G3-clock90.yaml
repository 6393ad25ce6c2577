# G3 clocked 90 degrees about the flange (issue: SE(3) mounts). The hand's own numbers are G3's (configs/grippers/G3.yaml).
name: G3-clock90
kind: printed_fingertips
description: "Franka hand with wide 3D-printed fingertips."
tcp_length_m: 0.18
max_width_m: 0.1
min_width_m: 0.02
fingertip_below_tcp_m: 0.0085
finger:
  length_m: 0.1301
  thickness_m: 0.012
  pad_length_m: 0.017
  pad_width_m: 0.018
# The Franka hand's body, measured by `gadp sim check` (its mesh's hull): its reach rounded up, its
# height rounded down. The fingers are boxes, so `finger` and the jaw give their reach.
reach:
  body_m: 0.104
  body_above_tcp_m: 0.114
calibration:
  source: nominal
  tolerance_m: 0.001
mount:
  clock_deg: 90.0
