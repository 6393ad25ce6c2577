//! The primitives an object is built of, in its body frame (metres), and their extents.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::{OBJECT_DIMENSION_MIN_M, OBJECT_EXTENT_MAX_M};
use crate::rules::{each_in_range, in_range, Checked, Violation};

/// One primitive of an object. MuJoCo builds each as its geom of that type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Geom {
    /// A box, axis-aligned in the body frame.
    Box {
        /// Half extents along x, y, z, in metres.
        half_size_m: [f64; 3],
        /// Centre, in metres.
        #[serde(default)]
        pos_m: [f64; 3],
    },
    /// An upright cylinder (its axis along body z).
    Cylinder {
        /// Radius, in metres.
        radius_m: f64,
        /// Half the height, in metres.
        half_height_m: f64,
        /// Centre, in metres.
        #[serde(default)]
        pos_m: [f64; 3],
    },
    /// A capsule: the segment `from_m`-`to_m` swept by a ball of `radius_m`.
    Capsule {
        /// One end of the axis, in metres.
        from_m: [f64; 3],
        /// The other end, in metres.
        to_m: [f64; 3],
        /// Radius, in metres.
        radius_m: f64,
    },
    /// A ball.
    Sphere {
        /// Radius, in metres.
        radius_m: f64,
        /// Centre, in metres.
        #[serde(default)]
        pos_m: [f64; 3],
    },
}

impl Geom {
    /// The axis-aligned box around the geom in the body frame, `(min, max)`.
    pub fn extent_m(&self) -> ([f64; 3], [f64; 3]) {
        let around = |c: [f64; 3], h: [f64; 3]| {
            (
                [c[0] - h[0], c[1] - h[1], c[2] - h[2]],
                [c[0] + h[0], c[1] + h[1], c[2] + h[2]],
            )
        };
        match *self {
            Geom::Box { half_size_m, pos_m } => around(pos_m, half_size_m),
            Geom::Cylinder {
                radius_m,
                half_height_m,
                pos_m,
            } => around(pos_m, [radius_m, radius_m, half_height_m]),
            Geom::Sphere { radius_m, pos_m } => around(pos_m, [radius_m; 3]),
            Geom::Capsule {
                from_m,
                to_m,
                radius_m,
            } => {
                let lo = std::array::from_fn(|a| from_m[a].min(to_m[a]) - radius_m);
                let hi = std::array::from_fn(|a| from_m[a].max(to_m[a]) + radius_m);
                (lo, hi)
            }
        }
    }

    /// Every dimension at least `OBJECT_DIMENSION_MIN_M`, every coordinate and the whole geom
    /// within `OBJECT_EXTENT_MAX_M` of the body origin; `field` is `geoms[i]`.
    pub(crate) fn validate(&self, field: &str) -> Checked {
        let (min, max) = (OBJECT_DIMENSION_MIN_M, OBJECT_EXTENT_MAX_M);
        let at = |name: &str| format!("{field}.{name}");
        match *self {
            Geom::Box { half_size_m, pos_m } => {
                each_in_range(&at("half_size_m"), &half_size_m, min, max, "m")?;
                each_in_range(&at("pos_m"), &pos_m, -max, max, "m")?;
            }
            Geom::Cylinder {
                radius_m,
                half_height_m,
                pos_m,
            } => {
                in_range(&at("radius_m"), radius_m, min, max, "m")?;
                in_range(&at("half_height_m"), half_height_m, min, max, "m")?;
                each_in_range(&at("pos_m"), &pos_m, -max, max, "m")?;
            }
            Geom::Sphere { radius_m, pos_m } => {
                in_range(&at("radius_m"), radius_m, min, max, "m")?;
                each_in_range(&at("pos_m"), &pos_m, -max, max, "m")?;
            }
            Geom::Capsule {
                from_m,
                to_m,
                radius_m,
            } => {
                each_in_range(&at("from_m"), &from_m, -max, max, "m")?;
                each_in_range(&at("to_m"), &to_m, -max, max, "m")?;
                in_range(&at("radius_m"), radius_m, min, max, "m")?;
                let length = (0..3).map(|a| (to_m[a] - from_m[a]).powi(2)).sum::<f64>();
                if length.sqrt() < min {
                    return Err(Violation::new(
                        at("to_m"),
                        to_m,
                        format!("must lie at least {min} m from from_m (a capsule has a length)"),
                    ));
                }
            }
        }
        let (lo, hi) = self.extent_m();
        if lo.iter().chain(&hi).any(|v| v.abs() > max) {
            return Err(Violation::new(
                field,
                (lo, hi),
                format!("must lie within {max} m of the body origin on every axis"),
            ));
        }
        Ok(())
    }
}
