# robosuite's milk carton mesh (MIT), shortened to 12 cm (scale 0.75 along its length), lying
# along body x: 4.4 x 4.4 x 12 cm, about a 200 ml carton; 210 g, a full one's weight.
version: 1
name: milk
description: "A small milk carton, lying (robosuite's mesh)."
split: evaluation
mass_kg: 0.21
friction: [1.0, 0.02, 0.001]
rgba: [0.9, 0.9, 0.95, 1.0]
geoms:
  - {type: mesh, asset: "robosuite:objects/meshes/milk.stl", scale: [1.0, 1.0, 0.75], quat_wxyz: [0.7071068, 0.0, 0.7071068, 0.0], extent_min_m: [-0.0508, -0.0221, -0.0221], extent_max_m: [0.0692, 0.0221, 0.0221]}
