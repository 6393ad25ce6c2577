# A small bowl, a ramekin (own shape): a 16-sided wall, 6.4 cm across, 3 cm tall, 4 mm thick, on a
# 4 mm base; 90 g, a ceramic one's weight.
version: 1
name: bowl
description: "A small bowl (a ramekin)."
split: evaluation
mass_kg: 0.09
friction: [1.0, 0.02, 0.001]
rgba: [0.85, 0.4, 0.3, 1.0]
geoms:
  - {type: cylinder, radius_m: 0.031, half_height_m: 0.002, pos_m: [0.0, 0.0, -0.013]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.03, 0.0, 0.0], quat_wxyz: [1.0, 0.0, 0.0, 0.0]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.02772, 0.01148, 0.0], quat_wxyz: [0.9807853, 0.0, 0.0, 0.1950903]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.02121, 0.02121, 0.0], quat_wxyz: [0.9238795, 0.0, 0.0, 0.3826834]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.01148, 0.02772, 0.0], quat_wxyz: [0.8314696, 0.0, 0.0, 0.5555702]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.0, 0.03, 0.0], quat_wxyz: [0.7071068, 0.0, 0.0, 0.7071068]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.01148, 0.02772, 0.0], quat_wxyz: [0.5555702, 0.0, 0.0, 0.8314696]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.02121, 0.02121, 0.0], quat_wxyz: [0.3826834, 0.0, 0.0, 0.9238795]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.02772, 0.01148, 0.0], quat_wxyz: [0.1950903, 0.0, 0.0, 0.9807853]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.03, 0.0, 0.0], quat_wxyz: [0.0, 0.0, 0.0, 1.0]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.02772, -0.01148, 0.0], quat_wxyz: [-0.1950903, 0.0, 0.0, 0.9807853]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.02121, -0.02121, 0.0], quat_wxyz: [-0.3826834, 0.0, 0.0, 0.9238795]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.01148, -0.02772, 0.0], quat_wxyz: [-0.5555702, 0.0, 0.0, 0.8314696]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [-0.0, -0.03, 0.0], quat_wxyz: [-0.7071068, 0.0, 0.0, 0.7071068]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.01148, -0.02772, 0.0], quat_wxyz: [-0.8314696, 0.0, 0.0, 0.5555702]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.02121, -0.02121, 0.0], quat_wxyz: [-0.9238795, 0.0, 0.0, 0.3826834]}
  - {type: box, half_size_m: [0.002, 0.00647, 0.015], pos_m: [0.02772, -0.01148, 0.0], quat_wxyz: [-0.9807853, 0.0, 0.0, 0.1950903]}
