//! The checks a cell or object profile's fields go through, each naming the field it refused.

use crate::limits::{PROFILE_NAME_MAX_LEN, QUATERNION_NORM_TOLERANCE};

/// One broken rule of a cell or object profile, before the file name is attached.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// Dotted path of the field (`arm.home_joints_rad[3]`).
    pub field: String,
    /// The refused value, formatted.
    pub value: String,
    /// The rule.
    pub reason: String,
}

impl Violation {
    pub(crate) fn new(
        field: impl Into<String>,
        value: impl std::fmt::Debug,
        reason: impl Into<String>,
    ) -> Self {
        Violation {
            field: field.into(),
            value: format!("{value:?}"),
            reason: reason.into(),
        }
    }
}

/// A check's result: nothing, or the first broken rule.
pub type Checked = Result<(), Violation>;

/// `value` finite and within `[min, max]` (in `unit`).
pub(crate) fn in_range(field: &str, value: f64, min: f64, max: f64, unit: &str) -> Checked {
    if !value.is_finite() {
        return Err(Violation::new(field, value, "must be a finite number"));
    }
    if value < min || value > max {
        return Err(Violation::new(
            field,
            value,
            format!("must lie in [{min}, {max}] {unit}"),
        ));
    }
    Ok(())
}

/// Every element of `values` within `[min, max]`, named `field[i]`.
pub(crate) fn each_in_range(
    field: &str,
    values: &[f64],
    min: f64,
    max: f64,
    unit: &str,
) -> Checked {
    for (i, v) in values.iter().enumerate() {
        in_range(&format!("{field}[{i}]"), *v, min, max, unit)?;
    }
    Ok(())
}

/// `min < max` on every axis of a box given by two corners (both already finite).
pub(crate) fn ordered(field_max: &str, min: &[f64], max: &[f64]) -> Checked {
    if min.iter().zip(max).any(|(a, b)| a >= b) {
        return Err(Violation::new(
            field_max,
            max,
            format!("must exceed the lower corner {min:?} on every axis"),
        ));
    }
    Ok(())
}

/// The box `[inner_min, inner_max]` inside `[outer_min, outer_max]` (on the axes given).
pub(crate) fn inside(
    field: &str,
    inner: (&[f64], &[f64]),
    outer: (&[f64], &[f64]),
    what: &str,
) -> Checked {
    let (lo, hi) = inner;
    let (olo, ohi) = outer;
    let fits = (0..lo.len()).all(|a| olo[a] <= lo[a] && hi[a] <= ohi[a]);
    if !fits {
        return Err(Violation::new(
            field,
            (lo, hi),
            format!("must lie inside {what} {olo:?}..{ohi:?}"),
        ));
    }
    Ok(())
}

/// A unit quaternion (w, x, y, z), to the rounding of written decimals.
pub(crate) fn check_unit_quaternion(field: &str, q: &[f64; 4]) -> Checked {
    each_in_range(field, q, -1.0, 1.0, "")?;
    let norm = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    if (norm - 1.0).abs() > QUATERNION_NORM_TOLERANCE {
        return Err(Violation::new(
            field,
            q,
            format!("must be a unit quaternion (its norm is {norm})"),
        ));
    }
    Ok(())
}

/// A profile name: 1 to `PROFILE_NAME_MAX_LEN` letters, digits, `_`, `-`, `.`.
pub(crate) fn check_name(name: &str) -> Checked {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if name.is_empty() || name.len() > PROFILE_NAME_MAX_LEN || !name.chars().all(allowed) {
        return Err(Violation::new(
            "name",
            name,
            format!(
                "must be 1-{PROFILE_NAME_MAX_LEN} characters of letters, digits, '_', '-', '.'"
            ),
        ));
    }
    Ok(())
}
