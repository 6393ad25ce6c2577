//! Per-step, per-axis position bounds of the TCP derived from a constraint set, and the check
//! of a finished path against the original constraints.
//!
//! Keep-out boxes are not convex; they are convexified per step by choosing one face: the face
//! the *nominal* fingertip point is furthest outside of (largest signed clearance), among the
//! faces whose half-space leaves that step's other bounds satisfiable and is reachable from the
//! start within the per-step bounds. A nominal point inside a box therefore leaves through its
//! nearest reachable face. Each step's face bounds the waypoint before it too (the start, for
//! the first step, when some face holds it: the first step's face is then one that does), so
//! both ends of every straight segment lie in one half-space and the segment stays out of the
//! box, not only its waypoints. When those faces leave the chunk infeasible (a path crossing a
//! box would have to jump between faces), the projection tries again with one face per box for
//! the whole chunk (`FaceRule::Consistent`). The chosen face becomes one more axis bound, so
//! boxes keep the problem axis-aligned.

use nalgebra::Vector3;

use crate::constraints::SafetyConstraints;
use crate::limits::FEASIBILITY_TOLERANCE_M;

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

/// One face of a keep-out box at one step, as a TCP bound on one axis: `p[axis] <= bound` when
/// `upper`, else `p[axis] >= bound`; `clearance` is how far outside it the nominal point is.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Face {
    axis: usize,
    upper: bool,
    bound: f64,
    clearance: f64,
}

impl Face {
    /// Whether TCP coordinate `x` on the face's axis lies in its half-space, within `tol`.
    fn holds(&self, x: f64, tol: f64) -> bool {
        if self.upper {
            x <= self.bound + tol
        } else {
            x >= self.bound - tol
        }
    }

    /// Narrows step `k`'s bounds to the face's half-space.
    fn bound_step(&self, lo: &mut [Vec<f64>; 3], hi: &mut [Vec<f64>; 3], k: usize) {
        if self.upper {
            hi[self.axis][k] = hi[self.axis][k].min(self.bound);
        } else {
            lo[self.axis][k] = lo[self.axis][k].max(self.bound);
        }
    }
}

/// How each keep-out box is convexified over a chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum FaceRule {
    /// Per step, the face the nominal point is furthest outside of: the smallest correction,
    /// but a path that crosses a box may need two faces that no step bound can join.
    Nearest,
    /// One face for all of a chunk's steps: the one compatible at every step with the largest
    /// smallest clearance (stop before the box, or stay above it). The fallback when `Nearest`
    /// is infeasible.
    Consistent,
}

impl FaceRule {
    fn choose(self, steps: &[[Option<Face>; 6]]) -> Vec<Option<Face>> {
        let best = |row: &[Option<Face>; 6]| {
            row.iter()
                .flatten()
                .copied()
                .reduce(|a, b| if b.clearance > a.clearance { b } else { a })
        };
        match self {
            FaceRule::Nearest => steps.iter().map(best).collect(),
            FaceRule::Consistent => {
                let worst = |k: usize| {
                    steps
                        .iter()
                        .map(|row| row[k].map_or(f64::NEG_INFINITY, |f| f.clearance))
                        .fold(f64::INFINITY, f64::min)
                };
                let k = (0..6)
                    .filter(|&k| steps.iter().all(|row| row[k].is_some()))
                    .reduce(|a, b| if worst(b) > worst(a) { b } else { a });
                match k {
                    Some(k) => steps.iter().map(|row| row[k]).collect(),
                    None => steps.iter().map(best).collect(),
                }
            }
        }
    }
}

/// Offset from the TCP to the lowest fingertip point.
fn fingertip_offset(fingertip_below_tcp: f64) -> Vector3<f64> {
    Vector3::new(0.0, 0.0, -fingertip_below_tcp)
}

impl AxisBounds {
    pub(crate) fn len(&self) -> usize {
        self.d[0].len()
    }

    /// Fills the bounds for `deltas` starting at `start`, choosing the keep-out boxes' faces by
    /// `rule`.
    pub(crate) fn compute(
        &mut self,
        start: &Vector3<f64>,
        deltas: &[Vector3<f64>],
        fingertip_below_tcp: f64,
        c: &SafetyConstraints,
        rule: FaceRule,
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
        let floor = c.table_z + c.clearance_m() + fingertip_below_tcp;
        // The bounds without the boxes, per step.
        let mut p = *start;
        for delta in deltas {
            p += delta;
            let mut lo = [f64::NEG_INFINITY; 3];
            let mut hi = [f64::INFINITY; 3];
            lo[2] = floor;
            if let Some(min) = &c.workspace_min {
                (0..3).for_each(|a| lo[a] = lo[a].max(min[a]));
            }
            if let Some(max) = &c.workspace_max {
                (0..3).for_each(|a| hi[a] = hi[a].min(max[a]));
            }
            for a in 0..3 {
                self.d[a].push(delta[a]);
                self.nominal[a].push(p[a]);
                self.lo[a].push(lo[a]);
                self.hi[a].push(hi[a]);
            }
        }
        // Then box by box, in order: each face is checked against the bounds as the boxes before
        // it left them, and the chosen faces tighten those bounds.
        let shift = -fingertip_offset(fingertip_below_tcp); // TCP minus fingertip point
        for b in &c.keepout_boxes {
            let mut steps: Vec<[Option<Face>; 6]> = (0..n)
                .map(|j| {
                    // Where the TCP can be after j + 1 steps at most, per axis.
                    let travel = |a: usize| (j + 1) as f64 * self.step_hi[a];
                    // Faces in a fixed order (x-, x+, y-, y+, z-, z+) for determinism; None where
                    // the face's half-space is incompatible with the step's bounds or unreachable.
                    let mut row = [None; 6];
                    for a in 0..3 {
                        let x = self.nominal[a][j];
                        // TCP bounds: p_a <= below keeps it under the box, p_a >= above over it.
                        let below = (b.min[a] - c.clearance_m()) + shift[a];
                        let above = (b.max[a] + c.clearance_m()) + shift[a];
                        if below >= self.lo[a][j].max(start[a] - travel(a)) {
                            row[2 * a] = Some(Face {
                                axis: a,
                                upper: true,
                                bound: below,
                                clearance: below - x,
                            });
                        }
                        if above <= self.hi[a][j].min(start[a] + travel(a)) {
                            row[2 * a + 1] = Some(Face {
                                axis: a,
                                upper: false,
                                bound: above,
                                clearance: x - above,
                            });
                        }
                    }
                    row
                })
                .collect();
            // The segment from the start stays out of the box when the first step's face holds
            // the start too; a start inside the box (no face holds it) leaves by any face.
            // Within the feasibility tolerance: a start on a face, read through another rounding
            // of the same sums, holds it (the check then measures that first segment).
            let holds_start = |f: &Face| f.holds(start[f.axis], FEASIBILITY_TOLERANCE_M);
            if let Some(first) = steps.first_mut() {
                if first.iter().flatten().any(holds_start) {
                    first.iter_mut().for_each(|f| {
                        if f.is_some_and(|f| !holds_start(&f)) {
                            *f = None
                        }
                    });
                }
            }
            for (j, face) in rule.choose(&steps).into_iter().enumerate() {
                match face {
                    // The face bounds the waypoint before too: the segment ending here is in
                    // its half-space.
                    Some(f) => {
                        for k in j.saturating_sub(1)..=j {
                            f.bound_step(&mut self.lo, &mut self.hi, k);
                        }
                    }
                    // No face is compatible: force the step infeasible on z.
                    None => self.lo[2][j] = f64::INFINITY,
                }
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

/// How deep (metres) the straight segment `from -> to` of the fingertip point reaches into the box
/// `[lo, hi]` at its deepest; negative when it stays out (minus its distance along the axis it
/// clears by least). The depth along the segment is the least of six linear functions of the
/// segment's parameter, a concave function, so its maximum lies at an end or where two of them
/// cross.
fn segment_depth(from: &Vector3<f64>, to: &Vector3<f64>, lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
    // Face k's depth at t is value[k] + slope[k] * t.
    let mut value = [0.0; 6];
    let mut slope = [0.0; 6];
    for a in 0..3 {
        let step = to[a] - from[a];
        (value[2 * a], slope[2 * a]) = (from[a] - lo[a], step);
        (value[2 * a + 1], slope[2 * a + 1]) = (hi[a] - from[a], -step);
    }
    let depth = |t: f64| {
        (0..6)
            .map(|k| value[k] + slope[k] * t)
            .fold(f64::INFINITY, f64::min)
    };
    let mut deepest = depth(0.0).max(depth(1.0));
    for i in 0..6 {
        for k in i + 1..6 {
            let ds = slope[i] - slope[k];
            if ds != 0.0 {
                let t = (value[k] - value[i]) / ds;
                if t > 0.0 && t < 1.0 {
                    deepest = deepest.max(depth(t));
                }
            }
        }
    }
    deepest
}

/// Largest violation (metres) of the *original* constraints by the path `start + cumsum(steps)`:
/// table, workspace, step bounds, keep-out boxes (how deep the fingertip point's straight path
/// reaches into the eps-inflated box, waypoints and the segments between them) and planes. The
/// segment from a start already inside a box is not counted (the path leaves from there); its
/// end is. So a first step from inside a box thinner than one step could cross it: the boxes the
/// hand's reach grows are wider than the arm's step (the Panda's 5 cm). 0 when the path is
/// feasible; `+inf` when a waypoint is not finite.
pub(crate) fn path_violation(
    start: &Vector3<f64>,
    steps: &[Vector3<f64>],
    fingertip_below_tcp: f64,
    c: &SafetyConstraints,
    planes: &[(Vector3<f64>, f64)],
) -> f64 {
    let floor = c.table_z + c.clearance_m() + fingertip_below_tcp;
    let mut worst: f64 = 0.0;
    let mut p = *start;
    let mut previous_tip = *start + fingertip_offset(fingertip_below_tcp);
    for (j, s) in steps.iter().enumerate() {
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
            let lo = b.min.map(|m| m - c.clearance_m());
            let hi = b.max.map(|m| m + c.clearance_m());
            let inside = |t: &Vector3<f64>| (0..3).all(|a| t[a] > lo[a] && t[a] < hi[a]);
            let depth = if j == 0 && inside(&previous_tip) {
                segment_depth(&q, &q, &lo, &hi)
            } else {
                segment_depth(&previous_tip, &q, &lo, &hi)
            };
            worst = worst.max(depth);
        }
        previous_tip = q;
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
            (n / norm, h.offset / norm + c.clearance_m())
        })
        .collect()
}
