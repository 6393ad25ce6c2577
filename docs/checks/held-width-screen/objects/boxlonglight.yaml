version: 1
name: boxlonglight
description: "Diagnostic: a box the bottle's size."
split: evaluation
mass_kg: 0.1
friction: [1.0, 0.02, 0.001]
rgba: [0.3, 0.6, 0.9, 1.0]
geoms:
  - {type: box, half_size_m: [0.06, 0.029, 0.0276]}
