//! Named chunk aggregation functions: how an action already queued from an older chunk is
//! combined with the action a newer chunk brings for the same time slot (LeRobot's registry).

use crate::error::SchedulerError;

/// `out = f(old, new)`, elementwise over the action vector; all three slices have equal length.
pub type AggregateFn = fn(old: &[f64], new: &[f64], out: &mut [f64]);

fn blend(w_old: f64, old: &[f64], new: &[f64], out: &mut [f64]) {
    for ((o, n), r) in old.iter().zip(new).zip(out.iter_mut()) {
        *r = w_old * o + (1.0 - w_old) * n;
    }
}

fn latest_only(_old: &[f64], new: &[f64], out: &mut [f64]) {
    out.copy_from_slice(new);
}

fn weighted_average(old: &[f64], new: &[f64], out: &mut [f64]) {
    blend(0.3, old, new, out);
}

fn average(old: &[f64], new: &[f64], out: &mut [f64]) {
    blend(0.5, old, new, out);
}

fn conservative(old: &[f64], new: &[f64], out: &mut [f64]) {
    blend(0.7, old, new, out);
}

/// The name the scheduler uses when none is configured.
pub const DEFAULT_AGGREGATION: &str = "latest_only";

/// A registry of aggregation functions by name.
#[derive(Debug, Clone)]
pub struct AggregationRegistry {
    entries: Vec<(String, AggregateFn)>,
}

impl Default for AggregationRegistry {
    /// The built-in functions: `latest_only` (new replaces old), `weighted_average`
    /// (0.3 old + 0.7 new), `average` (0.5 / 0.5) and `conservative` (0.7 old + 0.3 new).
    fn default() -> Self {
        let builtin: [(&str, AggregateFn); 4] = [
            ("latest_only", latest_only),
            ("weighted_average", weighted_average),
            ("average", average),
            ("conservative", conservative),
        ];
        AggregationRegistry {
            entries: builtin.iter().map(|(n, f)| (n.to_string(), *f)).collect(),
        }
    }
}

impl AggregationRegistry {
    /// Adds a function under a new name; an existing name is refused.
    pub fn register(&mut self, name: &str, f: AggregateFn) -> Result<(), SchedulerError> {
        if self.entries.iter().any(|(n, _)| n == name) {
            return Err(SchedulerError::InvalidConfig {
                field: "aggregation".into(),
                value: name.into(),
                reason: "is already registered".into(),
            });
        }
        self.entries.push((name.to_string(), f));
        Ok(())
    }

    /// Looks a function up by name.
    pub fn get(&self, name: &str) -> Result<AggregateFn, SchedulerError> {
        self.entries
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, f)| *f)
            .ok_or_else(|| SchedulerError::UnknownAggregation {
                name: name.into(),
                registered: self.names().join(", "),
            })
    }

    /// Registered names, in registration order.
    pub fn names(&self) -> Vec<&str> {
        self.entries.iter().map(|(n, _)| n.as_str()).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn unknown_names_list_the_registered_ones() {
        let err = AggregationRegistry::default().get("median").unwrap_err();
        assert!(
            err.to_string()
                .contains("latest_only, weighted_average, average, conservative"),
            "{err}"
        );
    }

    #[test]
    fn duplicate_registration_is_refused() {
        let mut r = AggregationRegistry::default();
        assert!(r.register("average", average).is_err());
        assert!(r.register("mine", average).is_ok());
        assert!(r.get("mine").is_ok());
    }

    proptest! {
        /// Every built-in is a convex combination: the result lies between old and new.
        #[test]
        fn builtins_stay_between_old_and_new(
            old in prop::collection::vec(-1.0f64..1.0, 1..8),
            shift in -1.0f64..1.0,
        ) {
            let new: Vec<f64> = old.iter().map(|o| o + shift).collect();
            let r = AggregationRegistry::default();
            for name in r.names() {
                let mut out = vec![0.0; old.len()];
                r.get(name).unwrap()(&old, &new, &mut out);
                for ((o, n), v) in old.iter().zip(&new).zip(&out) {
                    prop_assert!(*v >= o.min(*n) - 1e-12 && *v <= o.max(*n) + 1e-12, "{name}");
                }
            }
        }
    }
}
