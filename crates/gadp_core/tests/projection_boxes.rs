//! Problem class: every axis-aligned family together (table, workspace box, per-step bounds,
//! keep-out boxes); the exact chain solver checked against clarabel as the oracle.

mod common;

use common::*;
use gadp_core::{KeepOutBox, Mode, Projector, SafetyConstraints, SolverChoice, Status};
use nalgebra::Vector3;
use proptest::prelude::*;

fn constraints(step: f64, boxes: Vec<KeepOutBox>) -> SafetyConstraints {
    SafetyConstraints {
        workspace_min: Some([-0.25, -0.25, 0.0]),
        workspace_max: Some([0.25, 0.25, 0.30]),
        max_step_m: Some([step; 3]),
        keepout_boxes: boxes,
        ..SafetyConstraints::default()
    }
}

fn keepout() -> impl Strategy<Value = Vec<KeepOutBox>> {
    prop::collection::vec(
        (vec3(-0.2..0.2, 0.0..0.05), vec3(0.02..0.1, 0.02..0.1)).prop_map(|(lo, size)| {
            KeepOutBox {
                min: [lo.x, lo.y, lo.z],
                max: [lo.x + size.x, lo.y + size.y, lo.z + size.z],
            }
        }),
        0..=2,
    )
}

#[test]
fn a_keepout_box_is_passed_over_its_top() {
    let g = profile("G0");
    // The nominal path descends onto a box; it is above it, so the top face is chosen.
    let b = KeepOutBox {
        min: [-0.05, -0.05, 0.0],
        max: [0.05, 0.05, 0.06],
    };
    let c = constraints(0.05, vec![b]);
    let start = Vector3::new(0.0, 0.0, 0.2);
    let deltas = vec![Vector3::new(0.0, 0.0, -0.05); 3];
    let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    assert_eq!(out.status, Status::Solved);
    let lowest = path(&start, &out.corrected)
        .iter()
        .map(|p| p.z)
        .fold(f64::INFINITY, f64::min);
    assert!(
        (lowest - (0.06 + c.eps_safe + g.fingertip_below_tcp_m)).abs() < 1e-12,
        "{lowest}"
    );
}

#[test]
fn an_unreachable_floor_returns_the_hold_fallback() {
    let g = profile("G0");
    // Start 5 cm under the safe height with steps of at most 1 cm: no chunk of 2 steps is safe.
    let c = constraints(0.01, vec![]);
    let start = Vector3::new(
        0.0,
        0.0,
        c.table_z + c.eps_safe + g.fingertip_below_tcp_m - 0.05,
    );
    let deltas = vec![Vector3::new(0.0, 0.0, -0.01); 2];
    for solver in [SolverChoice::Chain, SolverChoice::Clarabel] {
        let out = project(&g, &c, Mode::Joint, solver, &start, &deltas);
        assert_eq!(out.status, Status::Infeasible, "{solver}");
        assert!(out.status.is_hold());
        assert!(
            out.corrected.iter().all(|d| *d == Vector3::zeros()),
            "hold: zero displacement"
        );
    }
}

#[test]
fn greedy_can_trap_itself_where_the_joint_optimum_exists() {
    // Descend, then move over a box whose top is 4 cm above the fingertips while z may change
    // by only 2 cm a step: the greedy clamp, without look-ahead, cannot climb it in one step;
    // the joint optimum starts climbing a step earlier.
    let g = profile("G0");
    let safe = SafetyConstraints::default().eps_safe + g.fingertip_below_tcp_m;
    let b = KeepOutBox {
        min: [0.015, -0.1, 0.0],
        max: [0.3, 0.1, 0.04],
    };
    let c = SafetyConstraints {
        max_step_m: Some([0.12, 0.12, 0.02]),
        ..constraints(0.02, vec![b])
    };
    let start = Vector3::new(-0.03, 0.0, safe + 0.02);
    let deltas = vec![
        Vector3::new(0.0, 0.0, -0.02),
        Vector3::new(0.0, 0.0, 0.0),
        Vector3::new(0.1, 0.0, 0.0),
    ];
    let greedy = project(&g, &c, Mode::Greedy, SolverChoice::Auto, &start, &deltas);
    let joint = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    assert_eq!(joint.status, Status::Solved);
    assert_eq!(greedy.status, Status::Infeasible);
    assert!(violation(&g, &c, &start, &joint.corrected) <= TOL);
    let top = path(&start, &joint.corrected)[2].z - g.fingertip_below_tcp_m;
    assert!(
        (top - (0.04 + c.eps_safe)).abs() < 1e-12,
        "passes the box top with eps_safe: {top}"
    );
}

#[test]
fn a_case_where_clarabel_stalled_on_the_per_step_faces_is_solved_by_both() {
    // A case proptest found (projection_boxes.proptest-regressions): with the per-step faces as
    // they were chosen before each face bounded the waypoint before it too, the z bounds were
    // infeasible by 14 um, which the chain solver proved and clarabel could not (it stopped at
    // its iteration limit, and the projection retried one face for the chunk). Found with the
    // fingers' footprint the pads give (before G5 stated its reach). Both solvers must still
    // agree on it.
    let mut g = profile("G5");
    g.reach = None;
    let b = KeepOutBox {
        min: [0.0, 0.0, 0.048977165211049924],
        max: [0.02, 0.02, 0.0698027110163826],
    };
    let c = constraints(0.02040564594808091, vec![b]);
    let start = Vector3::new(-0.05542806894541113, 0.0, 0.12681586038153284);
    let mut deltas = vec![
        Vector3::new(0.03900928590431613, 0.0, -0.05019750886749906),
        Vector3::new(
            0.03807090497571112,
            0.019380209071788695,
            -0.07485019363964789,
        ),
    ];
    deltas.extend([Vector3::zeros(); 3]);
    let chain = project(&g, &c, Mode::Joint, SolverChoice::Chain, &start, &deltas);
    let qp = project(&g, &c, Mode::Joint, SolverChoice::Clarabel, &start, &deltas);
    assert_eq!(
        (chain.status, qp.status),
        (Status::Solved, Status::Solved),
        "{qp:?}"
    );
    assert!(violation(&g, &c, &start, &qp.corrected) <= TOL);
    assert!(
        (chain.cost - qp.cost).abs() < 1e-9,
        "{} vs {}",
        chain.cost,
        qp.cost
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn chain_matches_the_clarabel_oracle(
        (start, deltas) in start_and_chunk(12),
        step in 0.02f64..0.08,
        boxes in keepout(),
    ) {
        let g = profile("G5");
        let c = constraints(step, boxes);
        let chain = project(&g, &c, Mode::Joint, SolverChoice::Chain, &start, &deltas);
        let qp = project(&g, &c, Mode::Joint, SolverChoice::Clarabel, &start, &deltas);
        prop_assert_eq!(
            chain.status.is_hold(), qp.status.is_hold(), "chain {:?} vs clarabel {:?}", chain, qp
        );
        if !chain.status.is_hold() {
            prop_assert!(violation(&g, &c, &start, &chain.corrected) <= TOL);
            // The chain result is feasible and no costlier than clarabel's: it is the optimum.
            prop_assert!(
                chain.cost <= qp.cost + 1e-9, "chain {} vs clarabel {}", chain.cost, qp.cost
            );
            for (a, b) in chain.corrected.iter().zip(&qp.corrected) {
                prop_assert!((a - b).amax() < 1e-5, "{} vs {}", a, b);
            }
        }
    }

    #[test]
    fn every_solved_output_meets_every_family(
        (start, deltas) in start_and_chunk(16),
        step in 0.02f64..0.08,
        boxes in keepout(),
    ) {
        let g = profile("G1");
        let c = constraints(step, boxes);
        for mode in [Mode::Joint, Mode::Greedy, Mode::Independent] {
            let projector = Projector::new(&g, c.clone(), mode, SolverChoice::Auto).unwrap();
            let out = project(&g, &c, mode, SolverChoice::Auto, &start, &deltas);
            if !out.status.is_hold() {
                prop_assert!(violation(&g, &c, &start, &out.corrected) <= TOL, "{mode}: {out:?}");
                // Between the waypoints too: no segment cuts a box's corner.
                let grown = projector.constraints();
                let cut = segment_violation(&g, grown, &start, &out.corrected);
                prop_assert!(cut <= TOL, "{mode}: a segment {cut} m deep: {out:?}");
            }
        }
    }

    #[test]
    fn joint_is_idempotent_with_every_family(
        (start, deltas) in start_and_chunk(16),
        step in 0.02f64..0.08,
        boxes in keepout(),
    ) {
        let g = profile("G2");
        let c = constraints(step, boxes);
        let once = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
        prop_assume!(!once.status.is_hold());
        let twice = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &once.corrected);
        for (a, b) in once.corrected.iter().zip(&twice.corrected) {
            prop_assert!((a - b).amax() <= 1e-12);
        }
    }

    #[test]
    fn joint_never_costs_more_than_greedy_with_every_family(
        (start, deltas) in start_and_chunk(16),
        step in 0.02f64..0.08,
        boxes in keepout(),
    ) {
        let g = profile("G3");
        let c = constraints(step, boxes);
        let joint = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
        let greedy = project(&g, &c, Mode::Greedy, SolverChoice::Auto, &start, &deltas);
        if !greedy.status.is_hold() {
            prop_assert!(!joint.status.is_hold(), "greedy found a safe chunk, so one exists");
            prop_assert!(joint.cost <= greedy.cost + 1e-12);
        }
    }
}

#[test]
fn a_keepout_box_flush_with_a_workspace_wall_stays_feasible() {
    // Found by review: hi == lo on a band made the chain solver report a false infeasible. The
    // fingers alone: the hand's body, 10 cm wide, would not fit between box and wall.
    let mut g = profile("G0");
    g.reach = None;
    let wall = 0.344_032_280_245_574_03;
    let c = SafetyConstraints {
        workspace_min: Some([wall, -1.0, -1.0]),
        workspace_max: Some([2.0, 1.0, 1.0]),
        max_step_m: Some([0.02; 3]),
        // The projector grows the box by the hand's footprint: its face then lies at wall + 0.01.
        keepout_boxes: vec![KeepOutBox {
            min: [wall + 0.01 + g.footprint_radius_m(), -0.5, -0.5],
            max: [1.0, 0.5, 0.5],
        }],
        ..SafetyConstraints::default()
    };
    let start = Vector3::new(
        0.344_638_991_967_221_75,
        0.087_214_830_857_799_6,
        0.234_500_419_935_440_52,
    );
    let deltas = vec![Vector3::new(
        0.003_077_624_551_696_503,
        -0.002_585_331_882_013_131,
        -0.000_709_902_206_313_847_2,
    )];
    let chain = project(&g, &c, Mode::Joint, SolverChoice::Chain, &start, &deltas);
    let qp = project(&g, &c, Mode::Joint, SolverChoice::Clarabel, &start, &deltas);
    assert_eq!((chain.status, qp.status), (Status::Solved, Status::Solved));
    assert!((chain.cost - qp.cost).abs() < 1e-9);
}

#[test]
fn the_fingers_stay_out_of_a_box_beside_the_tcp() {
    // The TCP descends beside a box: the fingertip point misses it, a finger would not.
    let g = profile("G0");
    let b = KeepOutBox {
        min: [0.0, -0.05, 0.0],
        max: [0.1, 0.05, 0.06],
    };
    let c = constraints(0.05, vec![b]);
    let beside = b.min[0] - g.footprint_radius_m() / 2.0;
    let start = Vector3::new(beside, 0.0, 0.2);
    let deltas = vec![Vector3::new(0.0, 0.0, -0.05); 3];
    let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    assert_eq!(out.status, Status::Solved);
    for p in path(&start, &out.corrected) {
        let fingertip_z = p.z - g.fingertip_below_tcp_m;
        let clear_side = p.x + g.footprint_radius_m() + c.eps_safe <= b.min[0] + 1e-9;
        assert!(
            clear_side || fingertip_z >= b.max[2] + c.eps_safe - 1e-9,
            "{p:?}"
        );
    }
}

#[test]
fn the_hand_body_stays_out_of_a_tall_box_the_fingers_pass() {
    // A box 30 cm tall beside the descending TCP: the fingers (6.1 cm from the axis) clear it, the
    // Franka hand's body (10.4 cm from the axis, 13.4 cm above the TCP) would meet it.
    let g = profile("G0");
    let (body, above) = g.body_footprint_m().expect("G0 states its body");
    let b = KeepOutBox {
        min: [0.0, -0.2, 0.0],
        max: [0.1, 0.2, 0.3],
    };
    let c = constraints(0.05, vec![b]);
    let gap = (g.footprint_radius_m() + body) / 2.0 + c.eps_safe;
    let start = Vector3::new(b.min[0] - gap, 0.0, 0.3);
    let deltas = vec![Vector3::new(0.0, 0.0, -0.05); 3];
    let out = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    assert_eq!(out.status, Status::Solved);
    for p in path(&start, &out.corrected) {
        let body_clear_side = p.x + body + c.eps_safe <= b.min[0] + 1e-9;
        assert!(
            body_clear_side || p.z + above >= b.max[2] + c.eps_safe - 1e-9,
            "{p:?}"
        );
    }
    // The least correction leaves the last waypoint on a face of the box grown by the body: its
    // side (the body's reach and eps_safe away; cheaper here) or its top (the body eps_safe over).
    let last = *path(&start, &out.corrected).last().unwrap();
    let on_side = (last.x - (b.min[0] - body - c.eps_safe)).abs() < 1e-9;
    let on_top = (last.z - (b.max[2] + c.eps_safe - above)).abs() < 1e-9;
    assert!(on_side || on_top, "{last:?}");
    // Without the body stated, only the fingers are kept out: the chunk passes unchanged.
    let mut fingers_only = g.clone();
    fingers_only.reach = None;
    let out = project(
        &fingers_only,
        &c,
        Mode::Joint,
        SolverChoice::Auto,
        &start,
        &deltas,
    );
    assert_eq!(out.status, Status::Unchanged);
}

#[test]
fn a_stated_finger_reach_replaces_the_one_the_boxes_give() {
    // The 2F-85's follower links reach past its pads: a box the derived footprint passes is kept
    // the stated reach away.
    let g = profile("G5");
    let stated = g.footprint_radius_m();
    let mut derived = g.clone();
    derived.reach = None;
    assert!(stated > derived.footprint_radius_m() + 0.01);
    let b = KeepOutBox {
        min: [0.0, -0.05, 0.0],
        max: [0.1, 0.05, 0.06],
    };
    let c = constraints(0.05, vec![b]);
    let between = (stated + derived.footprint_radius_m()) / 2.0 + c.eps_safe;
    let start = Vector3::new(b.min[0] - between, 0.0, 0.25);
    let deltas = vec![Vector3::new(0.0, 0.0, -0.05); 3];
    let kept = project(&g, &c, Mode::Joint, SolverChoice::Auto, &start, &deltas);
    let passed = project(
        &derived,
        &c,
        Mode::Joint,
        SolverChoice::Auto,
        &start,
        &deltas,
    );
    assert_eq!(
        (kept.status, passed.status),
        (Status::Solved, Status::Unchanged)
    );
    let last = *path(&start, &kept.corrected).last().unwrap();
    let floor = b.max[2] + c.eps_safe + g.fingertip_below_tcp_m;
    assert!((last.z - floor).abs() < 1e-9, "{last:?}");
    for p in path(&start, &kept.corrected) {
        let clear_side = p.x + stated + c.eps_safe <= b.min[0] + 1e-9;
        let over = p.z - g.fingertip_below_tcp_m >= b.max[2] + c.eps_safe - 1e-9;
        assert!(clear_side || over, "{p:?}");
    }
}

#[test]
fn a_box_face_out_of_reach_within_the_step_bound_is_not_chosen() {
    // Found by the controller's property test: starting on top of one bin wall, a step towards
    // the other wall put the nominal point beyond the first wall's far face, which a 4.5 cm step
    // cannot reach; the top face can be kept instead.
    let g = profile("G0");
    let wall = |x0: f64, x1: f64| KeepOutBox {
        min: [x0, 0.1, 0.0],
        max: [x1, 0.3, 0.06],
    };
    let c = SafetyConstraints {
        max_step_m: Some([0.045; 3]),
        keepout_boxes: vec![wall(0.57, 0.58), wall(0.38, 0.39)],
        ..SafetyConstraints::default()
    };
    let start = Vector3::new(0.39125, 0.22, 0.08);
    let mut deltas = vec![Vector3::zeros(); 4];
    deltas[0].x = 0.09375;
    for solver in [SolverChoice::Chain, SolverChoice::Clarabel] {
        let out = project(&g, &c, Mode::Joint, solver, &start, &deltas);
        assert_eq!(out.status, Status::Solved, "{solver}");
    }
}

#[test]
fn a_chunk_heading_out_through_a_wall_it_cannot_jump_is_still_solved() {
    // Found by a property test: from inside the bin with the fingertips at the walls' top plus
    // eps_safe, a chunk heads out through a wall and down. Per step, the nearest faces (inside,
    // then beyond the wall) cannot be joined within the step bound; one face for the whole chunk
    // (stop before the wall, or pass over it) can.
    let g = profile("G0");
    let walls = vec![
        KeepOutBox {
            min: [0.57, 0.1, 0.0],
            max: [0.58, 0.3, 0.06],
        },
        KeepOutBox {
            min: [0.38, 0.1, 0.0],
            max: [0.39, 0.3, 0.06],
        },
    ];
    let c = SafetyConstraints::for_arm(&panda_arm(), 0.0, 0.01, walls).unwrap();
    let start = Vector3::new(0.46375, 0.22, 0.08);
    let deltas = vec![Vector3::new(-0.0625, -0.0625, -0.0625); 4];
    for solver in [SolverChoice::Chain, SolverChoice::Clarabel] {
        let out = project(&g, &c, Mode::Joint, solver, &start, &deltas);
        assert_eq!(out.status, Status::Solved, "{solver:?}");
        assert!(
            out.max_violation_m <= 1e-9,
            "{solver:?}: {}",
            out.max_violation_m
        );
    }
}

#[test]
fn a_segment_from_over_a_box_to_beside_it_does_not_cut_its_corner() {
    // The suite's one contact (G2, milk): both waypoints clear of the bin wall's grown box, one
    // over its top and one beside it, and the straight segment between them through its upper edge.
    let g = profile("G2");
    let wall = KeepOutBox {
        min: [-0.2, 0.1, 0.0],
        max: [0.2, 0.11, 0.06],
    };
    let c = constraints(0.05, vec![wall]);
    let projector = Projector::new(&g, c.clone(), Mode::Joint, SolverChoice::Auto).unwrap();
    let grown = projector.constraints().keepout_boxes[0];
    let eps = c.eps_safe;
    let below = g.fingertip_below_tcp_m;
    // The fingertip from 1 cm over the inflated box's top, 2 cm inside its far face, to 1 cm
    // beyond that face and 3 cm under its top: the segment reaches 7 mm into it.
    let start = Vector3::new(
        0.0,
        grown.max[1] + eps - 0.02,
        grown.max[2] + eps + below + 0.01,
    );
    let deltas = vec![Vector3::new(0.0, 0.03, -0.04)];
    let cut = segment_violation(&g, projector.constraints(), &start, &deltas);
    let tips_clear = violation(&g, projector.constraints(), &start, &deltas);
    assert!(
        tips_clear <= 0.0 && cut > 0.005,
        "the case: waypoints clear ({tips_clear}), the segment {cut} m deep"
    );
    for solver in [SolverChoice::Chain, SolverChoice::Clarabel] {
        let out = project(&g, &c, Mode::Joint, solver, &start, &deltas);
        assert_eq!(out.status, Status::Solved, "{solver:?}");
        let cut = segment_violation(&g, projector.constraints(), &start, &out.corrected);
        assert!(cut <= TOL, "{solver:?}: the segment {cut} m deep: {out:?}");
    }
}
