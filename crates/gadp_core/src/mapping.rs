//! Gripper mapping (paper eq. 5): what the policy, trained with the base gripper G0, should see
//! when another gripper Gi is mounted.
//!
//! # Sign convention
//!
//! The robot reports the end-effector height `z` in the base gripper's TCP frame: the arm's
//! end-effector frame stays configured for G0 (flange + `tcp_length(G0)` along the tool axis)
//! whichever gripper is mounted, exactly as when the demonstrations were recorded. With the tool
//! pointing down, the mounted gripper's real TCP is then at
//!
//! `z' = z + dh`, with `dh = tcp_length(G0) - tcp_length(Gi)`,
//!
//! and that is the height fed to the policy: it keeps meaning "where the fingers are", as it did
//! for G0 in the demonstrations. Worked examples (G0 has a 0.200 m TCP length):
//!
//! * G1 (0.235 m, 3.5 cm longer): `dh = -0.035 m`. With the arm where G0's TCP would be 5 cm
//!   above the block, G1's fingers are only 1.5 cm above it, and the policy is told so; it stops
//!   descending 3.5 cm earlier, instead of driving G1 into the table.
//! * G4 (0.160 m, 4 cm shorter): `dh = +0.040 m`. The policy sees the TCP 4 cm higher than the
//!   G0 reading and descends 4 cm further, so the short fingers reach the block.
//!
//! Widths scale by `alpha = max_width(G0) / max_width(Gi)`: `g' = alpha * g`, so a fully open Gi
//! reads as a fully open G0 (G1: `alpha = 0.080 / 0.115 = 0.696`).

use crate::profile::GripperProfile;

/// Column of the height in a proprio row `(x, y, z, roll, pitch, yaw, width)`.
pub const PROPRIO_Z_COLUMN: usize = 2;
/// Column of the tool yaw in a proprio row `(x, y, z, roll, pitch, yaw, width)`.
pub const PROPRIO_YAW_COLUMN: usize = 5;
/// Column of the jaw width in a proprio row `(x, y, z, roll, pitch, yaw, width)`.
pub const PROPRIO_WIDTH_COLUMN: usize = 6;
/// Width of a proprio row.
pub const PROPRIO_DIM: usize = 7;
/// Width of an action row `(dx, dy, dz, droll, dpitch, dyaw, open, close)`: a relative TCP
/// motion and the gripper's open and close scores.
pub const ACTION_DIM: usize = 8;

/// The calibrated mapping from a mounted gripper to the base gripper's observation basis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperMapping {
    /// `dh = tcp_length(base) - tcp_length(mounted)`, in metres.
    pub height_offset_m: f64,
    /// `alpha = max_width(base) / max_width(mounted)`.
    pub width_scale: f64,
}

impl GripperMapping {
    /// The mapping for `mounted` relative to `base`. Both profiles are validated, so the result
    /// is finite and `width_scale > 0`.
    pub fn new(base: &GripperProfile, mounted: &GripperProfile) -> Self {
        GripperMapping {
            height_offset_m: base.tcp_length_m - mounted.tcp_length_m,
            width_scale: base.max_width_m / mounted.max_width_m,
        }
    }

    /// The identity mapping (base gripper mounted).
    pub fn identity() -> Self {
        GripperMapping {
            height_offset_m: 0.0,
            width_scale: 1.0,
        }
    }

    /// `z' = z + dh`: base-frame height reading to the height the policy sees.
    pub fn map_height(&self, z: f64) -> f64 {
        z + self.height_offset_m
    }

    /// Inverse of [`Self::map_height`].
    pub fn unmap_height(&self, z_mapped: f64) -> f64 {
        z_mapped - self.height_offset_m
    }

    /// `g' = alpha * g`: mounted jaw width to the width the policy sees.
    pub fn map_width(&self, g: f64) -> f64 {
        self.width_scale * g
    }

    /// Inverse of [`Self::map_width`]: a width in the base basis to the mounted gripper's.
    pub fn unmap_width(&self, g_mapped: f64) -> f64 {
        g_mapped / self.width_scale
    }

    /// Maps proprio rows `(x, y, z, roll, pitch, yaw, width)` in place (an observation history).
    /// Returns `None` (and changes nothing) when the buffer is not a whole number of rows.
    pub fn map_proprio_rows(&self, rows: &mut [f64]) -> Option<()> {
        self.apply_rows(rows, |m, z| m.map_height(z), |m, g| m.map_width(g))
    }

    /// Inverse of [`Self::map_proprio_rows`].
    pub fn unmap_proprio_rows(&self, rows: &mut [f64]) -> Option<()> {
        self.apply_rows(rows, |m, z| m.unmap_height(z), |m, g| m.unmap_width(g))
    }

    fn apply_rows(
        &self,
        rows: &mut [f64],
        height: impl Fn(&Self, f64) -> f64,
        width: impl Fn(&Self, f64) -> f64,
    ) -> Option<()> {
        if rows.len() % PROPRIO_DIM != 0 {
            return None;
        }
        for row in rows.chunks_exact_mut(PROPRIO_DIM) {
            row[PROPRIO_Z_COLUMN] = height(self, row[PROPRIO_Z_COLUMN]);
            row[PROPRIO_WIDTH_COLUMN] = width(self, row[PROPRIO_WIDTH_COLUMN]);
        }
        Some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn mapping(dh: f64, alpha: f64) -> GripperMapping {
        GripperMapping {
            height_offset_m: dh,
            width_scale: alpha,
        }
    }

    #[test]
    fn rows_must_be_whole() {
        let mut buf = vec![0.0; PROPRIO_DIM + 1];
        assert_eq!(mapping(0.1, 2.0).map_proprio_rows(&mut buf), None);
        assert!(
            buf.iter().all(|&v| v == 0.0),
            "a refused buffer is left untouched"
        );
    }

    #[test]
    fn rows_map_only_height_and_width() {
        let mut row = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 0.04];
        mapping(-0.035, 0.5).map_proprio_rows(&mut row).unwrap();
        assert_eq!(row, [1.0, 2.0, 3.0 - 0.035, 4.0, 5.0, 6.0, 0.02]);
    }

    proptest! {
        #[test]
        fn inverse_undoes_map(dh in -0.2f64..0.2, alpha in 0.3f64..3.0,
                              z in -1.0f64..2.0, g in 0.0f64..0.25) {
            let m = mapping(dh, alpha);
            prop_assert!((m.unmap_height(m.map_height(z)) - z).abs() < 1e-12);
            prop_assert!((m.unmap_width(m.map_width(g)) - g).abs() < 1e-12);
        }

        #[test]
        fn map_is_affine_in_height(dh in -0.2f64..0.2, z1 in -1.0f64..1.0, z2 in -1.0f64..1.0) {
            let m = mapping(dh, 1.0);
            prop_assert!(((m.map_height(z1) - m.map_height(z2)) - (z1 - z2)).abs() < 1e-12);
        }
    }
}
