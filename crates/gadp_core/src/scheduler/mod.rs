//! The action-chunk scheduler: turns chunks of actions, computed from timestamped observations,
//! into one command per controller tick. Pure logic: the caller passes the clock reading to every
//! call, so tests (and replays) control time exactly.
//!
//! * Action `i` of a chunk is due at `t_obs + i * dt + execution_offset_s`. Actions already due
//!   when the chunk arrives are dropped as stale (Diffusion Policy's real-robot runner does the
//!   same): they describe motion that should have started in the past.
//! * A newer chunk overlapping queued actions is merged slot by slot with a named
//!   [`aggregation`] function; queued actions past the new chunk's end are dropped, queued
//!   actions before its first slot stay and run first. Due times in the queue only increase.
//! * A chunk computed for another gripper profile than the mounted one is refused, and mounting
//!   a profile clears the queue: no action planned for one gripper runs with another.
//! * Queued actions whose whole period passed unexecuted (a late controller) are dropped as
//!   stale at the next tick; chunks from observations in the future are refused.
//! * When the last action's period has elapsed and nothing is queued, each tick returns
//!   [`Command::Hold`] and counts as starved (once an action has run since start, mount or
//!   resume: waiting for the first chunk is not starvation); after `max_starved_ticks`
//!   consecutive starved ticks the scheduler stops and returns [`Command::Stopped`] until
//!   [`Scheduler::resume`].
//! * NaN/Inf never pass: chunks with non-finite numbers are refused whole.

pub mod aggregation;

use std::collections::VecDeque;

use crate::error::SchedulerError;
use crate::limits::*;
use crate::mapping::ACTION_DIM;
use aggregation::{AggregateFn, AggregationRegistry, DEFAULT_AGGREGATION};

/// Scheduler settings, validated at construction.
#[derive(Debug, Clone, PartialEq)]
pub struct SchedulerConfig {
    /// Width of one action vector.
    pub action_dim: usize,
    /// Added to every due time, in seconds (latency compensation).
    pub execution_offset_s: f64,
    /// Consecutive starved ticks before the scheduler stops.
    pub max_starved_ticks: u32,
    /// Name of the aggregation function in the registry.
    pub aggregation: String,
}

impl Default for SchedulerConfig {
    fn default() -> Self {
        SchedulerConfig {
            action_dim: ACTION_DIM,
            execution_offset_s: 0.0,
            max_starved_ticks: STARVED_TICKS_DEFAULT,
            aggregation: DEFAULT_AGGREGATION.into(),
        }
    }
}

impl SchedulerConfig {
    /// Checks every field against its limit.
    pub fn validate(&self) -> Result<(), SchedulerError> {
        let bad = |field: &str, value: String, reason: String| SchedulerError::InvalidConfig {
            field: field.into(),
            value,
            reason,
        };
        if self.action_dim == 0 || self.action_dim > SCHEDULER_MAX_ACTION_DIM {
            return Err(bad(
                "action_dim",
                self.action_dim.to_string(),
                format!("must lie in [1, {SCHEDULER_MAX_ACTION_DIM}]"),
            ));
        }
        if !(self.execution_offset_s.is_finite()
            && self.execution_offset_s.abs() <= EXECUTION_OFFSET_MAX_S)
        {
            return Err(bad(
                "execution_offset_s",
                self.execution_offset_s.to_string(),
                format!("must lie in [-{EXECUTION_OFFSET_MAX_S}, {EXECUTION_OFFSET_MAX_S}] s"),
            ));
        }
        if self.max_starved_ticks == 0 {
            return Err(bad(
                "max_starved_ticks",
                "0".into(),
                "must be at least 1".into(),
            ));
        }
        Ok(())
    }
}

/// A chunk of actions as the policy sends it.
#[derive(Debug, Clone, PartialEq)]
pub struct Chunk {
    /// Sequence id; each accepted chunk must have a larger one than the last.
    pub seq: u64,
    /// Timestamp of the observation the chunk was computed from, in seconds (scheduler clock).
    pub t_obs: f64,
    /// Action period, in seconds.
    pub dt: f64,
    /// Id of the gripper profile the chunk was computed for.
    pub profile_id: String,
    /// Actions, row-major: `len / action_dim` rows.
    pub actions: Vec<f64>,
}

/// What [`Scheduler::submit`] did with an accepted chunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SubmitReport {
    /// Actions queued.
    pub queued: usize,
    /// Actions dropped because they were already due.
    pub stale: usize,
    /// Queued actions merged with one of this chunk's.
    pub merged: usize,
    /// Queued actions from older chunks dropped (past this chunk's end).
    pub superseded: usize,
}

/// One tick's command.
#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// Start executing this action now.
    Execute {
        /// The action vector.
        action: Vec<f64>,
        /// When it was due, in seconds.
        due: f64,
        /// How long after its due time it is emitted, in seconds.
        late_s: f64,
        /// Sequence id of the newest chunk that contributed to it.
        seq: u64,
    },
    /// The current action is still running and more are queued: keep going.
    Wait,
    /// Nothing left to do: hold the last target. Counts as a starved tick.
    Hold {
        /// Consecutive starved ticks so far.
        starved_ticks: u32,
    },
    /// Stopped after starvation; needs [`Scheduler::resume`].
    Stopped,
}

#[derive(Debug, Clone)]
struct Slot {
    due: f64,
    dt: f64,
    seq: u64,
    action: Vec<f64>,
}

/// Running totals, for monitoring.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SchedulerStats {
    /// Chunks accepted.
    pub chunks_accepted: u64,
    /// Chunks refused (any reason).
    pub chunks_refused: u64,
    /// Actions dropped as stale.
    pub actions_stale: u64,
    /// Actions emitted.
    pub actions_executed: u64,
    /// Starved ticks in total.
    pub starved_ticks_total: u64,
    /// Times the scheduler stopped on starvation.
    pub stops: u64,
}

/// The scheduler. See the module docs for the rules.
#[derive(Debug, Clone)]
pub struct Scheduler {
    config: SchedulerConfig,
    aggregate: AggregateFn,
    mounted: String,
    queue: VecDeque<Slot>,
    last_seq: Option<u64>,
    last_now: f64,
    /// End of the period of the last emitted action.
    busy_until: f64,
    /// Whether an action ran since start, mount or resume: only then does an empty queue
    /// count as starvation.
    armed: bool,
    starved: u32,
    stopped: bool,
    stats: SchedulerStats,
}

impl Scheduler {
    /// A scheduler with the built-in aggregation registry, for the mounted profile `profile_id`.
    pub fn new(config: SchedulerConfig, profile_id: &str) -> Result<Self, SchedulerError> {
        Self::with_registry(config, profile_id, &AggregationRegistry::default())
    }

    /// A scheduler looking its aggregation function up in `registry`.
    pub fn with_registry(
        config: SchedulerConfig,
        profile_id: &str,
        registry: &AggregationRegistry,
    ) -> Result<Self, SchedulerError> {
        config.validate()?;
        let aggregate = registry.get(&config.aggregation)?;
        Ok(Scheduler {
            config,
            aggregate,
            mounted: profile_id.to_string(),
            queue: VecDeque::new(),
            last_seq: None,
            last_now: f64::NEG_INFINITY,
            busy_until: f64::NEG_INFINITY,
            armed: false,
            starved: 0,
            stopped: false,
            stats: SchedulerStats::default(),
        })
    }

    /// The mounted gripper profile id.
    pub fn mounted_profile(&self) -> &str {
        &self.mounted
    }

    /// Actions queued.
    pub fn queued(&self) -> usize {
        self.queue.len()
    }

    /// True while stopped on starvation.
    pub fn is_stopped(&self) -> bool {
        self.stopped
    }

    /// Running totals.
    pub fn stats(&self) -> SchedulerStats {
        self.stats
    }

    /// The configuration.
    pub fn config(&self) -> &SchedulerConfig {
        &self.config
    }

    /// The latest clock reading accepted, in seconds (minus infinity before the first): every
    /// later call must pass one at least as large.
    pub fn clock_s(&self) -> f64 {
        self.last_now
    }

    fn advance_clock(&mut self, now: f64) -> Result<(), SchedulerError> {
        if !now.is_finite() {
            return Err(SchedulerError::InvalidClock {
                now,
                reason: "must be finite".into(),
            });
        }
        if now < self.last_now {
            return Err(SchedulerError::InvalidClock {
                now,
                reason: format!("went backwards from {}", self.last_now),
            });
        }
        self.last_now = now;
        Ok(())
    }

    /// Mounts another gripper profile: queued actions (planned for the old one) are dropped and
    /// from now on only chunks for `profile_id` are accepted. Returns the number dropped.
    pub fn mount_profile(&mut self, profile_id: &str) -> usize {
        let dropped = self.queue.len();
        self.queue.clear();
        self.mounted = profile_id.to_string();
        self.armed = false;
        self.starved = 0;
        self.busy_until = f64::NEG_INFINITY;
        dropped
    }

    /// Leaves the stopped state; queued actions already due are dropped as stale.
    pub fn resume(&mut self, now: f64) -> Result<usize, SchedulerError> {
        self.advance_clock(now)?;
        let before = self.queue.len();
        self.queue.retain(|s| s.due > now);
        let stale = before - self.queue.len();
        self.stats.actions_stale += stale as u64;
        if self.stopped {
            self.stopped = false;
            self.starved = 0;
            self.armed = false;
            self.busy_until = f64::NEG_INFINITY;
        }
        Ok(stale)
    }

    fn check_chunk(&self, c: &Chunk) -> Result<(), SchedulerError> {
        let invalid = |reason: String| SchedulerError::InvalidChunk { seq: c.seq, reason };
        if c.profile_id != self.mounted {
            return Err(SchedulerError::ForeignProfile {
                seq: c.seq,
                chunk_profile: c.profile_id.clone(),
                mounted: self.mounted.clone(),
            });
        }
        if let Some(last) = self.last_seq {
            if c.seq <= last {
                return Err(invalid(format!(
                    "sequence id not after the last accepted ({last})"
                )));
            }
        }
        if !c.t_obs.is_finite() {
            return Err(invalid(format!("t_obs = {} is not finite", c.t_obs)));
        }
        if c.t_obs > self.last_now + OBSERVATION_FUTURE_TOLERANCE_S {
            return Err(invalid(format!(
                "t_obs = {} lies in the future (now = {})",
                c.t_obs, self.last_now
            )));
        }
        if !(c.dt.is_finite() && (ACTION_PERIOD_MIN_S..=ACTION_PERIOD_MAX_S).contains(&c.dt)) {
            return Err(invalid(format!(
                "dt = {} outside [{ACTION_PERIOD_MIN_S}, {ACTION_PERIOD_MAX_S}] s",
                c.dt
            )));
        }
        let dim = self.config.action_dim;
        let rows = c.actions.len() / dim;
        if c.actions.is_empty() || c.actions.len() % dim != 0 || rows > SCHEDULER_MAX_CHUNK_LEN {
            return Err(invalid(format!(
                "{} numbers do not make 1 to {SCHEDULER_MAX_CHUNK_LEN} actions of width {dim}",
                c.actions.len()
            )));
        }
        if let Some(k) = c.actions.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "action {} element {} is not finite",
                k / dim,
                k % dim
            )));
        }
        Ok(())
    }

    /// Queues a chunk that arrives at `now`. A refused chunk leaves the queue as it was (the
    /// clock reading still counts: time has passed).
    pub fn submit(&mut self, chunk: &Chunk, now: f64) -> Result<SubmitReport, SchedulerError> {
        self.advance_clock(now)?;
        if let Err(e) = self.check_chunk(chunk) {
            self.stats.chunks_refused += 1;
            return Err(e);
        }
        self.last_seq = Some(chunk.seq);
        self.stats.chunks_accepted += 1;
        let dim = self.config.action_dim;
        let mut report = SubmitReport::default();
        let due_of = |i: usize| chunk.t_obs + i as f64 * chunk.dt + self.config.execution_offset_s;
        let Some(first) = (0..chunk.actions.len() / dim).find(|&i| due_of(i) > now) else {
            report.stale = chunk.actions.len() / dim;
            self.stats.actions_stale += report.stale as u64;
            return Ok(report);
        };
        report.stale = first;
        let mut fresh: Vec<Slot> = chunk.actions[first * dim..]
            .chunks_exact(dim)
            .enumerate()
            .map(|(k, a)| Slot {
                due: due_of(first + k),
                dt: chunk.dt,
                seq: chunk.seq,
                action: a.to_vec(),
            })
            .collect();
        // Queued slots from half a period before the first fresh one on overlap the chunk.
        let overlap_from = fresh[0].due - 0.5 * chunk.dt;
        let keep = self
            .queue
            .iter()
            .position(|s| s.due >= overlap_from)
            .unwrap_or(self.queue.len());
        let mut merged_action = vec![0.0; dim];
        let mut merged = vec![false; fresh.len()];
        for old in self.queue.drain(keep..) {
            // Nearest fresh slot; each fresh slot merges with at most one queued action.
            let slot = ((old.due - fresh[0].due) / chunk.dt).round().max(0.0) as usize;
            match fresh.get_mut(slot) {
                Some(new) if !merged[slot] => {
                    (self.aggregate)(&old.action, &new.action, &mut merged_action);
                    new.action.copy_from_slice(&merged_action);
                    merged[slot] = true;
                    report.merged += 1;
                }
                _ => report.superseded += 1,
            }
        }
        report.queued = fresh.len();
        self.queue.extend(fresh);
        self.stats.actions_stale += report.stale as u64;
        Ok(report)
    }

    /// The command for the tick at `now`.
    pub fn tick(&mut self, now: f64) -> Result<Command, SchedulerError> {
        self.advance_clock(now)?;
        if self.stopped {
            return Ok(Command::Stopped);
        }
        // An action whose whole period has passed unexecuted (the controller ticked too late)
        // describes motion that should be over: stale.
        while self.queue.front().is_some_and(|s| s.due + s.dt <= now) {
            self.queue.pop_front();
            self.stats.actions_stale += 1;
        }
        if self.queue.front().is_some_and(|s| s.due <= now) {
            let slot = self.queue.pop_front().expect("checked above");
            self.starved = 0;
            self.armed = true;
            self.busy_until = now.max(slot.due) + slot.dt;
            self.stats.actions_executed += 1;
            return Ok(Command::Execute {
                late_s: now - slot.due,
                due: slot.due,
                seq: slot.seq,
                action: slot.action,
            });
        }
        if !self.queue.is_empty() || now < self.busy_until {
            self.starved = 0;
            return Ok(Command::Wait);
        }
        if !self.armed {
            // Nothing was executed yet (start-up, after a swap or a resume): hold, not starved.
            return Ok(Command::Hold { starved_ticks: 0 });
        }
        self.starved += 1;
        self.stats.starved_ticks_total += 1;
        if self.starved >= self.config.max_starved_ticks {
            self.stopped = true;
            self.stats.stops += 1;
            return Ok(Command::Stopped);
        }
        Ok(Command::Hold {
            starved_ticks: self.starved,
        })
    }
}
