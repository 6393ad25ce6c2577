# The training object: the demonstrations' pink 5 cm cube.
version: 1
name: block
description: "A 5 cm cube (the demonstrations' object, the only one the shipped policy trained on)."
split: training
mass_kg: 0.1
friction: [1.0, 0.02, 0.001]
rgba: [1.0, 0.45, 0.7, 1.0]
geoms:
  - {type: box, half_size_m: [0.025, 0.025, 0.025]}
