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
//!
//! # Mounts in SE(3)
//!
//! A hand clocked, tilted or moved off the flange axis (its profile's `mount`) is mapped by the
//! whole transform between G0's TCP frame and the mounted TCP frame ([`MountPose`]): the policy
//! reads the pose of the mounted TCP frame, `p' = p + R t`, `R' = R R_m`, where `(p, R)` is the
//! reading in G0's TCP frame and `(t, R_m)` the mounted TCP frame in it. Eq. 5 is the case
//! `R_m = I`, `t = (0, 0, -dh)` along the tool axis; a straight mount keeps eq. 5's arithmetic
//! exactly, so its readings do not change by a rounding.

use nalgebra::{Rotation3, Vector3};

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

/// The mounted TCP frame in the base gripper's TCP frame (the base gripper sits straight).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MountPose {
    /// The mounted TCP frame's rotation in the base TCP frame.
    pub rotation: Rotation3<f64>,
    /// The mounted TCP in the base TCP frame, in metres.
    pub translation: Vector3<f64>,
}

impl MountPose {
    /// The pose of `mounted`'s TCP frame in the frame of `base`'s TCP on the same flange.
    pub fn of(base: &GripperProfile, mounted: &GripperProfile) -> Option<Self> {
        mounted.bent_mount().map(|m| MountPose {
            rotation: m.rotation(),
            translation: m.tcp_in_flange(mounted.tcp_length_m)
                - Vector3::new(0.0, 0.0, base.tcp_length_m),
        })
    }
}

/// The calibrated mapping from a mounted gripper to the base gripper's observation basis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GripperMapping {
    /// `dh = tcp_length(base) - tcp_length(mounted)`, in metres.
    pub height_offset_m: f64,
    /// `alpha = max_width(base) / max_width(mounted)`.
    pub width_scale: f64,
    /// The mount's whole transform, when the hand does not sit straight and the mapping is the
    /// SE(3) one (None: eq. 5 alone).
    pub mount: Option<MountPose>,
}

impl GripperMapping {
    /// The mapping for `mounted` relative to `base`, its mount in SE(3). Both profiles are
    /// validated, so the result is finite and `width_scale > 0`.
    pub fn new(base: &GripperProfile, mounted: &GripperProfile) -> Self {
        GripperMapping {
            mount: MountPose::of(base, mounted),
            ..Self::translational(base, mounted)
        }
    }

    /// The paper's eq. 5 alone: the height shift and the width scale, whatever the mount (the
    /// mount ablation's mapping).
    pub fn translational(base: &GripperProfile, mounted: &GripperProfile) -> Self {
        GripperMapping {
            height_offset_m: base.tcp_length_m - mounted.tcp_length_m,
            width_scale: base.max_width_m / mounted.max_width_m,
            mount: None,
        }
    }

    /// The identity mapping (base gripper mounted).
    pub fn identity() -> Self {
        GripperMapping {
            height_offset_m: 0.0,
            width_scale: 1.0,
            mount: None,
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
        match self.mount {
            None => self.apply_rows(rows, |m, z| m.map_height(z), |m, g| m.map_width(g)),
            Some(pose) => self.apply_pose_rows(
                rows,
                |p, r| (p + r * pose.translation, r * pose.rotation),
                |m, g| m.map_width(g),
            ),
        }
    }

    /// Inverse of [`Self::map_proprio_rows`].
    pub fn unmap_proprio_rows(&self, rows: &mut [f64]) -> Option<()> {
        match self.mount {
            None => self.apply_rows(rows, |m, z| m.unmap_height(z), |m, g| m.unmap_width(g)),
            Some(pose) => self.apply_pose_rows(
                rows,
                |p, r| {
                    let base = r * pose.rotation.inverse();
                    (p - base * pose.translation, base)
                },
                |m, g| m.unmap_width(g),
            ),
        }
    }

    /// Rows whose pose `(x, y, z, roll, pitch, yaw)` goes through `pose` (position, rotation)
    /// and whose width is scaled; roll, pitch, yaw are extrinsic x-y-z angles
    /// (`R = Rz(yaw) Ry(pitch) Rx(roll)`), as the cells report them.
    fn apply_pose_rows(
        &self,
        rows: &mut [f64],
        pose: impl Fn(Vector3<f64>, Rotation3<f64>) -> (Vector3<f64>, Rotation3<f64>),
        width: impl Fn(&Self, f64) -> f64,
    ) -> Option<()> {
        if rows.len() % PROPRIO_DIM != 0 {
            return None;
        }
        for row in rows.chunks_exact_mut(PROPRIO_DIM) {
            let p = Vector3::new(row[0], row[1], row[2]);
            let r = Rotation3::from_euler_angles(row[3], row[4], row[5]);
            let (p, r) = pose(p, r);
            let (roll, pitch, yaw) = r.euler_angles();
            row[..6].copy_from_slice(&[p.x, p.y, p.z, roll, pitch, yaw]);
            row[PROPRIO_WIDTH_COLUMN] = width(self, row[PROPRIO_WIDTH_COLUMN]);
        }
        Some(())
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
            mount: None,
        }
    }

    /// A mapping with the mount `(clock, tilt, offset)` of a hand `length` long, G0 0.2 m.
    fn mounted(clock: f64, tilt: f64, offset: [f64; 2], length: f64) -> GripperMapping {
        let m = crate::mount::Mount {
            clock_deg: clock,
            tilt_deg: tilt,
            offset_m: offset,
        };
        GripperMapping {
            height_offset_m: 0.2 - length,
            width_scale: 1.0,
            mount: Some(MountPose {
                rotation: m.rotation(),
                translation: m.tcp_in_flange(length) - Vector3::new(0.0, 0.0, 0.2),
            }),
        }
    }

    /// Tool pointing down (the flange's z along world -z), turned `yaw` about the vertical.
    fn down(yaw: f64) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), yaw)
            * Rotation3::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    }

    fn row_of(p: Vector3<f64>, r: Rotation3<f64>, g: f64) -> [f64; PROPRIO_DIM] {
        let (a, b, c) = r.euler_angles();
        [p.x, p.y, p.z, a, b, c, g]
    }

    #[test]
    fn a_clocked_hand_reads_as_g0_turned_back() {
        // The flange turned -90 degrees about the vertical holds a hand clocked +90 as G0 was.
        let (p, flange) = (Vector3::new(0.5, 0.0, 0.3), down(0.0));
        let flange = flange * Rotation3::from_axis_angle(&Vector3::z_axis(), -90f64.to_radians());
        let mut row = row_of(p, flange, 0.04);
        mounted(90.0, 0.0, [0.0, 0.0], 0.2)
            .map_proprio_rows(&mut row)
            .unwrap();
        let seen = Rotation3::from_euler_angles(row[3], row[4], row[5]);
        assert!((seen.matrix() - down(0.0).matrix()).norm() < 1e-12);
        assert!((Vector3::new(row[0], row[1], row[2]) - p).norm() < 1e-12);
    }

    #[test]
    fn a_straight_mount_in_se3_is_eq5() {
        // Eq. 5's height shift is the SE(3) map of a straight mount with the tool pointing down.
        let (p, r) = (Vector3::new(0.4, -0.1, 0.25), down(0.3));
        let mut se3 = row_of(p, r, 0.05);
        let mut eq5 = se3;
        let mut m = mounted(0.0, 0.0, [0.0, 0.0], 0.16);
        m.map_proprio_rows(&mut se3).unwrap();
        m.mount = None;
        m.map_proprio_rows(&mut eq5).unwrap();
        for (a, b) in se3.iter().zip(eq5) {
            assert!((a - b).abs() < 1e-12, "{se3:?} vs {eq5:?}");
        }
    }

    #[test]
    fn an_offset_tilted_hand_reads_its_own_tcp() {
        // The reading in G0's TCP frame maps to the mounted TCP: flange + R (offset + R_m L).
        let flange_p = Vector3::new(0.5, 0.1, 0.5);
        let r = down(0.2);
        let m = crate::mount::Mount {
            clock_deg: 30.0,
            tilt_deg: 15.0,
            offset_m: [0.03, 0.0],
        };
        let mut row = row_of(flange_p + r * Vector3::new(0.0, 0.0, 0.2), r, 0.0);
        mounted(30.0, 15.0, [0.03, 0.0], 0.18)
            .map_proprio_rows(&mut row)
            .unwrap();
        let tcp = flange_p + r * m.tcp_in_flange(0.18);
        assert!((Vector3::new(row[0], row[1], row[2]) - tcp).norm() < 1e-12);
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
        fn inverse_undoes_the_se3_map(
            clock in -120f64..120.0, tilt in -30f64..30.0, ox in -0.03f64..0.03,
            oy in -0.03f64..0.03, yaw in -3.0f64..3.0, roll in -0.3f64..0.3,
            pitch in -0.3f64..0.3, x in -1.0f64..1.0, g in 0.0f64..0.1,
        ) {
            let m = mounted(clock, tilt, [ox, oy], 0.15);
            let r = down(yaw) * Rotation3::from_euler_angles(roll, pitch, 0.0);
            let row = row_of(Vector3::new(x, 0.1, 0.3), r, g);
            let mut back = row;
            m.map_proprio_rows(&mut back).unwrap();
            m.unmap_proprio_rows(&mut back).unwrap();
            let p = Vector3::new(back[0], back[1], back[2]) - Vector3::new(row[0], row[1], row[2]);
            let seen = Rotation3::from_euler_angles(back[3], back[4], back[5]);
            let turn = (seen.matrix() - r.matrix()).norm();
            prop_assert!(p.norm() < 1e-9 && turn < 1e-9 && (back[6] - g).abs() < 1e-12);
        }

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
