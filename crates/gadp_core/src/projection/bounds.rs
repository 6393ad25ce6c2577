//! Per-step, per-axis position bounds of the TCP derived from a constraint set, and the check
//! of a finished path against the original constraints.
//!
//! Keep-out boxes are not convex; they are convexified per step by choosing one face: the face
//! the *nominal* fingertip point is furthest outside of (largest signed clearance), among the
//! faces whose half-space leaves that step's other bounds satisfiable and is reachable from the
//! start within the per-step bounds. A nominal point inside a box therefore leaves through its
//! nearest reachable face. The chosen face becomes one more axis bound,
//! so boxes keep the problem axis-aligned. Constraints hold at the chunk's waypoints; a straight
//! segment between two waypoints on different faces of a box may cut its corner.

use nalgebra::Vector3;

use crate::constraints::SafetyConstraints;

/// Per-axis arrays for a chunk of `len` steps (struct of arrays: the chain solver reads one axis).
#[derive(Debug, Default, Clone)]
pub(crate) struct AxisBounds {
    /// Nominal steps per axis.
    pub d: [Vec<f64>; 3],
    /// Nominal cumulative TCP positions per axis.
    pub nominal: [Vec<f64>; 3],
    /// Lower TCP bound per axis and step (`-inf` when none).
    pub lo: [Vec<f64>; 3],
    /// Upper TCP bound per axis and step (`+inf` when none).
    pub hi: [Vec<f64>; 3],
    /// Per-step displacement bounds per axis (`-inf`/`+inf` when none).
    pub step_lo: [f64; 3],
    pub step_hi: [f64; 3],
}

/// Offset from the TCP to the lowest fingertip point.
fn fingertip_offset(fingertip_below_tcp: f64) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -fingertip_below_tcp)
}

impl AxisBounds {
    pub(crate) fn len(&self) -> usize {
        self.d[0].len()
    }

    /// Fills the bounds for `deltas` starting at `start`.
    pub(crate) fn compute(
        &mut self,
        start: &Vector3<f64>,
        deltas: &[Vector3<f64>],
        fingertip_below_tcp: f64,
        c: &SafetyConstraints,
    ) {
        let n = deltas.len();
        for a in 0..3 {
            for v in [
                &mut self.d[a],
                &mut self.nominal[a],
                &mut self.lo[a],
                &mut self.hi[a],
            ] {
                v.clear();
                v.reserve(n);
            }
            let step = c.max_step_m.map(|s| s[a]).unwrap_or(f64::INFINITY);
            self.step_lo[a] = -step;
            self.step_hi[a] = step;
        }
        let floor = c.table_z + c.eps_safe + fingertip_below_tcp;
        let mut p = *start;
        for (j, delta) in deltas.iter().enumerate() {
            p += delta;
            // Where the TCP can be after j + 1 steps at most, per axis.
            let travel = |a: usize| (j + 1) as f64 * self.step_hi[a];
            let reach_lo = |a: usize| start[a] - travel(a);
            let reach_hi = |a: usize| start[a] + travel(a);
            let mut lo = [f64::NEG_INFINITY; 3];
            let mut hi = [f64::INFINITY; 3];
            lo[2] = floor;
            if let Some(min) = &c.workspace_min {
                (0..3).for_each(|a| lo[a] = lo[a].max(min[a]));
            }
            if let Some(max) = &c.workspace_max {
                (0..3).for_each(|a| hi[a] = hi[a].min(max[a]));
            }
            let q = p + fingertip_offset(fingertip_below_tcp);
            for b in &c.keepout_boxes {
                // Candidate faces in a fixed order (x-, x+, y-, y+, z-, z+) for determinism.
                let mut best: Option<(f64, usize, bool, f64)> = None;
                for a in 0..3 {
                    let tcp_shift = p[a] - q[a];
                    let below = (b.min[a] - c.eps_safe) + tcp_shift; // TCP bound: p_a <= below
                    let above = (b.max[a] + c.eps_safe) + tcp_shift; // TCP bound: p_a >= above
                    for (upper, bound, clearance) in
                        [(true, below, below - p[a]), (false, above, p[a] - above)]
                    {
                        let compatible = if upper {
                            bound >= lo[a].max(reach_lo(a))
                        } else {
                            bound <= hi[a].min(reach_hi(a))
                        };
                        let better = best.is_none_or(|(cl, _, _, _)| clearance > cl);
                        if compatible && better {
                            best = Some((clearance, a, upper, bound));
                        }
                    }
                }
                if let Some((_, a, upper, bound)) = best {
                    if upper {
                        hi[a] = hi[a].min(bound);
                    } else {
                        lo[a] = lo[a].max(bound);
                    }
                } else {
                    // No face is compatible: force the step infeasible on z.
                    lo[2] = f64::INFINITY;
                }
            }
            for a in 0..3 {
                self.d[a].push(delta[a]);
                self.nominal[a].push(p[a]);
                self.lo[a].push(lo[a]);
                self.hi[a].push(hi[a]);
            }
        }
    }

    /// Largest violation of the axis bounds by the nominal path on axis `a` (0 when feasible).
    pub(crate) fn nominal_violation(&self, a: usize) -> f64 {
        let mut worst: f64 = 0.0;
        for j in 0..self.len() {
            let x = self.nominal[a][j];
            let s = self.d[a][j];
            worst = worst
                .max(self.lo[a][j] - x)
                .max(x - self.hi[a][j])
                .max(self.step_lo[a] - s)
                .max(s - self.step_hi[a]);
        }
        worst
    }
}

/// Largest violation (metres) of the *original* constraints by the path `start + cumsum(steps)`:
/// table, workspace, step bounds, keep-out boxes (penetration depth into the eps-inflated box)
/// and planes. 0 when the path is feasible; `+inf` when a waypoint is not finite.
pub(crate) fn path_violation(
    start: &Vector3<f64>,
    steps: &[Vector3<f64>],
    fingertip_below_tcp: f64,
    c: &SafetyConstraints,
    planes: &[(Vector3<f64>, f64)],
) -> f64 {
    let floor = c.table_z + c.eps_safe + fingertip_below_tcp;
    let mut worst: f64 = 0.0;
    let mut p = *start;
    for s in steps {
        p += s;
        if !(p.iter().all(|c| c.is_finite()) && s.iter().all(|c| c.is_finite())) {
            return f64::INFINITY;
        }
        let q = p + fingertip_offset(fingertip_below_tcp);
        worst = worst.max(floor - p.z);
        for a in 0..3 {
            if let Some(min) = &c.workspace_min {
                worst = worst.max(min[a] - p[a]);
            }
            if let Some(max) = &c.workspace_max {
                worst = worst.max(p[a] - max[a]);
            }
            if let Some(step) = &c.max_step_m {
                worst = worst.max(s[a].abs() - step[a]);
            }
        }
        for b in &c.keepout_boxes {
            let depth = (0..3)
                .map(|a| (q[a] - (b.min[a] - c.eps_safe)).min((b.max[a] + c.eps_safe) - q[a]))
                .fold(f64::INFINITY, f64::min);
            worst = worst.max(depth);
        }
        for (normal, rhs) in planes {
            worst = worst.max(rhs - normal.dot(&q));
        }
    }
    worst
}

/// Normalised plane rows `(n, offset + eps_safe)` of a constraint set.
pub(crate) fn plane_rows(c: &SafetyConstraints) -> Vec<(Vector3<f64>, f64)> {
    c.planes
        .iter()
        .map(|h| {
            let n = Vector3::from(h.normal);
            let norm = n.norm();
            (n / norm, h.offset / norm + c.eps_safe)
        })
        .collect()
}
