//! Problem class: the table constraint alone (the paper's case), all three modes.

mod common;

use common::*;
use gadp_core::{Mode, SafetyConstraints, SolverChoice, Status};
use nalgebra::Vector3;
use proptest::prelude::*;

fn table() -> SafetyConstraints {
    SafetyConstraints::default()
}

/// The reference code's worked example: eps 0.01, dz = [-0.02, -0.02] from a start 0.01 m above
/// the safe height.
fn facts_example() -> (gadp_core::GripperProfile, Vector3<f64>, Vec<Vector3<f64>>) {
    let g0 = profile("G0");
    let start = Vector3::new(0.5, 0.0, 0.01 + 0.01 + g0.fingertip_below_tcp_m);
    (g0, start, vec![Vector3::new(0.0, 0.0, -0.02); 2])
}

#[test]
fn greedy_costs_more_than_the_joint_optimum_on_the_facts_example() {
    let (g0, start, deltas) = facts_example();
    let joint = project(
        &g0,
        &table(),
        Mode::Joint,
        SolverChoice::Auto,
        &start,
        &deltas,
    );
    let greedy = project(
        &g0,
        &table(),
        Mode::Greedy,
        SolverChoice::Auto,
        &start,
        &deltas,
    );
    assert_eq!(
        (joint.status, greedy.status),
        (Status::Solved, Status::Solved)
    );
    assert!(
        (greedy.correction[0].z - 0.01).abs() < 1e-12
            && (greedy.correction[1].z - 0.02).abs() < 1e-12
    );
    assert!(
        (joint.correction[0].z - 0.015).abs() < 1e-12
            && (joint.correction[1].z - 0.015).abs() < 1e-12
    );
    assert!((greedy.cost - 5e-4).abs() < 1e-12, "{}", greedy.cost);
    assert!((joint.cost - 4.5e-4).abs() < 1e-12, "{}", joint.cost);
}

#[test]
fn independent_form_over_corrects_the_facts_example() {
    // eq. 7 literally: nu_j = max(0, bound - nominal_j) = (0.01, 0.03); executed, they add up.
    let (g0, start, deltas) = facts_example();
    let out = project(
        &g0,
        &table(),
        Mode::Independent,
        SolverChoice::Auto,
        &start,
        &deltas,
    );
    assert_eq!(out.status, Status::Solved);
    assert!(
        (out.correction[0].z - 0.01).abs() < 1e-12 && (out.correction[1].z - 0.03).abs() < 1e-12
    );
    let end = path(&start, &out.corrected)[1].z;
    assert!(
        end - start.z > 0.0,
        "the literal form ends above where the joint optimum ends"
    );
}

#[test]
fn clarabel_agrees_with_the_chain_solver_on_the_facts_example() {
    let (g0, start, deltas) = facts_example();
    let qp = project(
        &g0,
        &table(),
        Mode::Joint,
        SolverChoice::Clarabel,
        &start,
        &deltas,
    );
    assert_eq!(qp.status, Status::Solved);
    assert!(qp.iterations > 0);
    assert!((qp.cost - 4.5e-4).abs() < 1e-9, "{}", qp.cost);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn every_output_is_safe((start, deltas) in start_and_chunk(16)) {
        let g = profile("G1");
        for mode in [Mode::Joint, Mode::Greedy, Mode::Independent] {
            let out = project(&g, &table(), mode, SolverChoice::Auto, &start, &deltas);
            prop_assert!(violation(&g, &table(), &start, &out.corrected) <= TOL, "{mode}: {out:?}");
            prop_assert!(out.corrected.iter().all(|d| d.iter().all(|v| v.is_finite())));
        }
    }

    #[test]
    fn feasible_input_comes_back_unchanged((start, deltas) in start_and_chunk(16)) {
        let g = profile("G0");
        prop_assume!(violation(&g, &table(), &start, &deltas) <= 0.0);
        let out = project(&g, &table(), Mode::Joint, SolverChoice::Auto, &start, &deltas);
        prop_assert_eq!(out.status, Status::Unchanged);
        prop_assert_eq!(out.corrected, deltas);
    }

    #[test]
    fn projecting_twice_changes_nothing((start, deltas) in start_and_chunk(16)) {
        let g = profile("G4");
        let once = project(&g, &table(), Mode::Joint, SolverChoice::Auto, &start, &deltas);
        let twice = project(&g, &table(), Mode::Joint, SolverChoice::Auto, &start, &once.corrected);
        for (a, b) in once.corrected.iter().zip(&twice.corrected) {
            prop_assert!((a - b).amax() <= 1e-12);
        }
    }

    #[test]
    fn joint_never_costs_more_than_greedy((start, deltas) in start_and_chunk(16)) {
        let g = profile("G2");
        let joint = project(&g, &table(), Mode::Joint, SolverChoice::Auto, &start, &deltas);
        let greedy = project(&g, &table(), Mode::Greedy, SolverChoice::Auto, &start, &deltas);
        prop_assert!(joint.cost <= greedy.cost + 1e-15, "{} > {}", joint.cost, greedy.cost);
    }

    /// KKT for `min ||nu||^2, floor_j <= z0 + sum_{r<=j}(d_r + nu_r)`: with multipliers
    /// `pi_j = 2 nu_j - 2 nu_{j+1}` (nu_T = 0), each `pi_j >= 0`, and `pi_j = 0` where the floor
    /// is not active; x and y are never corrected.
    #[test]
    fn kkt_conditions_hold((start, deltas) in start_and_chunk(16)) {
        let g = profile("G0");
        let c = table();
        let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
        let floor = c.table_z + c.eps_safe + g.fingertip_below_tcp_m;
        let p = path(&start, &out.corrected);
        let nu: Vec<f64> = out.correction.iter().map(|n| n.z).collect();
        for j in 0..nu.len() {
            let next = nu.get(j + 1).copied().unwrap_or(0.0);
            let pi = 2.0 * nu[j] - 2.0 * next;
            let slack = p[j].z - floor;
            prop_assert!(slack >= -TOL, "primal feasibility");
            prop_assert!(pi >= -1e-12, "dual feasibility at {j}: {pi}");
            prop_assert!(
                slack <= 1e-12 || pi.abs() <= 1e-12,
                "complementarity at {j}: slack {slack}, pi {pi}"
            );
            prop_assert!(out.correction[j].x == 0.0 && out.correction[j].y == 0.0);
        }
    }

    #[test]
    fn the_same_input_gives_bit_identical_output((start, deltas) in start_and_chunk(16)) {
        let g = profile("G3");
        let mut reused =
            gadp_core::Projector::new(&g, table(), Mode::Joint, SolverChoice::Auto).unwrap();
        let first = reused.project(&start, &deltas).unwrap();
        let second = reused.project(&start, &deltas).unwrap();
        let fresh = project(&g, &table(), Mode::Joint, SolverChoice::Auto, &start, &deltas);
        for other in [&second, &fresh] {
            for (a, b) in first.corrected.iter().zip(&other.corrected) {
                prop_assert!(a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()));
            }
        }
    }
}
