# An espresso cup with a handle (own shape): a 12-sided wall, 6 cm across, 5.5 cm tall, 4 mm
# thick, on a 5 mm base; the handle sticks out 2.2 cm along body x; 100 g, a ceramic one's weight.
version: 1
name: cup
description: "An espresso cup with a handle."
split: evaluation
mass_kg: 0.1
friction: [1.0, 0.02, 0.001]
rgba: [0.95, 0.95, 0.9, 1.0]
geoms:
  - {type: cylinder, radius_m: 0.028999999999999998, half_height_m: 0.0025, pos_m: [0.0, 0.0, -0.025]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.028, 0.0, 0.0], quat_wxyz: [1.0, 0.0, 0.0, 0.0]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.02425, 0.014, 0.0], quat_wxyz: [0.9659258, 0.0, 0.0, 0.258819]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.014, 0.02425, 0.0], quat_wxyz: [0.8660254, 0.0, 0.0, 0.5]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.0, 0.028, 0.0], quat_wxyz: [0.7071068, 0.0, 0.0, 0.7071068]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.014, 0.02425, 0.0], quat_wxyz: [0.5, 0.0, 0.0, 0.8660254]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.02425, 0.014, 0.0], quat_wxyz: [0.258819, 0.0, 0.0, 0.9659258]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.028, 0.0, 0.0], quat_wxyz: [0.0, 0.0, 0.0, 1.0]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.02425, -0.014, 0.0], quat_wxyz: [-0.258819, 0.0, 0.0, 0.9659258]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.014, -0.02425, 0.0], quat_wxyz: [-0.5, 0.0, 0.0, 0.8660254]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [-0.0, -0.028, 0.0], quat_wxyz: [-0.7071068, 0.0, 0.0, 0.7071068]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.014, -0.02425, 0.0], quat_wxyz: [-0.8660254, 0.0, 0.0, 0.5]}
  - {type: box, half_size_m: [0.002, 0.008, 0.0275], pos_m: [0.02425, -0.014, 0.0], quat_wxyz: [-0.9659258, 0.0, 0.0, 0.258819]}
  - {type: box, half_size_m: [0.01, 0.004, 0.003], pos_m: [0.039, 0.0, 0.015]}
  - {type: box, half_size_m: [0.01, 0.004, 0.003], pos_m: [0.039, 0.0, -0.015]}
  - {type: box, half_size_m: [0.003, 0.004, 0.018], pos_m: [0.046, 0.0, 0.0]}
