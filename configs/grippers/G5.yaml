# Gripper profile G5 (values from the paper's gripper table; see configs/schema/gripper-profile.schema.json).
# finger.length_m: the 2F-85's own finger (adapter + gripper body make up the rest of tcp_length_m).
name: G5
kind: robotiq_2f85
description: "Robotiq 2F-85 on an adapter flange."
tcp_length_m: 0.16
max_width_m: 0.085
min_width_m: 0.0
fingertip_below_tcp_m: 0.032  # deepest over the stroke, `gadp sim check`: 18.8 mm open, 32.0 mm at 7/8 closed (the linkage swings the tips down)
finger:
  length_m: 0.065
  thickness_m: 0.01
  pad_length_m: 0.0375
  pad_width_m: 0.022
# The 2F-85's follower links stand outboard of its pads (75 mm from the axis open, 53.6 mm is
# all the pads and fingers' thickness give); measured by `gadp sim check`, rounded up.
reach:
  finger_m: 0.075
  body_m: 0.05  # the 2F-85's base on its adapter
  body_above_tcp_m: 0.0409
calibration:
  source: measured
  tolerance_m: 0.001
