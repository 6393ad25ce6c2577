# robosuite's lemon mesh (MIT) with robosuite's own scale (1.5 along x): 6.8 x 4 x 4 cm;
# 100 g, a lemon's weight. Its long axis lies along body x, across the jaws' travel.
version: 1
name: lemon
description: "A lemon, lying (robosuite's mesh)."
split: evaluation
mass_kg: 0.1
friction: [1.0, 0.02, 0.001]
rgba: [0.95, 0.9, 0.25, 1.0]
geoms:
  - {type: mesh, asset: "robosuite:objects/meshes/lemon.stl", scale: [1.5, 1.0, 1.0], extent_min_m: [-0.0333, -0.02, -0.0199], extent_max_m: [0.0342, 0.02, 0.0201]}
