//! Problem class: general half-spaces (a tilted table, a wall), solved by clarabel.

mod common;

use common::*;
use gadp_core::{HalfSpace, Mode, Projector, SafetyConstraints, SolverChoice, Status};
use nalgebra::Vector3;
use proptest::prelude::*;

/// How far above the constraint clarabel may leave the active point (its tolerances are relative
/// to the stand-in bound of absent limits): a failing case had 0.2 um.
const SOLVER_SLACK_M: f64 = 1e-6;

fn tilted(angle: f64) -> SafetyConstraints {
    // A plane through the table origin tilted about x; the table itself pushed far below.
    SafetyConstraints {
        table_z: -1.0,
        planes: vec![HalfSpace {
            normal: [0.0, -angle.sin(), angle.cos()],
            offset: 0.0,
        }],
        ..SafetyConstraints::default()
    }
}

#[test]
fn a_level_plane_is_the_table() {
    let g = profile("G0");
    let start = Vector3::new(0.1, 0.2, 0.05);
    let deltas = vec![Vector3::new(0.01, 0.0, -0.03); 4];
    let plane = SafetyConstraints {
        table_z: -1.0,
        planes: vec![HalfSpace {
            normal: [0.0, 0.0, 2.0],
            offset: 0.0,
        }],
        ..SafetyConstraints::default()
    };
    let a = project(&g, &plane, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    let b = project(
        &g,
        &SafetyConstraints::default(),
        Mode::Joint,
        SolverChoice::Chain,
        &start,
        &deltas,
    );
    assert_eq!(a.status, Status::Solved);
    for (x, y) in a.corrected.iter().zip(&b.corrected) {
        assert!((x - y).amax() < 1e-6, "{x} vs {y}");
    }
}

#[test]
fn planes_need_the_joint_mode() {
    let g = profile("G0");
    for (mode, solver) in [
        (Mode::Greedy, SolverChoice::Auto),
        (Mode::Independent, SolverChoice::Auto),
        (Mode::Joint, SolverChoice::Chain),
    ] {
        let err = Projector::new(&g, tilted(0.2), mode, solver)
            .err()
            .expect("refused");
        assert!(err.to_string().contains("planes"), "{err}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(100))]

    #[test]
    fn tilted_plane_outputs_are_safe_and_minimal(
        (start, deltas) in start_and_chunk(8),
        angle in -0.4f64..0.4,
    ) {
        let g = profile("G2");
        let c = tilted(angle);
        let n = Vector3::new(0.0, -angle.sin(), angle.cos());
        let mut projector = Projector::new(&g, c.clone(), Mode::Joint, SolverChoice::Auto).unwrap();
        let out = projector.project(&start, &deltas).unwrap();
        prop_assert!(!out.status.is_hold(), "{out:?}");
        for p in path(&start, &out.corrected) {
            let q = p - Vector3::new(0.0, 0.0, g.fingertip_below_tcp_m);
            prop_assert!(n.dot(&q) >= c.eps_safe - TOL);
        }
        // Reusing the set-up solver gives the same answer as a fresh one.
        let again = projector.project(&start, &deltas).unwrap();
        prop_assert_eq!(&out.corrected, &again.corrected);
        // Minimal: moving the answer towards the input breaks a constraint, or the answer already
        // lies on the constraint to within the interior-point solver's accuracy (a fraction of a
        // micrometre: with a correction of a few micrometres, 1 % of it is no more than that).
        let shrunk: Vec<Vector3<f64>> =
            out.corrected.iter().zip(&deltas).map(|(c, d)| d + 0.99 * (c - d)).collect();
        let tip = Vector3::new(0.0, 0.0, g.fingertip_below_tcp_m);
        let unsafe_after =
            path(&start, &shrunk).iter().any(|p| n.dot(&(p - tip)) < c.eps_safe - TOL);
        let slack = path(&start, &out.corrected)
            .iter()
            .map(|p| n.dot(&(p - tip)) - c.eps_safe)
            .fold(f64::INFINITY, f64::min);
        prop_assert!(
            out.status == Status::Unchanged || unsafe_after || slack <= SOLVER_SLACK_M,
            "{out:?}: slack {slack}"
        );
    }
}
