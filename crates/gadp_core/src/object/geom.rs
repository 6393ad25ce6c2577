//! The primitives an object is built of, in its body frame (metres), and their extents.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::{
    OBJECT_DIMENSION_MIN_M, OBJECT_EXTENT_MAX_M, OBJECT_MESH_SCALE_MAX, OBJECT_MESH_SCALE_MIN,
};
use crate::rules::{check_unit_quaternion, each_in_range, in_range, Checked, Violation};

/// The mesh file kinds MuJoCo reads that the object format accepts.
pub const MESH_EXTENSIONS: [&str; 2] = [".stl", ".obj"];

fn unit_scale() -> [f64; 3] {
    [1.0; 3]
}

fn identity() -> [f64; 4] {
    [1.0, 0.0, 0.0, 0.0]
}

/// One primitive of an object. MuJoCo builds each as its geom of that type.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Geom {
    /// A box, turned by `quat_wxyz` in the body frame.
    Box {
        /// Half extents along its own x, y, z, in metres.
        half_size_m: [f64; 3],
        /// Centre, in metres.
        #[serde(default)]
        pos_m: [f64; 3],
        /// Its turn, a unit quaternion (w, x, y, z).
        #[serde(default = "identity")]
        quat_wxyz: [f64; 4],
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
    /// A triangle mesh (MuJoCo collides with its convex hull): the file's points scaled, turned by
    /// `quat_wxyz` and moved by `pos_m`. Its extent is stated, since the core reads no mesh files:
    /// the emulator checks the built mesh against it (`gadp sim check --object`).
    Mesh {
        /// `robosuite:PATH` (a file of robosuite's wheel under `models/assets/`) or a path relative
        /// to the object file; `.stl` or `.obj`.
        asset: String,
        /// Scale along the mesh file's x, y, z.
        #[serde(default = "unit_scale")]
        scale: [f64; 3],
        /// Where the file's origin goes, in metres.
        #[serde(default)]
        pos_m: [f64; 3],
        /// The mesh's turn in the body frame, a unit quaternion (w, x, y, z).
        #[serde(default = "identity")]
        quat_wxyz: [f64; 4],
        /// The lower corner of the box around the placed mesh, body frame, in metres.
        extent_min_m: [f64; 3],
        /// Its upper corner, in metres.
        extent_max_m: [f64; 3],
    },
}

/// The rotation matrix of a unit quaternion (w, x, y, z), rows first.
fn rotation(q: [f64; 4]) -> [[f64; 3]; 3] {
    let [w, x, y, z] = q;
    [
        [
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y - w * z),
            2.0 * (x * z + w * y),
        ],
        [
            2.0 * (x * y + w * z),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z - w * x),
        ],
        [
            2.0 * (x * z - w * y),
            2.0 * (y * z + w * x),
            1.0 - 2.0 * (x * x + y * y),
        ],
    ]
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
            Geom::Box {
                half_size_m,
                pos_m,
                quat_wxyz,
            } => {
                // The turned box's half extent along each body axis: |R| times the half sizes.
                let r = rotation(quat_wxyz);
                let half =
                    std::array::from_fn(|a| (0..3).map(|b| r[a][b].abs() * half_size_m[b]).sum());
                around(pos_m, half)
            }
            Geom::Cylinder {
                radius_m,
                half_height_m,
                pos_m,
            } => around(pos_m, [radius_m, radius_m, half_height_m]),
            Geom::Sphere { radius_m, pos_m } => around(pos_m, [radius_m; 3]),
            Geom::Mesh {
                extent_min_m,
                extent_max_m,
                ..
            } => (extent_min_m, extent_max_m),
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
            Geom::Box {
                half_size_m,
                pos_m,
                quat_wxyz,
            } => {
                each_in_range(&at("half_size_m"), &half_size_m, min, max, "m")?;
                each_in_range(&at("pos_m"), &pos_m, -max, max, "m")?;
                check_unit_quaternion(&at("quat_wxyz"), &quat_wxyz)?;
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
            Geom::Mesh {
                ref asset,
                scale,
                pos_m,
                quat_wxyz,
                extent_min_m,
                extent_max_m,
            } => {
                let named = asset.trim_start_matches("robosuite:");
                let stem = named.rsplit('/').next().unwrap_or("");
                let kind = MESH_EXTENSIONS.iter().find(|e| stem.ends_with(*e));
                if kind.is_none_or(|e| stem.len() == e.len()) {
                    return Err(Violation::new(
                        at("asset"),
                        asset,
                        format!("must name a mesh file, one of {MESH_EXTENSIONS:?}"),
                    ));
                }
                let (lo, hi) = (OBJECT_MESH_SCALE_MIN, OBJECT_MESH_SCALE_MAX);
                each_in_range(&at("scale"), &scale, lo, hi, "")?;
                each_in_range(&at("pos_m"), &pos_m, -max, max, "m")?;
                check_unit_quaternion(&at("quat_wxyz"), &quat_wxyz)?;
                each_in_range(&at("extent_min_m"), &extent_min_m, -max, max, "m")?;
                each_in_range(&at("extent_max_m"), &extent_max_m, -max, max, "m")?;
                if (0..3).any(|a| extent_max_m[a] - extent_min_m[a] < min) {
                    return Err(Violation::new(
                        at("extent_max_m"),
                        extent_max_m,
                        format!(
                            "must exceed extent_min_m {extent_min_m:?} by {min} m on every axis"
                        ),
                    ));
                }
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
