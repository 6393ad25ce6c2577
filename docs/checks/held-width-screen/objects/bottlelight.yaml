# robosuite's bottle mesh (MIT), shortened to 12 cm (scale 0.75 along its length), lying along
# body x: 12 x 5.9 x 5.5 cm, about a 200 ml plastic bottle; 220 g, a full one's weight.
version: 1
name: bottlelight
description: "A small bottle, lying (robosuite's mesh)."
split: evaluation
mass_kg: 0.1
friction: [1.0, 0.02, 0.001]
rgba: [0.3, 0.6, 0.9, 1.0]
geoms:
  - {type: mesh, asset: "robosuite:objects/meshes/bottle.stl", scale: [1.0, 1.0, 0.75], quat_wxyz: [0.7071068, 0.0, 0.7071068, 0.0], extent_min_m: [-0.0486, -0.0293, -0.0276], extent_max_m: [0.0714, 0.0293, 0.0276]}
