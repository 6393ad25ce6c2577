//! Problem class: malformed input and invalid constraint sets are refused with typed errors.

mod common;

use common::*;
use gadp_core::{
    project_chunk, KeepOutBox, Mode, ProjectionError, SafetyConstraints, SolverChoice,
};
use nalgebra::Vector3;
use std::str::FromStr;

#[test]
fn nan_and_inf_are_refused_naming_the_element() {
    let g = profile("G0");
    let c = SafetyConstraints::default();
    let good = vec![Vector3::new(0.0, 0.0, -0.01); 3];
    let mut bad = good.clone();
    bad[1].y = f64::NAN;
    let err = project_chunk(&Vector3::new(0.0, 0.0, 0.2), &bad, &g, &c, Mode::Joint).unwrap_err();
    assert!(
        matches!(&err, ProjectionError::InvalidInput { what, .. } if what == "deltas[1][1]"),
        "{err}"
    );
    let err = project_chunk(
        &Vector3::new(0.0, f64::INFINITY, 0.2),
        &good,
        &g,
        &c,
        Mode::Joint,
    )
    .unwrap_err();
    assert!(
        matches!(&err, ProjectionError::InvalidInput { what, .. } if what == "start_tcp[1]"),
        "{err}"
    );
}

#[test]
fn displacements_beyond_the_cell_are_refused() {
    // Found by review: 1e308 steps overflowed to an infinite "solved" chunk.
    let g = profile("G0");
    let huge = vec![Vector3::new(0.0, 0.0, -1e308); 2];
    let err = project_chunk(
        &Vector3::new(0.0, 0.0, 0.3),
        &huge,
        &g,
        &SafetyConstraints::default(),
        Mode::Joint,
    )
    .unwrap_err();
    assert!(
        matches!(&err, ProjectionError::InvalidInput { what, .. } if what == "deltas[0][2]"),
        "{err}"
    );
    let limit = format!("at most {} m", gadp_core::limits::COORDINATE_LIMIT_M);
    assert!(err.to_string().contains(&limit), "{err}");
}

#[test]
fn empty_and_overlong_chunks_are_refused() {
    let g = profile("G0");
    let c = SafetyConstraints::default();
    let start = Vector3::new(0.0, 0.0, 0.2);
    assert!(project_chunk(&start, &[], &g, &c, Mode::Joint).is_err());
    let long = vec![Vector3::zeros(); gadp_core::limits::MAX_HORIZON + 1];
    let err = project_chunk(&start, &long, &g, &c, Mode::Joint).unwrap_err();
    let range = format!("1 to {} displacements", gadp_core::limits::MAX_HORIZON);
    assert!(err.to_string().contains(&range), "{err}");
}

#[test]
fn invalid_constraint_sets_are_refused_naming_the_field() {
    let g = profile("G0");
    let cases: Vec<(SafetyConstraints, &str)> = vec![
        (
            SafetyConstraints {
                eps_safe: -0.01,
                ..Default::default()
            },
            "eps_safe",
        ),
        (
            SafetyConstraints {
                eps_safe: f64::NAN,
                ..Default::default()
            },
            "eps_safe",
        ),
        (
            SafetyConstraints {
                table_z: f64::INFINITY,
                ..Default::default()
            },
            "table_z",
        ),
        (
            SafetyConstraints {
                workspace_min: Some([0.0, 0.0, 0.5]),
                workspace_max: Some([1.0, 1.0, 0.4]),
                ..Default::default()
            },
            "workspace_max",
        ),
        (
            SafetyConstraints {
                max_step_m: Some([0.01, 0.0, 0.01]),
                ..Default::default()
            },
            "max_step_m",
        ),
        (
            SafetyConstraints {
                keepout_boxes: vec![KeepOutBox {
                    min: [0.0; 3],
                    max: [0.1, -0.1, 0.1],
                }],
                ..Default::default()
            },
            "keepout_boxes[0].max",
        ),
        (
            SafetyConstraints {
                planes: vec![gadp_core::HalfSpace {
                    normal: [0.0; 3],
                    offset: 0.0,
                }],
                ..Default::default()
            },
            "planes[0].normal",
        ),
    ];
    for (c, field) in cases {
        let err = gadp_core::Projector::new(&g, c, Mode::Joint, SolverChoice::Auto)
            .err()
            .expect("refused");
        assert!(
            matches!(&err, ProjectionError::InvalidConstraints { field: f, .. } if f == field),
            "{field}: {err}"
        );
    }
}

#[test]
fn unknown_mode_names_are_refused_listing_the_known_ones() {
    let err = Mode::from_str("fastest").unwrap_err();
    assert!(
        err.to_string().contains("joint, greedy, independent"),
        "{err}"
    );
    assert_eq!(Mode::from_str("greedy").unwrap(), Mode::Greedy);
}
