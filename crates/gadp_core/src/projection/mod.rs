//! Safety projection of an action chunk (paper eqs. 6-8, solved jointly and exactly).
//!
//! Given the current TCP position `p0` and a chunk of T Cartesian displacements `d_j`, find the
//! smallest correction `nu` (least `sum ||nu_j||^2`) such that every waypoint of the *corrected,
//! cumulative* path `p_j = p0 + sum_{r<=j} (d_r + nu_r)` satisfies the constraint set:
//! lowest fingertip point at least `eps_safe` above the table, TCP inside the workspace box,
//! per-step displacement bounds, keep-out boxes (see [`bounds`] for how they are convexified)
//! and general half-spaces.
//!
//! Three modes:
//! * [`Mode::Joint`] (default): the exact optimum over the whole chunk. Axis-aligned constraint
//!   sets split into three independent chain QPs solved exactly by [`chain`]; sets with planes
//!   go to clarabel ([`qp`]).
//! * [`Mode::Greedy`]: the reference code's step-by-step clamp (no look-ahead).
//! * [`Mode::Independent`]: the paper's eq. 7 read literally (corrections not accumulated).
//!
//! Every result is checked against the original constraints. An infeasible set, a solver
//! failure or a path that the check refuses all return the *hold* fallback: zero displacement
//! for every step (the arm stays where it is), with a status that says why. A chunk that already
//! satisfies every constraint is returned unchanged, bit for bit.

mod baselines;
mod bounds;
pub(crate) mod chain;
mod qp;

use std::fmt;
use std::str::FromStr;

use nalgebra::Vector3;

use crate::constraints::{KeepOutBox, SafetyConstraints};
use crate::error::ProjectionError;
use crate::limits::{COORDINATE_LIMIT_M, FEASIBILITY_TOLERANCE_M, MAX_HORIZON, VERIFY_TOLERANCE_M};
use crate::profile::GripperProfile;
use bounds::{path_violation, plane_rows, AxisBounds, FaceRule};
use chain::{AxisProblem, ChainWorkspace};
use qp::{QpCache, QpOutcome};

/// How the correction is computed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Mode {
    /// Exact joint optimum over the chunk.
    #[default]
    Joint,
    /// Reference code's greedy per-step clamp.
    Greedy,
    /// Paper's eq. 7, corrections not accumulated.
    Independent,
}

/// Which solver the joint mode uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SolverChoice {
    /// The chain solver when every constraint is axis-aligned, else clarabel.
    #[default]
    Auto,
    /// The exact per-axis chain solver (axis-aligned constraint sets only).
    Chain,
    /// Clarabel's interior-point QP.
    Clarabel,
}

/// What happened to a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// The chunk already satisfied every constraint and is returned unchanged.
    Unchanged,
    /// The chunk was corrected and the corrected path satisfies every constraint.
    Solved,
    /// No chunk satisfies the constraints from this start: hold fallback returned.
    Infeasible,
    /// The solver stopped without an answer: hold fallback returned.
    SolverFailed,
    /// The mode's answer breaks a constraint (possible for greedy/independent): hold fallback.
    Violated,
}

impl Status {
    /// True when the returned chunk is the hold fallback.
    pub fn is_hold(self) -> bool {
        matches!(
            self,
            Status::Infeasible | Status::SolverFailed | Status::Violated
        )
    }
}

macro_rules! named_enum {
    ($ty:ident, $kind:literal, { $($variant:ident => $name:literal),+ $(,)? }) => {
        impl $ty {
            /// Every name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($name),+];

            /// The name used in configs and the Python API.
            pub fn name(self) -> &'static str {
                match self { $($ty::$variant => $name),+ }
            }
        }
        impl fmt::Display for $ty {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(self.name())
            }
        }
        impl FromStr for $ty {
            type Err = ProjectionError;
            fn from_str(s: &str) -> Result<Self, ProjectionError> {
                match s {
                    $($name => Ok($ty::$variant),)+
                    _ => Err(ProjectionError::UnknownName {
                        kind: $kind.into(),
                        name: s.into(),
                        expected: [$($name),+].join(", "),
                    }),
                }
            }
        }
    };
}

named_enum!(Mode, "mode", { Joint => "joint", Greedy => "greedy", Independent => "independent" });
named_enum!(SolverChoice, "solver", { Auto => "auto", Chain => "chain", Clarabel => "clarabel" });
named_enum!(Status, "status", {
    Unchanged => "unchanged", Solved => "solved", Infeasible => "infeasible",
    SolverFailed => "solver_failed", Violated => "violated",
});

/// The result of projecting one chunk.
#[derive(Debug, Clone, PartialEq)]
pub struct ProjectionOutcome {
    /// The chunk to execute (T displacements).
    pub corrected: Vec<Vector3<f64>>,
    /// `corrected - input` per step.
    pub correction: Vec<Vector3<f64>>,
    /// What happened.
    pub status: Status,
    /// Solver iterations: clarabel's count, or the number of chain/clamp passes (both attempts
    /// together when the joint projection retried with one face per keep-out box).
    pub iterations: u32,
    /// `sum ||correction_j||^2`.
    pub cost: f64,
    /// Largest constraint violation, in metres, of the path of the mode's answer (0 when
    /// feasible); for the hold fallback of `infeasible` and `solver_failed`, of the input chunk.
    pub max_violation_m: f64,
}

/// A reusable projector for one mounted gripper and one constraint set: the hot path of the
/// denoising loop. Scratch buffers and the clarabel set-up are kept between calls.
pub struct Projector {
    fingertip_offset: Vector3<f64>,
    fingertip_below_tcp: f64,
    constraints: SafetyConstraints,
    planes: Vec<(Vector3<f64>, f64)>,
    mode: Mode,
    use_chain: bool,
    bounds: AxisBounds,
    chain: ChainWorkspace,
    axis_steps: [Vec<f64>; 3],
    answer: Vec<[f64; 3]>,
    qp: Option<QpCache>,
}

/// Keep-out boxes grown for the hand, modelled as two stacked prisms about the tool axis: the
/// fingers (the profile's finger reach, from the fingertip up to the body) and, where the profile
/// states it, the body (its reach, from its lowest point up to the flange). Each prism turns every
/// box into one the fingertip point must stay out of: grown horizontally by the prism's reach (both
/// fingers at any yaw), its top lowered by how far the prism's bottom lies above the fingertip, its
/// bottom by how far the prism's top does, so that passing over a box keeps the prism's bottom
/// above it and passing under keeps its top below. A profile without the body keeps the fingertip
/// point alone under a box, as before the body was stated. The arm above the flange is not
/// modelled.
fn with_hand_footprint(mut c: SafetyConstraints, profile: &GripperProfile) -> SafetyConstraints {
    let grown = |b: &KeepOutBox, radius: f64, bottom_above_tip: f64, top_above_tip: f64| {
        let mut g = *b;
        for a in 0..2 {
            g.min[a] -= radius;
            g.max[a] += radius;
        }
        g.min[2] -= top_above_tip;
        g.max[2] -= bottom_above_tip;
        g
    };
    let below = profile.fingertip_below_tcp_m;
    let flange = profile.tcp_length_m + below; // above the fingertip
    let body = profile.body_footprint_m();
    let fingers_top = body.map_or(0.0, |(_, above_tcp)| above_tcp + below);
    let radius = profile.footprint_radius_m();
    let mut boxes: Vec<KeepOutBox> = c
        .keepout_boxes
        .iter()
        .map(|b| grown(b, radius, 0.0, fingers_top))
        .collect();
    if let Some((reach, above_tcp)) = body {
        boxes.extend(
            c.keepout_boxes
                .iter()
                .map(|b| grown(b, reach, above_tcp + below, flange)),
        );
    }
    c.keepout_boxes = boxes;
    c
}

impl Projector {
    /// A projector for `profile` under `constraints`. Refuses invalid constraints and mode /
    /// solver combinations that cannot handle the set (greedy, independent and the chain solver
    /// need axis-aligned constraints).
    pub fn new(
        profile: &GripperProfile,
        constraints: SafetyConstraints,
        mode: Mode,
        solver: SolverChoice,
    ) -> Result<Self, ProjectionError> {
        constraints.validate()?;
        let aligned = constraints.is_axis_aligned();
        let unsupported = |who: String| ProjectionError::Unsupported {
            mode: who,
            reason:
                "general half-space `planes`; use mode `joint` with solver `auto` or `clarabel`"
                    .into(),
        };
        if !aligned && mode != Mode::Joint {
            return Err(unsupported(mode.name().into()));
        }
        if !aligned && solver == SolverChoice::Chain {
            return Err(unsupported("joint/chain".into()));
        }
        let use_chain = match solver {
            SolverChoice::Auto => aligned,
            SolverChoice::Chain => true,
            SolverChoice::Clarabel => false,
        };
        let below = profile.fingertip_below_tcp_m;
        let constraints = with_hand_footprint(constraints, profile);
        Ok(Projector {
            fingertip_offset: Vector3::new(0.0, 0.0, -below),
            fingertip_below_tcp: below,
            planes: plane_rows(&constraints),
            constraints,
            mode,
            use_chain,
            bounds: AxisBounds::default(),
            chain: ChainWorkspace::default(),
            axis_steps: Default::default(),
            answer: Vec::new(),
            qp: None,
        })
    }

    /// The constraint set in use (keep-out boxes grown by the hand's footprint).
    pub fn constraints(&self) -> &SafetyConstraints {
        &self.constraints
    }

    /// The mode in use.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Projects one chunk starting at TCP position `start`.
    pub fn project(
        &mut self,
        start: &Vector3<f64>,
        deltas: &[Vector3<f64>],
    ) -> Result<ProjectionOutcome, ProjectionError> {
        check_input(start, deltas)?;
        let outcome = self.project_with(start, deltas, FaceRule::Nearest)?;
        // The baselines keep the reference's per-step faces: only the joint projection retries.
        // Clarabel may stop without a certificate (SolverFailed) where the per-step faces are
        // infeasible by a hair (a proptest case: by 14 um, its primal residual stalled there),
        // so that retries too; the chain solver decides feasibility exactly.
        let joint = self.mode == Mode::Joint;
        if joint
            && matches!(outcome.status, Status::Infeasible | Status::SolverFailed)
            && !self.constraints.keepout_boxes.is_empty()
        {
            // The iteration count covers both attempts: a stall is the costly case.
            let mut retry = self.project_with(start, deltas, FaceRule::Consistent)?;
            retry.iterations = retry.iterations.saturating_add(outcome.iterations);
            return Ok(retry);
        }
        Ok(outcome)
    }

    fn project_with(
        &mut self,
        start: &Vector3<f64>,
        deltas: &[Vector3<f64>],
        rule: FaceRule,
    ) -> Result<ProjectionOutcome, ProjectionError> {
        let t = deltas.len();
        self.bounds.compute(
            start,
            deltas,
            self.fingertip_below_tcp,
            &self.constraints,
            rule,
        );
        let violation = |s: &Self, steps: &[Vector3<f64>]| {
            path_violation(
                start,
                steps,
                s.fingertip_below_tcp,
                &s.constraints,
                &s.planes,
            )
        };
        let input_violation = violation(self, deltas);
        if input_violation <= FEASIBILITY_TOLERANCE_M {
            return Ok(ProjectionOutcome {
                corrected: deltas.to_vec(),
                correction: vec![Vector3::zeros(); t],
                status: Status::Unchanged,
                iterations: 0,
                cost: 0.0,
                max_violation_m: 0.0,
            });
        }
        self.answer.clear();
        self.answer.resize(t, [0.0; 3]);
        let (solved, iterations) = match self.mode {
            Mode::Joint if self.use_chain => self.solve_chain(start),
            Mode::Joint => self.solve_qp()?,
            Mode::Greedy => {
                let from = [start.x, start.y, start.z];
                (
                    baselines::greedy(&self.bounds, &from, &mut self.answer)
                        .map_err(|_| Status::Infeasible),
                    1,
                )
            }
            Mode::Independent => (
                baselines::independent(&self.bounds, &mut self.answer)
                    .map_err(|_| Status::Infeasible),
                1,
            ),
        };
        let hold = |status: Status, max_violation_m: f64| ProjectionOutcome {
            corrected: vec![Vector3::zeros(); t],
            correction: deltas.iter().map(|d| -d).collect(),
            status,
            iterations,
            cost: deltas.iter().map(|d| d.norm_squared()).sum(),
            max_violation_m,
        };
        if let Err(status) = solved {
            return Ok(hold(status, input_violation));
        }
        let corrected: Vec<Vector3<f64>> = self.answer.iter().map(|s| Vector3::from(*s)).collect();
        let max_violation_m = violation(self, &corrected);
        if max_violation_m.is_nan() || max_violation_m > VERIFY_TOLERANCE_M {
            return Ok(hold(Status::Violated, max_violation_m));
        }
        let correction: Vec<Vector3<f64>> =
            corrected.iter().zip(deltas).map(|(c, d)| c - d).collect();
        Ok(ProjectionOutcome {
            cost: correction.iter().map(|c| c.norm_squared()).sum(),
            corrected,
            correction,
            status: Status::Solved,
            iterations,
            max_violation_m: max_violation_m.max(0.0),
        })
    }

    /// Joint mode, axis-aligned: three chain QPs; an axis whose nominal path is feasible keeps
    /// its steps (its optimum is the zero correction).
    fn solve_chain(&mut self, start: &Vector3<f64>) -> (Result<(), Status>, u32) {
        let mut passes = 0;
        for a in 0..3 {
            let b = &self.bounds;
            let steps = &mut self.axis_steps[a];
            steps.clear();
            if b.nominal_violation(a) <= 0.0 {
                steps.extend_from_slice(&b.d[a]);
            } else {
                steps.resize(b.len(), 0.0);
                let problem = AxisProblem {
                    x0: start[a],
                    d: &b.d[a],
                    lo: &b.lo[a],
                    hi: &b.hi[a],
                    step_lo: b.step_lo[a],
                    step_hi: b.step_hi[a],
                };
                passes += 1;
                if self.chain.solve(&problem, steps).is_err() {
                    return (Err(Status::Infeasible), passes);
                }
            }
            for (row, s) in self.answer.iter_mut().zip(steps.iter()) {
                row[a] = *s;
            }
        }
        (Ok(()), passes)
    }

    /// Joint mode through clarabel; answer rows become `d + nu`.
    fn solve_qp(&mut self) -> Result<(Result<(), Status>, u32), ProjectionError> {
        let t = self.bounds.len();
        if !matches!(&self.qp, Some(q) if q.horizon() == t) {
            self.qp = Some(QpCache::new(&self.bounds, &self.planes));
        }
        let qp = self.qp.as_mut().expect("set up above");
        let outcome = qp.solve(
            &self.bounds,
            &self.planes,
            &self.fingertip_offset,
            &mut self.answer,
        )?;
        Ok(match outcome {
            QpOutcome::Solved { iterations } => {
                for (j, row) in self.answer.iter_mut().enumerate() {
                    for (x, d) in row.iter_mut().zip(&self.bounds.d) {
                        *x += d[j];
                    }
                }
                (Ok(()), iterations)
            }
            QpOutcome::Infeasible { iterations } => (Err(Status::Infeasible), iterations),
            QpOutcome::Failed { iterations } => (Err(Status::SolverFailed), iterations),
        })
    }
}

fn check_input(start: &Vector3<f64>, deltas: &[Vector3<f64>]) -> Result<(), ProjectionError> {
    let invalid = |what: String, reason: String| ProjectionError::InvalidInput { what, reason };
    if let Some(a) = (0..3).find(|&a| !start[a].is_finite()) {
        return Err(invalid(format!("start_tcp[{a}]"), "must be finite".into()));
    }
    if let Some(a) = (0..3).find(|&a| start[a].abs() > COORDINATE_LIMIT_M) {
        return Err(invalid(
            format!("start_tcp[{a}]"),
            format!("must lie within the cell (|coordinate| <= {COORDINATE_LIMIT_M} m)"),
        ));
    }
    if deltas.is_empty() || deltas.len() > MAX_HORIZON {
        return Err(invalid(
            "deltas".into(),
            format!("must hold 1 to {MAX_HORIZON} displacements"),
        ));
    }
    for (j, d) in deltas.iter().enumerate() {
        if let Some(a) = (0..3).find(|&a| !d[a].is_finite()) {
            return Err(invalid(
                format!("deltas[{j}][{a}]"),
                "must be finite".into(),
            ));
        }
        if let Some(a) = (0..3).find(|&a| d[a].abs() > COORDINATE_LIMIT_M) {
            let reason = format!("must be at most {COORDINATE_LIMIT_M} m");
            return Err(invalid(format!("deltas[{j}][{a}]"), reason));
        }
    }
    Ok(())
}

/// One-shot projection (sets up a [`Projector`] and uses it once).
pub fn project_chunk(
    start: &Vector3<f64>,
    deltas: &[Vector3<f64>],
    profile: &GripperProfile,
    constraints: &SafetyConstraints,
    mode: Mode,
) -> Result<ProjectionOutcome, ProjectionError> {
    Projector::new(profile, constraints.clone(), mode, SolverChoice::Auto)?.project(start, deltas)
}
