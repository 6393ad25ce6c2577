# robosuite's can mesh (MIT), at its scale: 5 cm across, 8 cm tall, about a 150 ml mini can;
# 150 g, a full one's weight.
version: 1
name: can
description: "A small soda can, standing (robosuite's mesh)."
split: evaluation
mass_kg: 0.15
friction: [1.0, 0.02, 0.001]
rgba: [0.8, 0.1, 0.1, 1.0]
geoms:
  - {type: mesh, asset: "robosuite:objects/meshes/can.stl", extent_min_m: [-0.025, -0.0251, -0.0403], extent_max_m: [0.025, 0.0249, 0.0397]}
