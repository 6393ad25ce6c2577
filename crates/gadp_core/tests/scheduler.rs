//! The action-chunk scheduler: staleness, merging, profile safety, starvation.

use gadp_core::scheduler::{Chunk, Command, Scheduler, SchedulerConfig};
use gadp_core::SchedulerError;
use proptest::prelude::*;

const DT: f64 = 0.5;

fn config(aggregation: &str) -> SchedulerConfig {
    SchedulerConfig {
        action_dim: 1,
        aggregation: aggregation.into(),
        max_starved_ticks: 3,
        ..Default::default()
    }
}

fn chunk(seq: u64, t_obs: f64, profile: &str, actions: &[f64]) -> Chunk {
    Chunk {
        seq,
        t_obs,
        dt: DT,
        profile_id: profile.into(),
        actions: actions.to_vec(),
    }
}

fn executed(cmd: Command) -> Option<(f64, f64)> {
    match cmd {
        Command::Execute { action, due, .. } => Some((due, action[0])),
        _ => None,
    }
}

#[test]
fn actions_already_due_on_arrival_are_dropped() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    // Observation at t = 0, arrives at 0.6: actions due at 0 and 0.5 are stale.
    let r = s
        .submit(&chunk(1, 0.0, "G0@1", &[10.0, 11.0, 12.0, 13.0]), 0.6)
        .unwrap();
    assert_eq!((r.stale, r.queued), (2, 2));
    assert_eq!(s.tick(0.7).unwrap(), Command::Wait);
    assert_eq!(executed(s.tick(1.0).unwrap()), Some((1.0, 12.0)));
    assert_eq!(executed(s.tick(1.5).unwrap()), Some((1.5, 13.0)));
}

#[test]
fn latest_only_replaces_and_weighted_average_blends() {
    for (name, expect) in [
        ("latest_only", 20.0),
        ("weighted_average", 0.3 * 12.0 + 0.7 * 20.0),
    ] {
        let mut s = Scheduler::new(config(name), "G0@1").unwrap();
        s.submit(&chunk(1, 0.0, "G0@1", &[10.0, 11.0, 12.0, 13.0]), 0.1)
            .unwrap();
        // Second chunk from t_obs 0.5 arrives at 0.6: its slots are 1.0, 1.5, 2.0.
        let r = s
            .submit(&chunk(2, 0.5, "G0@1", &[19.0, 20.0, 21.0, 22.0]), 0.6)
            .unwrap();
        assert_eq!((r.stale, r.merged, r.superseded), (1, 2, 0), "{name}");
        assert_eq!(
            executed(s.tick(0.6).unwrap()),
            Some((0.5, 11.0)),
            "{name}: older slot first"
        );
        let (due, v) = executed(s.tick(1.0).unwrap()).unwrap();
        assert_eq!(due, 1.0);
        assert!((v - expect).abs() < 1e-12, "{name}: {v}");
    }
}

#[test]
fn foreign_profile_chunks_are_refused_and_mounting_clears_the_queue() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    let err = s
        .submit(&chunk(1, 0.0, "G3@2", &[1.0, 2.0]), 0.1)
        .unwrap_err();
    assert!(
        matches!(err, SchedulerError::ForeignProfile { .. }),
        "{err}"
    );
    s.submit(&chunk(2, 0.0, "G0@1", &[1.0, 2.0, 3.0]), 0.1)
        .unwrap();
    assert_eq!(s.mount_profile("G3@2"), 2);
    assert!(
        s.submit(&chunk(3, 0.0, "G0@1", &[1.0, 2.0]), 0.2).is_err(),
        "old profile refused"
    );
    assert!(s.submit(&chunk(4, 0.0, "G3@2", &[1.0, 2.0]), 0.2).is_ok());
}

#[test]
fn non_finite_and_malformed_chunks_are_refused_whole() {
    let mut s = Scheduler::new(
        SchedulerConfig {
            action_dim: 2,
            ..config("latest_only")
        },
        "G0@1",
    )
    .unwrap();
    for bad in [
        chunk(1, 0.0, "G0@1", &[1.0, f64::NAN, 2.0, 3.0]),
        chunk(2, 0.0, "G0@1", &[1.0, 2.0, f64::INFINITY, 3.0]),
        chunk(3, 0.0, "G0@1", &[1.0, 2.0, 3.0]),
        Chunk {
            dt: 0.0,
            ..chunk(4, 0.0, "G0@1", &[1.0, 2.0])
        },
        chunk(5, f64::NAN, "G0@1", &[1.0, 2.0]),
    ] {
        assert!(
            matches!(
                s.submit(&bad, 0.1),
                Err(SchedulerError::InvalidChunk { .. })
            ),
            "{bad:?}"
        );
    }
    assert_eq!(s.queued(), 0);
    assert_eq!(s.stats().chunks_refused, 5);
}

#[test]
fn out_of_order_chunks_and_backward_clocks_are_refused() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    s.submit(&chunk(5, 0.0, "G0@1", &[1.0, 2.0]), 0.1).unwrap();
    assert!(s.submit(&chunk(5, 0.0, "G0@1", &[1.0, 2.0]), 0.2).is_err());
    assert!(s.submit(&chunk(4, 0.0, "G0@1", &[1.0, 2.0]), 0.2).is_err());
    assert!(matches!(
        s.tick(0.1),
        Err(SchedulerError::InvalidClock { .. })
    ));
    assert_eq!(
        s.clock_s(),
        0.2,
        "a refused reading leaves the clock where it was"
    );
}

#[test]
fn starvation_holds_then_stops_until_resumed() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    s.submit(&chunk(1, 0.0, "G0@1", &[1.0, 2.0]), 0.1).unwrap();
    assert!(executed(s.tick(0.5).unwrap()).is_some());
    assert_eq!(
        s.tick(0.9).unwrap(),
        Command::Wait,
        "the last action's period is still running"
    );
    assert_eq!(s.tick(1.0).unwrap(), Command::Hold { starved_ticks: 1 });
    assert_eq!(s.tick(1.1).unwrap(), Command::Hold { starved_ticks: 2 });
    assert_eq!(s.tick(1.2).unwrap(), Command::Stopped);
    s.submit(&chunk(2, 1.2, "G0@1", &[1.0, 2.0, 3.0]), 1.3)
        .unwrap();
    assert_eq!(
        s.tick(1.8).unwrap(),
        Command::Stopped,
        "a new chunk does not restart the arm by itself"
    );
    assert_eq!(
        s.resume(1.8).unwrap(),
        1,
        "the slot due at 1.7 went stale while stopped"
    );
    assert_eq!(executed(s.tick(2.2).unwrap()), Some((2.2, 3.0)));
}

#[test]
fn invalid_configs_are_refused_naming_the_field() {
    let cases = [
        (
            SchedulerConfig {
                action_dim: 0,
                ..Default::default()
            },
            "action_dim",
        ),
        (
            SchedulerConfig {
                execution_offset_s: f64::NAN,
                ..Default::default()
            },
            "execution_offset_s",
        ),
        (
            SchedulerConfig {
                max_starved_ticks: 0,
                ..Default::default()
            },
            "max_starved_ticks",
        ),
    ];
    for (c, field) in cases {
        let err = Scheduler::new(c, "G0@1").unwrap_err();
        assert!(
            matches!(&err, SchedulerError::InvalidConfig { field: f, .. } if f == field),
            "{err}"
        );
    }
    let err = Scheduler::new(
        SchedulerConfig {
            aggregation: "median".into(),
            ..Default::default()
        },
        "x",
    )
    .unwrap_err();
    assert!(matches!(err, SchedulerError::UnknownAggregation { .. }));
}

#[derive(Debug, Clone)]
enum Event {
    Submit { age: f64, len: usize, foreign: bool },
    Tick,
    Swap,
}

fn events() -> impl Strategy<Value = Vec<(f64, Event)>> {
    let event = prop_oneof![
        3 => (0.0f64..1.2, 1usize..6, prop::bool::weighted(0.2))
            .prop_map(|(age, len, foreign)| Event::Submit { age, len, foreign }),
        6 => Just(Event::Tick),
        1 => Just(Event::Swap),
    ];
    prop::collection::vec((0.0f64..0.4, event), 1..80)
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(500))]

    /// Whatever arrives when: nothing emitted is stale on arrival, early, from another profile,
    /// or out of order, and each chunk action runs at most once.
    #[test]
    fn emitted_actions_are_fresh_ordered_and_for_the_mounted_profile(
        evs in events(),
        name in prop::sample::select(
            vec!["latest_only", "weighted_average", "average", "conservative"]
        ),
    ) {
        let profiles = ["G0@a", "G4@b"];
        let mut mounted = 0usize;
        let cfg = SchedulerConfig {
            action_dim: 2,
            max_starved_ticks: 1000,
            aggregation: name.into(),
            ..Default::default()
        };
        let mut s = Scheduler::new(cfg, profiles[mounted]).unwrap();
        let mut now = 0.0;
        let mut seq = 0u64;
        // seq -> (arrival time, profile index)
        let mut sent: Vec<(f64, usize)> = Vec::new();
        let mut last_due = f64::NEG_INFINITY;
        for (wait, ev) in evs {
            now += wait;
            match ev {
                Event::Submit { age, len, foreign } => {
                    let p = if foreign { 1 - mounted } else { mounted };
                    let actions: Vec<f64> = (0..len).flat_map(|i| [seq as f64, i as f64]).collect();
                    let c = Chunk {
                        seq, t_obs: now - age, dt: DT, profile_id: profiles[p].into(), actions
                    };
                    let accepted = s.submit(&c, now).is_ok();
                    prop_assert_eq!(accepted, !foreign);
                    sent.push((now, p));
                    seq += 1;
                }
                Event::Swap => {
                    mounted = 1 - mounted;
                    s.mount_profile(profiles[mounted]);
                }
                Event::Tick => {
                    if let Command::Execute { due, seq: from, .. } = s.tick(now).unwrap() {
                        let (arrived, p) = sent[from as usize];
                        prop_assert!(
                            due > arrived, "stale on arrival: due {due}, arrived {arrived}"
                        );
                        prop_assert!(due <= now, "early");
                        prop_assert_eq!(p, mounted, "planned for another profile");
                        prop_assert!(due > last_due, "out of order");
                        last_due = due;
                    }
                }
            }
        }
    }
}

#[test]
fn a_queued_action_half_a_period_before_the_new_chunk_is_merged_not_lost() {
    // Found by review: the tie at exactly -dt/2 used to drop the queued action.
    let mut s = Scheduler::new(config("average"), "G0@1").unwrap();
    s.submit(&chunk(1, 0.0, "G0@1", &[1.0, 2.0, 3.0]), 0.1)
        .unwrap(); // queued: 0.5, 1.0
                   // First fresh slot at 0.75: the queued 0.5 lies exactly half a period before it.
    let r = s
        .submit(&chunk(2, 0.25, "G0@1", &[10.0, 20.0, 30.0]), 0.3)
        .unwrap();
    assert_eq!(r.superseded, 0, "{r:?}");
}

#[test]
fn each_new_slot_merges_with_at_most_one_queued_action() {
    let mut s = Scheduler::new(config("average"), "G0@1").unwrap();
    // Old chunk at half the period: two queued actions fall on one new slot.
    s.submit(
        &Chunk {
            dt: 0.25,
            ..chunk(1, 0.0, "G0@1", &[0.0, 0.0, 0.0, 0.0])
        },
        0.0,
    )
    .unwrap();
    let r = s.submit(&chunk(2, 0.0, "G0@1", &[8.0, 8.0]), 0.0).unwrap();
    assert_eq!(r.merged + r.superseded, 3);
    let (_, v) = executed(s.tick(0.5).unwrap()).unwrap();
    assert_eq!(
        v, 4.0,
        "one average of old and new, not an average of averages"
    );
}

#[test]
fn chunks_from_future_observations_are_refused() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    let err = s
        .submit(&chunk(1, 1e6, "G0@1", &[1.0, 2.0]), 0.0)
        .unwrap_err();
    assert!(err.to_string().contains("future"), "{err}");
}

#[test]
fn actions_overdue_by_a_whole_period_are_dropped_at_the_tick() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    s.submit(&chunk(1, 0.0, "G0@1", &[1.0, 2.0, 3.0, 4.0]), 0.1)
        .unwrap();
    // The controller stalls until 1.2: the actions due at 0.5 (period over at 1.0) are stale.
    assert_eq!(executed(s.tick(1.2).unwrap()), Some((1.0, 3.0)));
    assert_eq!(s.stats().actions_stale, 2);
}

#[test]
fn waiting_for_the_first_chunk_is_not_starvation() {
    let mut s = Scheduler::new(config("latest_only"), "G0@1").unwrap();
    for k in 0..10 {
        assert_eq!(
            s.tick(k as f64 * 0.1).unwrap(),
            Command::Hold { starved_ticks: 0 }
        );
    }
    assert!(!s.is_stopped());
}
