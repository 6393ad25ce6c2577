# A flat bar with rounded ends (own shape): 11 cm long along body x, 2 cm wide, 2.5 cm tall; 40 g,
# a wooden one's weight.
version: 1
name: bar
description: "A flat bar with rounded ends."
split: evaluation
mass_kg: 0.04
friction: [1.0, 0.02, 0.001]
rgba: [0.6, 0.45, 0.3, 1.0]
geoms:
  - {type: box, half_size_m: [0.045, 0.01, 0.0125]}
  - {type: cylinder, radius_m: 0.01, half_height_m: 0.0125, pos_m: [0.045, 0.0, 0.0]}
  - {type: cylinder, radius_m: 0.01, half_height_m: 0.0125, pos_m: [-0.045, 0.0, 0.0]}
