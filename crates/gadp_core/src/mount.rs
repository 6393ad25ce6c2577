//! How a gripper sits on the arm's flange: clocked about the flange axis, tilted by an angled
//! adapter, moved off the axis by an offset plate. A profile without a `mount` sits straight.
//!
//! The hand's frame is the flange frame moved by `offset_m` across the flange axis, turned
//! `clock_deg` about that axis, then tilted `tilt_deg` about the clocked x axis:
//! `T_flange_hand = Trans(offset_x, offset_y, 0) * Rz(clock) * Rx(tilt)`. The TCP lies
//! `tcp_length_m` along the hand's own axis, so a tilted tool's TCP swings off the flange axis.

use nalgebra::{Rotation3, Vector3};
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::limits::{MOUNT_CLOCK_MAX_DEG, MOUNT_OFFSET_MAX_M, MOUNT_TILT_MAX_DEG};

/// A gripper's mount on the flange (absent from a profile: straight).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, JsonSchema)]
#[serde(deny_unknown_fields)]
pub struct Mount {
    /// Rotation of the hand about the flange axis, in degrees (right-handed about the axis
    /// pointing out of the flange).
    #[serde(default)]
    #[schemars(range(min = -MOUNT_CLOCK_MAX_DEG, max = MOUNT_CLOCK_MAX_DEG))]
    pub clock_deg: f64,
    /// Tilt of the hand's axis from the flange axis, about the clocked x axis, in degrees.
    #[serde(default)]
    #[schemars(range(min = -MOUNT_TILT_MAX_DEG, max = MOUNT_TILT_MAX_DEG))]
    pub tilt_deg: f64,
    /// Where the hand's mounting point lies off the flange axis, along the flange frame's x and
    /// y, in metres.
    #[serde(default)]
    pub offset_m: [f64; 2],
}

impl Mount {
    /// Whether the hand sits straight (every field zero): the paper's eq. 5 holds exactly.
    pub fn is_straight(&self) -> bool {
        self.clock_deg == 0.0 && self.tilt_deg == 0.0 && self.offset_m == [0.0, 0.0]
    }

    /// The hand frame's rotation in the flange frame.
    pub fn rotation(&self) -> Rotation3<f64> {
        Rotation3::from_axis_angle(&Vector3::z_axis(), self.clock_deg.to_radians())
            * Rotation3::from_axis_angle(&Vector3::x_axis(), self.tilt_deg.to_radians())
    }

    /// The hand frame's origin in the flange frame, in metres.
    pub fn translation(&self) -> Vector3<f64> {
        Vector3::new(self.offset_m[0], self.offset_m[1], 0.0)
    }

    /// The TCP of a hand `tcp_length_m` long in the flange frame, in metres.
    pub fn tcp_in_flange(&self, tcp_length_m: f64) -> Vector3<f64> {
        self.translation() + self.rotation() * Vector3::new(0.0, 0.0, tcp_length_m)
    }

    /// The first broken rule, as `(field, value, reason)`.
    pub(crate) fn broken_rule(&self) -> Option<(&'static str, f64, String)> {
        let angles = [
            ("mount.clock_deg", self.clock_deg, MOUNT_CLOCK_MAX_DEG),
            ("mount.tilt_deg", self.tilt_deg, MOUNT_TILT_MAX_DEG),
        ];
        for (field, value, max) in angles {
            if !value.is_finite() {
                return Some((field, value, "must be a finite number".into()));
            }
            if value.abs() > max {
                return Some((field, value, format!("must lie in [-{max}, {max}] degrees")));
            }
        }
        let offsets = [
            ("mount.offset_m[0]", self.offset_m[0]),
            ("mount.offset_m[1]", self.offset_m[1]),
        ];
        for (field, value) in offsets {
            if !value.is_finite() {
                return Some((field, value, "must be a finite number".into()));
            }
        }
        let off_axis = self.offset_m[0].hypot(self.offset_m[1]);
        if off_axis > MOUNT_OFFSET_MAX_M {
            return Some((
                "mount.offset_m",
                off_axis,
                format!("the offset's length must be at most {MOUNT_OFFSET_MAX_M} m"),
            ));
        }
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mount(clock: f64, tilt: f64, offset: [f64; 2]) -> Mount {
        Mount {
            clock_deg: clock,
            tilt_deg: tilt,
            offset_m: offset,
        }
    }

    #[test]
    fn straight_mount_puts_the_tcp_on_the_axis() {
        let m = mount(0.0, 0.0, [0.0, 0.0]);
        assert!(m.is_straight());
        assert_eq!(m.tcp_in_flange(0.2), Vector3::new(0.0, 0.0, 0.2));
    }

    #[test]
    fn clocking_keeps_the_tcp_and_turns_the_jaw() {
        let m = mount(90.0, 0.0, [0.0, 0.0]);
        assert!((m.tcp_in_flange(0.2) - Vector3::new(0.0, 0.0, 0.2)).norm() < 1e-15);
        // The hand's x axis (G0's closing direction) now lies along the flange's y.
        let jaw = m.rotation() * Vector3::x();
        assert!((jaw - Vector3::y()).norm() < 1e-15);
    }

    #[test]
    fn tilt_swings_the_tcp_off_the_axis() {
        let m = mount(0.0, 15.0, [0.0, 0.0]);
        let tcp = m.tcp_in_flange(0.2);
        let angle = 15f64.to_radians();
        assert!((tcp - Vector3::new(0.0, -0.2 * angle.sin(), 0.2 * angle.cos())).norm() < 1e-15);
    }

    #[test]
    fn offset_and_angles_are_bounded() {
        assert_eq!(
            mount(116.0, 0.0, [0.0, 0.0]).broken_rule().unwrap().0,
            "mount.clock_deg"
        );
        assert_eq!(
            mount(0.0, -31.0, [0.0, 0.0]).broken_rule().unwrap().0,
            "mount.tilt_deg"
        );
        assert_eq!(
            mount(0.0, 0.0, [0.04, 0.04]).broken_rule().unwrap().0,
            "mount.offset_m"
        );
        assert_eq!(
            mount(0.0, 0.0, [f64::NAN, 0.0]).broken_rule().unwrap().0,
            "mount.offset_m[0]"
        );
        assert!(mount(-115.0, 30.0, [0.03, 0.0]).broken_rule().is_none());
    }
}
