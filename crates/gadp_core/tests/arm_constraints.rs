//! Problem class: the arm's constraint set (`SafetyConstraints::for_arm`, here the emulated
//! Panda cell's arm): every chunk it certifies stays inside the controller's final bounds, so no
//! later clamp changes it.

mod common;

use common::*;
use gadp_core::limits::{
    controller_gripper_channel_range, EPS_SAFE_MAX_M, GRIPPER_CHANNEL_TRAINED_MAX,
    GRIPPER_CHANNEL_TRAINED_MIN, TRACKING_MARGIN_MAX_M,
};
use gadp_core::{KeepOutBox, Mode, SafetyConstraints, SolverChoice};
use nalgebra::Vector3;
use proptest::prelude::*;

#[test]
fn the_arm_set_lies_inside_the_controller_bounds() {
    let c = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, vec![]).unwrap();
    let arm = panda_arm();
    let (min, max) = arm.controller_workspace_m();
    for a in 0..3 {
        assert!(c.workspace_min.unwrap()[a] > min[a]);
        assert!(c.workspace_max.unwrap()[a] < max[a]);
        assert!(c.max_step_m.unwrap()[a] < arm.controller_step_m());
    }
}

#[test]
fn the_controller_bounds_lie_inside_the_arm_s_own_clamps() {
    let arm = panda_arm();
    let step = arm.controller_step_m();
    assert!(0.0 < step && step < arm.step_m);
    let turn = arm.controller_rotation_step_rad();
    assert!(0.0 < turn && turn < arm.yaw_step_rad);
    let (min, max) = arm.controller_workspace_m();
    let (lo, hi) = (arm.target_min_m, arm.target_max_m);
    for a in 0..3 {
        assert!(lo[a] < min[a] && min[a] < max[a] && max[a] < hi[a]);
    }
    // The arm bounds neither gripper score; the controller keeps them finite and around the
    // range the policy was trained on.
    let (low, high) = controller_gripper_channel_range();
    assert!(low.is_finite() && high.is_finite());
    assert!(low < GRIPPER_CHANNEL_TRAINED_MIN && GRIPPER_CHANNEL_TRAINED_MAX < high);
}

#[test]
fn the_arm_set_refuses_what_the_core_refuses() {
    let err =
        SafetyConstraints::for_arm(&panda_arm(), 0.0, EPS_SAFE_MAX_M * 1.5, vec![]).unwrap_err();
    assert!(err.to_string().contains("eps_safe"), "{err}");
    let inverted = KeepOutBox {
        min: [0.5, 0.1, 0.0],
        max: [0.4, 0.2, 0.06],
    };
    let err = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, vec![inverted]).unwrap_err();
    assert!(err.to_string().contains("keepout_boxes[0].max"), "{err}");
}

#[test]
fn the_arm_set_keeps_its_tracking_margin_and_a_bad_margin_is_refused_by_name() {
    let c = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, vec![]).unwrap();
    let margin = panda_arm().tracking_margin_m;
    assert_eq!(c.tracking_margin_m, margin);
    assert_eq!(c.clearance_m(), 0.01 + margin);
    for bad in [-1e-4, TRACKING_MARGIN_MAX_M * 1.5, f64::NAN, f64::INFINITY] {
        let set = SafetyConstraints {
            tracking_margin_m: bad,
            ..SafetyConstraints::default()
        };
        let err = set.validate().unwrap_err();
        assert!(err.to_string().contains("tracking_margin_m"), "{err}");
    }
}

proptest! {
    #[test]
    fn a_certified_chunk_keeps_the_fingertips_the_margin_above_eps_safe(
        start in vec3(0.3..0.7, 0.05..0.3).prop_map(|v| v + Vector3::new(0.0, -0.2, 0.0)),
        deltas in prop::collection::vec(vec3(-0.05..0.05, -0.05..0.05), 1..6),
    ) {
        let g = profile("G1");
        let c = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, vec![]).unwrap();
        let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
        prop_assume!(!out.status.is_hold());
        let floor = 0.01 + panda_arm().tracking_margin_m + g.fingertip_below_tcp_m;
        for p in path(&start, &out.corrected) {
            prop_assert!(p.z >= floor - 1e-9, "waypoint {p:?} under the floor {floor}");
        }
    }

    #[test]
    fn a_certified_chunk_passes_the_controller_bounds(
        start in vec3(0.25..0.75, 0.05..0.5).prop_map(|v| v + Vector3::new(0.0, -0.2, 0.0)),
        deltas in prop::collection::vec(vec3(-0.12..0.12, -0.12..0.12), 1..6),
    ) {
        let g = profile("G1");
        let c = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, vec![]).unwrap();
        let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
        prop_assume!(!out.status.is_hold());
        let (min, max) = panda_arm().controller_workspace_m();
        let step = panda_arm().controller_step_m();
        for (p, d) in path(&start, &out.corrected).iter().zip(&out.corrected) {
            for a in 0..3 {
                prop_assert!(d[a].abs() <= step, "step {d:?}");
                prop_assert!(p[a] >= min[a] && p[a] <= max[a], "waypoint {p:?}");
            }
        }
    }
}
