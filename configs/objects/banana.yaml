# The unseen banana: a curved chain of five tapering capsules along an 8 cm arc of 1.6 rad, lying
# flat; 14.5 cm end to end, 4 cm thick at its middle. No model in the pipeline trains on it.
version: 1
name: banana
description: "A banana: five tapering capsules along a curved arc (the paper's unseen object)."
split: evaluation
mass_kg: 0.12
friction: [1.0, 0.02, 0.001]
rgba: [0.95, 0.85, 0.2, 1.0]
# The arc's middle lies along body x; turned a quarter turn, it lies across the jaws (world y).
placement_yaw_rad: 1.5707963267948966
geoms:
  - type: capsule
    from_m: [-0.012821567665615475, -0.05738848727196182, 0.0]
    to_m: [0.0024014894089540266, -0.036942334043318634, 0.0]
    radius_m: 0.015
  - type: capsule
    from_m: [0.0024014894089540266, -0.036942334043318634, 0.0]
    to_m: [0.010420078256661448, -0.01274545652913968, 0.0]
    radius_m: 0.0175
  - type: capsule
    from_m: [0.010420078256661448, -0.01274545652913968, 0.0]
    to_m: [0.010420078256661448, 0.012745456529139672, 0.0]
    radius_m: 0.02
  - type: capsule
    from_m: [0.010420078256661448, 0.012745456529139672, 0.0]
    to_m: [0.0024014894089540266, 0.036942334043318634, 0.0]
    radius_m: 0.0175
  - type: capsule
    from_m: [0.0024014894089540266, 0.036942334043318634, 0.0]
    to_m: [-0.012821567665615475, 0.05738848727196182, 0.0]
    radius_m: 0.015
