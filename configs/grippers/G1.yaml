# Gripper profile G1 (values from the paper's gripper table; see configs/schema/gripper-profile.schema.json).
# finger.length_m = tcp_length_m - 0.0584 (flange to finger joint) + fingertip_below_tcp_m.
name: G1
kind: printed_fingertips
description: "Franka hand with long 3D-printed fingertips."
tcp_length_m: 0.235
max_width_m: 0.115
min_width_m: 0.035
fingertip_below_tcp_m: 0.0085
finger:
  length_m: 0.1851
  thickness_m: 0.012
  pad_length_m: 0.017
  pad_width_m: 0.018
# The Franka hand's body, measured by `gadp sim check` (its mesh's hull): its reach rounded up, its
# height rounded down. The fingers are boxes, so `finger` and the jaw give their reach.
reach:
  body_m: 0.104
  body_above_tcp_m: 0.169
calibration:
  source: nominal
  tolerance_m: 0.001
