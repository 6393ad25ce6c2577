//! Exact solver for one axis of an axis-aligned projection: the chain-structured QP
//!
//! ```text
//! minimise   sum_j (s_j - d_j)^2
//! subject to lo_j <= x_j <= hi_j,   a_j <= s_j <= b_j,   x_j = x0 + s_0 + ... + s_j
//! ```
//!
//! by dynamic programming over the *inverse derivative* of the cost-to-come.
//!
//! Let `V_j(x)` be the least cost of reaching position `x` after step `j`. It is convex, and
//! instead of `V_j` we keep `X_j(lambda) = (V_j')^{-1}(lambda)`: the position where the slope of
//! `V_j` is `lambda`, a non-decreasing piecewise-linear function. In that representation the
//! two operations of the recursion are cheap:
//!
//! * adding step `j` (an infimal convolution with `(s - d_j)^2` on `[a_j, b_j]`) adds the ramp
//!   `d_j + clamp(lambda / 2, a_j - d_j, b_j - d_j)` to `X` — at most two new breakpoints;
//! * restricting to `[lo_j, hi_j]` clamps `X` — it removes the breakpoints it walks over and
//!   records the slopes `lam_lo_j`, `lam_hi_j` where `X` crosses the bounds.
//!
//! The optimal multipliers then follow backwards without storing any `V_j`: with
//! `lambda_T = 0` (free end), `lambda_j = clamp(lambda_{j+1}, lam_lo_j, lam_hi_j)` and
//! `s_j = d_j + clamp(lambda_j / 2, a_j - d_j, b_j - d_j)`. A forward pass costs
//! O(T * m) with m <= 4T live breakpoints (a shifted memmove per insertion); T = 64 takes a few
//! microseconds. Every step is a fixed sequence of float operations: the result is bit-identical
//! for identical input.

use std::collections::VecDeque;

/// Scratch space reused across solves (no allocation once warm).
#[derive(Debug, Default, Clone)]
pub(crate) struct ChainWorkspace {
    /// `(lambda, slope increment)` breakpoints of `X`, sorted by `lambda`.
    events: VecDeque<(f64, f64)>,
    /// `X(lambda) = left_a + left_s * lambda` left of the first breakpoint.
    left_a: f64,
    left_s: f64,
    /// `X(lambda) = right_a + right_s * lambda` right of the last breakpoint.
    right_a: f64,
    right_s: f64,
    lam_lo: Vec<f64>,
    lam_hi: Vec<f64>,
}

/// Relative size of the rounding error a walk over the breakpoints can accumulate.
const ROUNDING_RELATIVE: f64 = 1e-12;

/// True when a bound is missed by no more than accumulated rounding.
fn within_rounding(miss: f64, bound: f64) -> bool {
    miss <= ROUNDING_RELATIVE * (1.0 + bound.abs())
}

/// The first step whose bounds cannot be met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct InfeasibleAt(pub usize);

/// One axis of the problem, as slices of equal length T.
pub(crate) struct AxisProblem<'a> {
    pub x0: f64,
    pub d: &'a [f64],
    pub lo: &'a [f64],
    pub hi: &'a [f64],
    pub step_lo: f64,
    pub step_hi: f64,
}

impl ChainWorkspace {
    /// Solves one axis; writes the corrected steps `s` into `out`.
    pub(crate) fn solve(
        &mut self,
        p: &AxisProblem<'_>,
        out: &mut [f64],
    ) -> Result<(), InfeasibleAt> {
        let n = p.d.len();
        self.events.clear();
        self.left_a = p.x0;
        self.right_a = p.x0;
        self.left_s = 0.0;
        self.right_s = 0.0;
        self.lam_lo.clear();
        self.lam_hi.clear();
        for j in 0..n {
            self.add_ramp(p.d[j], p.step_lo - p.d[j], p.step_hi - p.d[j]);
            let lo = self.clamp_lower(p.lo[j]).ok_or(InfeasibleAt(j))?;
            let hi = self.clamp_upper(p.hi[j]).ok_or(InfeasibleAt(j))?;
            self.lam_lo.push(lo);
            self.lam_hi.push(hi);
        }
        let mut lambda = 0.0;
        for j in (0..n).rev() {
            if lambda < self.lam_lo[j] {
                lambda = self.lam_lo[j];
            } else if lambda > self.lam_hi[j] {
                lambda = self.lam_hi[j];
            }
            let (alpha, beta) = (p.step_lo - p.d[j], p.step_hi - p.d[j]);
            out[j] = p.d[j] + (0.5 * lambda).clamp(alpha, beta);
        }
        Ok(())
    }

    /// Adds `d + clamp(lambda / 2, alpha, beta)`; infinite `alpha`/`beta` mean no step bound.
    fn add_ramp(&mut self, d: f64, alpha: f64, beta: f64) {
        if alpha.is_finite() {
            self.left_a += d + alpha;
            self.insert(2.0 * alpha, 0.5);
        } else {
            self.left_a += d;
            self.left_s += 0.5;
        }
        if beta.is_finite() {
            self.right_a += d + beta;
            self.insert(2.0 * beta, -0.5);
        } else {
            self.right_a += d;
            self.right_s += 0.5;
        }
    }

    fn insert(&mut self, lambda: f64, slope: f64) {
        let at = self.events.partition_point(|&(l, _)| l <= lambda);
        self.events.insert(at, (lambda, slope));
    }

    /// Restricts `X` to `x >= lo`. Returns the largest slope at which the bound is active
    /// (`-inf` if it never is), or `None` if no position reaches `lo`.
    fn clamp_lower(&mut self, lo: f64) -> Option<f64> {
        let lowest = if self.left_s > 0.0 {
            f64::NEG_INFINITY
        } else {
            self.left_a
        };
        if lo == f64::NEG_INFINITY || lowest >= lo {
            return Some(f64::NEG_INFINITY);
        }
        let Some(&(first, _)) = self.events.front() else {
            // X is one line; it crosses `lo` only if it rises.
            if self.left_s <= 0.0 {
                return None;
            }
            let cross = (lo - self.left_a) / self.left_s;
            return Some(self.cut_left(cross, self.left_s, lo));
        };
        let mut lambda = first;
        let mut value = self.left_a + self.left_s * first;
        let mut slope = self.left_s;
        if value >= lo {
            // Crosses in the left tail, which rises (lowest < lo).
            let cross = first - (value - lo) / slope;
            return Some(self.cut_left(cross, slope, lo));
        }
        while let Some((_, increment)) = self.events.pop_front() {
            slope += increment;
            let next = match self.events.front() {
                Some(&(l, _)) => l,
                None => break,
            };
            let next_value = value + slope * (next - lambda);
            if next_value >= lo {
                let cross = lambda + (lo - value) / slope;
                return Some(self.cut_left(cross, slope, lo));
            }
            lambda = next;
            value = next_value;
        }
        // Past the last breakpoint: the right tail.
        if slope <= 0.0 {
            // A flat tail that misses `lo` by rounding only (a bound exactly at the edge of
            // reach, or a zero-width band) is met there.
            return within_rounding(lo - value, lo).then(|| self.cut_left(lambda, slope, lo));
        }
        let cross = lambda + (lo - value) / slope;
        Some(self.cut_left(cross, slope, lo))
    }

    fn cut_left(&mut self, cross: f64, slope: f64, lo: f64) -> f64 {
        self.events.push_front((cross, slope));
        self.left_a = lo;
        self.left_s = 0.0;
        cross
    }

    /// Restricts `X` to `x <= hi`. Returns the smallest slope at which the bound is active
    /// (`+inf` if it never is), or `None` if no position reaches `hi`.
    fn clamp_upper(&mut self, hi: f64) -> Option<f64> {
        let highest = if self.right_s > 0.0 {
            f64::INFINITY
        } else {
            self.right_a
        };
        if hi == f64::INFINITY || highest <= hi {
            return Some(f64::INFINITY);
        }
        let Some(&(last, _)) = self.events.back() else {
            if self.right_s <= 0.0 {
                return None;
            }
            let cross = (hi - self.right_a) / self.right_s;
            return Some(self.cut_right(cross, self.right_s, hi));
        };
        let mut lambda = last;
        let mut value = self.right_a + self.right_s * last;
        let mut slope = self.right_s;
        if value <= hi {
            let cross = last + (hi - value) / slope;
            return Some(self.cut_right(cross, slope, hi));
        }
        while let Some((_, increment)) = self.events.pop_back() {
            slope -= increment;
            let prev = match self.events.back() {
                Some(&(l, _)) => l,
                None => break,
            };
            let prev_value = value - slope * (lambda - prev);
            if prev_value <= hi {
                let cross = lambda - (value - hi) / slope;
                return Some(self.cut_right(cross, slope, hi));
            }
            lambda = prev;
            value = prev_value;
        }
        if slope <= 0.0 {
            return within_rounding(value - hi, hi).then(|| self.cut_right(lambda, slope, hi));
        }
        let cross = lambda - (value - hi) / slope;
        Some(self.cut_right(cross, slope, hi))
    }

    fn cut_right(&mut self, cross: f64, slope: f64, hi: f64) -> f64 {
        self.events.push_back((cross, -slope));
        self.right_a = hi;
        self.right_s = 0.0;
        cross
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn solve(
        x0: f64,
        d: &[f64],
        lo: &[f64],
        hi: &[f64],
        step: f64,
    ) -> Result<Vec<f64>, InfeasibleAt> {
        let mut ws = ChainWorkspace::default();
        let mut out = vec![0.0; d.len()];
        let p = AxisProblem {
            x0,
            d,
            lo,
            hi,
            step_lo: -step,
            step_hi: step,
        };
        ws.solve(&p, &mut out).map(|_| out)
    }

    #[test]
    fn facts_example_spreads_the_correction() {
        // eps 0.01, floor 0.01 below the start, dz = [-0.02, -0.02]: optimum nu = (0.015, 0.015).
        let s = solve(
            0.0,
            &[-0.02, -0.02],
            &[-0.01, -0.01],
            &[f64::INFINITY; 2],
            f64::INFINITY,
        )
        .unwrap();
        assert!(
            (s[0] - (-0.005)).abs() < 1e-15 && (s[1] - (-0.005)).abs() < 1e-15,
            "{s:?}"
        );
    }

    #[test]
    fn step_bound_moves_the_correction_forward() {
        // |s| <= 0.03 forbids fixing the deep second step alone: the first step must rise.
        let s = solve(0.0, &[0.0, -0.1], &[-1.0, -0.03], &[1.0, 1.0], 0.05).unwrap();
        assert!(
            s[1] >= -0.05 - 1e-15 && s[0] + s[1] >= -0.03 - 1e-15,
            "{s:?}"
        );
        assert!(
            (s[0] - 0.02).abs() < 1e-12 && (s[1] + 0.05).abs() < 1e-12,
            "{s:?}"
        );
    }

    #[test]
    fn unreachable_bound_is_infeasible_at_its_step() {
        // The floor rises by 0.2 at step 1 but a step can climb only 0.05.
        let r = solve(0.0, &[0.0, 0.0], &[-1.0, 0.2], &[1.0, 1.0], 0.05);
        assert_eq!(r, Err(InfeasibleAt(1)));
    }

    #[test]
    fn a_zero_width_band_at_the_edge_of_reach_is_feasible() {
        // Found by review: the floor rises exactly one capped step; rounding used to make it
        // look unreachable.
        let (x0, step) = (0.31196202441202114, 0.005105495857279019);
        let s = solve(
            x0,
            &[-0.016234713866787615],
            &[x0 + step],
            &[f64::INFINITY],
            step,
        )
        .unwrap();
        assert!((s[0] - step).abs() < 1e-15, "{s:?}");
        let s = solve(
            0.0,
            &[0.01, 0.01],
            &[0.005, 0.02],
            &[0.005, 0.02],
            f64::INFINITY,
        )
        .unwrap();
        assert!(
            (s[0] - 0.005).abs() < 1e-15 && (s[1] - 0.015).abs() < 1e-15,
            "{s:?}"
        );
    }

    #[test]
    fn crossing_bounds_are_infeasible() {
        let r = solve(0.0, &[0.0], &[0.5], &[0.4], f64::INFINITY);
        assert_eq!(r, Err(InfeasibleAt(0)));
    }
}
