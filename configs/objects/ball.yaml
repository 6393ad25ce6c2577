# A 6 cm rubber ball, 50 g. It rolls: nothing in the demonstrations does.
version: 1
name: ball
description: "A 6 cm rubber ball."
split: evaluation
mass_kg: 0.05
friction: [1.0, 0.02, 0.001]
rgba: [0.2, 0.7, 0.3, 1.0]
geoms:
  - {type: sphere, radius_m: 0.03}
