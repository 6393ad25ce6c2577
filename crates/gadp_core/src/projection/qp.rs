//! The general path: the joint QP over the whole chunk solved by clarabel. It handles every
//! constraint family including rotated planes, and is the oracle the chain solver is tested
//! against.
//!
//! Variables are the corrections `nu` (3T, index `3j + axis`). Rows, all `A nu + s = b`,
//! `s >= 0`:
//!
//! | block | rows | meaning |
//! |---|---|---|
//! | 0 | 3T | `sum_{i<=j} nu_i <= hi_j - nominal_j` per axis |
//! | 1 | 3T | `-sum_{i<=j} nu_i <= nominal_j - lo_j` per axis |
//! | 2 | 3T | `nu_k <= step_hi - d_k` (only with step bounds) |
//! | 3 | 3T | `-nu_k <= d_k - step_lo` (only with step bounds) |
//! | 4 | P*T | `-n . sum_{i<=j} nu_i <= n . q_j - rhs` per plane |
//!
//! The matrices depend only on T, the presence of step bounds and the plane normals, so they
//! are built once per horizon and reused; only `b` is refilled per call. The clarabel solver
//! itself is set up afresh for every call: a solver re-run after `update_b` returns answers
//! that differ from a fresh one in the last bits (its factorisation keeps state), and the
//! projection must give bit-identical output for identical input. Absent bounds use
//! [`QP_UNBOUNDED_M`].

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, NonnegativeConeT,
    SolverStatus,
};
use nalgebra::Vector3;

use super::bounds::AxisBounds;
use crate::error::ProjectionError;
use crate::limits::QP_UNBOUNDED_M;

/// What the QP reported.
pub(crate) enum QpOutcome {
    /// Corrections `nu` (3T) and the iteration count.
    Solved { iterations: u32 },
    /// Clarabel proved the constraints infeasible.
    Infeasible { iterations: u32 },
    /// Clarabel stopped without an answer.
    Failed { iterations: u32 },
}

/// The QP matrices for one horizon; reused while the horizon stays.
pub(crate) struct QpCache {
    horizon: usize,
    p_mat: CscMatrix<f64>,
    a_mat: CscMatrix<f64>,
    q: Vec<f64>,
    b: Vec<f64>,
    has_steps: bool,
}

fn settings() -> DefaultSettings<f64> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        // Rows with the stand-in bound stay, so every call has the same structure.
        .presolve_enable(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(200)
        .build()
        .expect("constant clarabel settings are valid")
}

/// Absent bounds (infinite) become the stand-in bound; `-inf` (a step made infeasible on
/// purpose) stays infeasible.
fn finite_or(v: f64) -> f64 {
    v.clamp(-QP_UNBOUNDED_M, QP_UNBOUNDED_M)
}

impl QpCache {
    pub(crate) fn horizon(&self) -> usize {
        self.horizon
    }

    /// Builds the matrices for `b.len()` steps.
    pub(crate) fn new(b: &AxisBounds, planes: &[(Vector3<f64>, f64)]) -> Self {
        let t = b.len();
        let n = 3 * t;
        let has_steps = b.step_lo.iter().chain(&b.step_hi).any(|s| s.is_finite());
        let step_rows = if has_steps { 6 * t } else { 0 };
        let m = 6 * t + step_rows + planes.len() * t;

        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for k in 0..n {
            let (i, axis) = (k / 3, k % 3);
            for j in i..t {
                rowval.push(3 * j + axis);
                nzval.push(1.0);
            }
            for j in i..t {
                rowval.push(n + 3 * j + axis);
                nzval.push(-1.0);
            }
            if has_steps {
                rowval.push(2 * n + k);
                nzval.push(1.0);
                rowval.push(3 * n + k);
                nzval.push(-1.0);
            }
            for (p, (normal, _)) in planes.iter().enumerate() {
                if normal[axis] != 0.0 {
                    for j in i..t {
                        rowval.push(6 * t + step_rows + p * t + j);
                        nzval.push(-normal[axis]);
                    }
                }
            }
            colptr.push(rowval.len());
        }
        let a_mat = CscMatrix::new(m, n, colptr, rowval, nzval);
        let p_mat = CscMatrix::new(n, n, (0..=n).collect(), (0..n).collect(), vec![2.0; n]);
        QpCache {
            horizon: t,
            p_mat,
            a_mat,
            q: vec![0.0; n],
            b: vec![0.0; m],
            has_steps,
        }
    }

    /// Solves for the current data, writing the corrections `nu` on success.
    pub(crate) fn solve(
        &mut self,
        b: &AxisBounds,
        planes: &[(Vector3<f64>, f64)],
        fingertip_offset: &Vector3<f64>,
        nu: &mut [[f64; 3]],
    ) -> Result<QpOutcome, ProjectionError> {
        fill_b(&mut self.b, b, planes, fingertip_offset, self.has_steps);
        let cones = [NonnegativeConeT(self.b.len())];
        let mut solver = DefaultSolver::new(
            &self.p_mat,
            &self.q,
            &self.a_mat,
            &self.b,
            &cones,
            settings(),
        )
        .map_err(|e| ProjectionError::Solver(e.to_string()))?;
        solver.solve();
        let sol = &solver.solution;
        let iterations = sol.iterations;
        Ok(match sol.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                for (j, row) in nu.iter_mut().enumerate() {
                    row.copy_from_slice(&sol.x[3 * j..3 * j + 3]);
                }
                QpOutcome::Solved { iterations }
            }
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpOutcome::Infeasible { iterations }
            }
            _ => QpOutcome::Failed { iterations },
        })
    }
}

fn fill_b(
    rhs: &mut [f64],
    b: &AxisBounds,
    planes: &[(Vector3<f64>, f64)],
    fingertip_offset: &Vector3<f64>,
    has_steps: bool,
) {
    let t = b.len();
    let n = 3 * t;
    for j in 0..t {
        for a in 0..3 {
            let k = 3 * j + a;
            let x = b.nominal[a][j];
            rhs[k] = finite_or(b.hi[a][j] - x);
            rhs[n + k] = finite_or(x - b.lo[a][j]);
            if has_steps {
                rhs[2 * n + k] = finite_or(b.step_hi[a] - b.d[a][j]);
                rhs[3 * n + k] = finite_or(b.d[a][j] - b.step_lo[a]);
            }
        }
    }
    let base = if has_steps { 4 * n } else { 2 * n };
    for (p, (normal, offset)) in planes.iter().enumerate() {
        for j in 0..t {
            let q =
                Vector3::new(b.nominal[0][j], b.nominal[1][j], b.nominal[2][j]) + fingertip_offset;
            rhs[base + p * t + j] = normal.dot(&q) - offset;
        }
    }
}
