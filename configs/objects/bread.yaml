# robosuite's bread mesh (MIT), at its scale: 6 x 5 x 6 cm, a bread roll; 50 g.
version: 1
name: bread
description: "A bread roll (robosuite's mesh)."
split: evaluation
mass_kg: 0.05
friction: [1.0, 0.02, 0.001]
rgba: [0.8, 0.55, 0.3, 1.0]
geoms:
  - {type: mesh, asset: "robosuite:objects/meshes/bread.stl", extent_min_m: [-0.03, -0.025, -0.0291], extent_max_m: [0.03, 0.025, 0.0309]}
