//! What stands on the table: the table itself, the bin objects go into, and the region objects
//! are placed in. The cell frame has the table's top at z = 0.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::constraints::KeepOutBox;
use crate::limits::*;
use crate::rules::{each_in_range, in_range, inside, ordered, Checked, Violation};

/// The table: a slab whose top is the cell frame's z = 0.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Table {
    /// Centre of the top, in metres.
    pub center_xy_m: [f64; 2],
    /// Half extents (x, y, thickness / 2), in metres.
    pub half_size_m: [f64; 3],
}

impl Table {
    /// The top's `(min, max)` corners in x and y.
    pub fn top_xy_m(&self) -> ([f64; 2], [f64; 2]) {
        let (c, h) = (self.center_xy_m, self.half_size_m);
        ([c[0] - h[0], c[1] - h[1]], [c[0] + h[0], c[1] + h[1]])
    }

    fn validate(&self) -> Checked {
        let c = COORDINATE_LIMIT_M;
        each_in_range("table.center_xy_m", &self.center_xy_m, -c, c, "m")?;
        each_in_range(
            "table.half_size_m",
            &self.half_size_m,
            TABLE_HALF_SIZE_MIN_M,
            TABLE_HALF_SIZE_MAX_M,
            "m",
        )
    }
}

/// An open box on the table, four walls on a floor slab.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Bin {
    /// Centre, in metres.
    pub center_xy_m: [f64; 2],
    /// Half the inside width (square), in metres.
    pub inner_half_m: f64,
    /// Wall height above the table, in metres.
    pub wall_height_m: f64,
    /// Wall and floor thickness, in metres.
    pub wall_thickness_m: f64,
}

impl Bin {
    /// The floor slab's `(min, max)` corners (it spans the walls' outer edges).
    pub fn floor_box(&self) -> KeepOutBox {
        let (t, r) = (self.wall_thickness_m, self.inner_half_m);
        let [x, y] = self.center_xy_m;
        KeepOutBox {
            min: [x - r - t, y - r - t, 0.0],
            max: [x + r + t, y + r + t, t],
        }
    }

    /// The four walls: the two along y first (at +x, -x), then the two along x (at +y, -y),
    /// the x walls spanning the y walls' ends.
    pub fn wall_boxes(&self) -> [KeepOutBox; 4] {
        let (h, t, r) = (self.wall_height_m, self.wall_thickness_m, self.inner_half_m);
        let [x, y] = self.center_xy_m;
        let wall = |cx: f64, cy: f64, sx: f64, sy: f64| KeepOutBox {
            min: [x + cx - sx, y + cy - sy, 0.0],
            max: [x + cx + sx, y + cy + sy, h],
        };
        [
            wall(r + t / 2.0, 0.0, t / 2.0, r + t),
            wall(-r - t / 2.0, 0.0, t / 2.0, r + t),
            wall(0.0, r + t / 2.0, r, t / 2.0),
            wall(0.0, -r - t / 2.0, r, t / 2.0),
        ]
    }

    /// The bin as the fingers must stay out of it: its walls, then its floor (without the
    /// floor a finger above the bin could come down to the floor's top and miss eps_safe above
    /// the surface below it).
    pub fn keepout_boxes(&self) -> Vec<KeepOutBox> {
        let mut boxes = self.wall_boxes().to_vec();
        boxes.push(self.floor_box());
        boxes
    }

    /// Outer footprint `(min, max)` in x and y.
    pub fn footprint_xy_m(&self) -> ([f64; 2], [f64; 2]) {
        let f = self.floor_box();
        ([f.min[0], f.min[1]], [f.max[0], f.max[1]])
    }

    fn validate(&self) -> Checked {
        let c = COORDINATE_LIMIT_M;
        each_in_range("bin.center_xy_m", &self.center_xy_m, -c, c, "m")?;
        in_range(
            "bin.inner_half_m",
            self.inner_half_m,
            BIN_DIMENSION_MIN_M,
            BIN_DIMENSION_MAX_M,
            "m",
        )?;
        in_range(
            "bin.wall_height_m",
            self.wall_height_m,
            BIN_DIMENSION_MIN_M,
            BIN_DIMENSION_MAX_M,
            "m",
        )?;
        in_range(
            "bin.wall_thickness_m",
            self.wall_thickness_m,
            FINGER_DIMENSION_MIN_M,
            BIN_DIMENSION_MAX_M,
            "m",
        )
    }
}

/// Where objects are put: a fixed position, and the region a randomised pose is drawn from.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct ObjectRegion {
    /// The fixed pose's position, in metres.
    pub fixed_xy_m: [f64; 2],
    /// Lower corner of the randomised region, in metres.
    pub region_min_xy_m: [f64; 2],
    /// Upper corner of the randomised region, in metres.
    pub region_max_xy_m: [f64; 2],
    /// A randomised object turns uniformly within +- this about the vertical, in radians.
    #[schemars(range(min = 0.0, max = std::f64::consts::PI))]
    pub yaw_range_rad: f64,
}

impl ObjectRegion {
    fn validate(&self) -> Checked {
        let c = COORDINATE_LIMIT_M;
        each_in_range("objects.fixed_xy_m", &self.fixed_xy_m, -c, c, "m")?;
        each_in_range("objects.region_min_xy_m", &self.region_min_xy_m, -c, c, "m")?;
        each_in_range("objects.region_max_xy_m", &self.region_max_xy_m, -c, c, "m")?;
        ordered(
            "objects.region_max_xy_m",
            &self.region_min_xy_m,
            &self.region_max_xy_m,
        )?;
        in_range(
            "objects.yaw_range_rad",
            self.yaw_range_rad,
            0.0,
            std::f64::consts::PI,
            "rad",
        )
    }
}

/// The table, the bin and the object region, and how they sit relative to each other.
pub(crate) fn validate_layout(table: &Table, bin: &Bin, objects: &ObjectRegion) -> Checked {
    table.validate()?;
    bin.validate()?;
    objects.validate()?;
    let top = table.top_xy_m();
    let top = (&top.0[..], &top.1[..]);
    let foot = bin.footprint_xy_m();
    inside(
        "bin.center_xy_m",
        (&foot.0, &foot.1),
        top,
        "the table's top",
    )?;
    let region = (&objects.region_min_xy_m[..], &objects.region_max_xy_m[..]);
    inside("objects.region_min_xy_m", region, top, "the table's top")?;
    let fixed = &objects.fixed_xy_m[..];
    inside(
        "objects.fixed_xy_m",
        (fixed, fixed),
        region,
        "the object region",
    )?;
    let apart = (0..2).any(|a| region.1[a] <= foot.0[a] || foot.1[a] <= region.0[a]);
    if !apart {
        return Err(Violation::new(
            "objects.region_min_xy_m",
            (region.0, region.1),
            format!(
                "the object region must not overlap the bin's footprint {:?}..{:?}",
                foot.0, foot.1
            ),
        ));
    }
    Ok(())
}
