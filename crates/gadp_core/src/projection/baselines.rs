//! The two comparison modes: the reference code's greedy per-step clamp and the paper's
//! literal independent form (eq. 7). Both work on the axis bounds of [`super::bounds`].

use super::bounds::AxisBounds;

/// Greedy, step by step (what the reference code does with IPOPT, one scalar problem per step):
/// each step is corrected as little as possible given the *already corrected* path before it,
/// with no look-ahead. Returns the first infeasible step when a step's bounds cannot be met
/// from where the greedy path stands.
// Axis-major bounds written into step-major rows: the two indices read clearer than zips.
#[allow(clippy::needless_range_loop)]
pub(crate) fn greedy(b: &AxisBounds, start: &[f64; 3], out: &mut [[f64; 3]]) -> Result<(), usize> {
    for a in 0..3 {
        let mut x = start[a];
        for j in 0..b.len() {
            let lo = b.lo[a][j].max(x + b.step_lo[a]);
            let hi = b.hi[a][j].min(x + b.step_hi[a]);
            if lo > hi {
                return Err(j);
            }
            let next = (x + b.d[a][j]).clamp(lo, hi);
            out[j][a] = next - x;
            x = next;
        }
    }
    Ok(())
}

/// The paper's eq. 7 read literally: each step's correction is computed against the *nominal*
/// cumulative path, ignoring the corrections before it, and step bounds are not part of it.
/// Corrections then accumulate when executed, so the real path over-corrects; the caller's
/// verification reports what that breaks.
#[allow(clippy::needless_range_loop)] // as `greedy`
pub(crate) fn independent(b: &AxisBounds, out: &mut [[f64; 3]]) -> Result<(), usize> {
    for a in 0..3 {
        for j in 0..b.len() {
            let (lo, hi) = (b.lo[a][j], b.hi[a][j]);
            if lo > hi {
                return Err(j);
            }
            let x = b.nominal[a][j];
            out[j][a] = b.d[a][j] + (x.clamp(lo, hi) - x);
        }
    }
    Ok(())
}
