//! Problem class: cell profiles. The shipped cell and the valid fixtures load; each invalid
//! fixture is refused naming the field its header names; an arm's controller bounds lie inside
//! its own clamps whatever clamps a valid cell states.

mod common;

use std::path::PathBuf;

use common::{cell, files, refused_field};
use gadp_core::cell::ArmLimits;
use gadp_core::limits::{ARM_STEP_LIMIT_MAX_M, ARM_STEP_LIMIT_MIN_M};
use gadp_core::CellProfile;
use proptest::prelude::*;

fn fixtures(prefix: &str) -> Vec<PathBuf> {
    files("tests/fixtures/cells", prefix)
}

#[test]
fn the_shipped_cell_and_the_valid_fixtures_load() {
    let panda = cell("panda");
    assert_eq!(panda.name, "panda-tabletop");
    for path in fixtures("valid-") {
        CellProfile::load(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    }
}

#[test]
fn each_invalid_fixture_is_refused_naming_its_field() {
    let invalid = fixtures("invalid-");
    assert!(invalid.len() >= 40, "{} fixtures", invalid.len());
    for path in invalid {
        let err = CellProfile::load(&path).expect_err(&path.display().to_string());
        assert_eq!(
            err.field(),
            Some(refused_field(&path).as_str()),
            "{}: {err}",
            path.display()
        );
    }
}

#[test]
fn the_bin_is_four_walls_then_a_floor_spanning_them() {
    let bin = cell("panda").bin;
    let boxes = bin.keepout_boxes();
    assert_eq!(boxes.len(), 5);
    let floor = boxes[4];
    for wall in &boxes[..4] {
        // Within rounding: the floor's corners and the walls' are sums in different orders.
        for a in 0..2 {
            assert!(floor.min[a] <= wall.min[a] + 1e-12 && wall.max[a] <= floor.max[a] + 1e-12);
        }
        assert_eq!(wall.max[2], bin.wall_height_m);
    }
    assert_eq!(floor.max[2], bin.wall_thickness_m);
}

#[test]
fn a_cell_s_id_changes_with_its_content() {
    let panda = cell("panda");
    let mut other = panda.clone();
    other.safety.eps_safe_m = 0.02;
    assert_ne!(panda.id(), other.id());
    assert_eq!(panda.id(), cell("panda").id());
}

proptest! {
    #[test]
    fn the_controller_bounds_lie_inside_any_valid_arm_s_clamps(
        step in ARM_STEP_LIMIT_MIN_M..ARM_STEP_LIMIT_MAX_M,
        yaw_step in 0.01f64..0.5,
        lo in prop::array::uniform3(-1.0f64..0.5),
        size in prop::array::uniform3(0.03f64..1.0),
    ) {
        let limits = ArmLimits {
            step_m: step,
            yaw_step_rad: yaw_step,
            yaw_rad: 1.0,
            target_min_m: lo,
            target_max_m: [lo[0] + size[0], lo[1] + size[1], lo[2] + size[2]],
            tracking_margin_m: 0.001,
        };
        prop_assert!(limits.validate().is_ok(), "{:?}", limits.validate());
        prop_assert!(0.0 < limits.controller_step_m() && limits.controller_step_m() < step);
        let turn = limits.controller_rotation_step_rad();
        prop_assert!(0.0 < turn && turn < yaw_step);
        let (min, max) = limits.controller_workspace_m();
        for a in 0..3 {
            prop_assert!(limits.target_min_m[a] < min[a] && min[a] < max[a]);
            prop_assert!(max[a] < limits.target_max_m[a]);
        }
    }
}
