//! When things happen in a run: the event steps (samples, snapshots, dump frames, the
//! end), the Phi_av accumulators they feed, and when a checkpoint is due.

use std::time::{Duration, Instant};

use crate::events::{Plan, Saved, Schedule};
use crate::failure::Failure;
use crate::setup::Setup;

/// Why a checkpoint cannot continue this run (its checksum was fine, so a bug or a
/// crafted file).
pub fn refused(why: impl std::fmt::Display) -> Failure {
    Failure::Io(format!("the checkpoint does not continue this run: {why}"))
}

/// The event schedule and the accumulators of one run.
pub struct RunLoop {
    /// The first step (0, or that of the initial state) and the last.
    pub first: u64,
    pub end: u64,
    sample_every: u64,
    dump_every: Option<u64>,
    snapshots: Vec<u64>,
    pub next_snapshot: usize,
    /// Phi_av takes samples with step + window > end.
    average_window: u64,
    pub phi_sum: f64,
    pub phi_count: u64,
    pub phi_last: Option<f64>,
}

impl RunLoop {
    pub fn new(setup: &Setup, plan: &Plan<'_>, first: u64) -> RunLoop {
        let end = setup.end_step();
        let mut snapshots: Vec<u64> = plan
            .snapshot_times
            .iter()
            .filter(|t| t.is_finite() && **t >= 0.0)
            .map(|t| (t / setup.dt).round() as u64)
            .filter(|&n| n >= first && n <= end)
            .collect();
        snapshots.sort_unstable();
        snapshots.dedup();
        RunLoop {
            first,
            end,
            sample_every: ((setup.sample_every / setup.dt).round() as u64).max(1),
            dump_every: plan.dump_every.map(|k| k.max(1)),
            snapshots,
            next_snapshot: 0,
            average_window: (setup.average_over / setup.dt).round() as u64,
            phi_sum: 0.0,
            phi_count: 0,
            phi_last: None,
        }
    }

    /// The next step after `n` at which something is observed.
    pub fn next_event(&self, n: u64) -> u64 {
        let sample = (n / self.sample_every + 1) * self.sample_every;
        let snap = self
            .snapshots
            .get(self.next_snapshot)
            .copied()
            .unwrap_or(u64::MAX);
        let dump = self.dump_every.map_or(u64::MAX, |k| (n / k + 1) * k);
        sample.min(snap).min(dump).min(self.end)
    }

    pub fn is_dump(&self, n: u64) -> bool {
        self.dump_every
            .is_some_and(|k| n.is_multiple_of(k) || n == self.end || n == self.first)
    }

    pub fn is_sample(&self, n: u64) -> bool {
        n.is_multiple_of(self.sample_every) || n == self.end
    }

    pub fn take_snapshot(&mut self, n: u64) -> bool {
        if self.snapshots.get(self.next_snapshot) == Some(&n) {
            self.next_snapshot += 1;
            true
        } else {
            false
        }
    }

    /// Take over a checkpoint's accumulators, checking that they fit this schedule.
    pub fn resume(&mut self, saved: &Saved) -> Result<(), Failure> {
        let n = saved.step;
        let k = saved.next_snapshot;
        let fits = n < self.end
            && k <= self.snapshots.len()
            && self.snapshots[..k].iter().all(|&s| s <= n)
            && self.snapshots[k..].iter().all(|&s| s > n);
        if !fits {
            return Err(refused(format!(
                "step {n} and {k} snapshots taken do not fit a run of {} steps with snapshots at \
                 steps {:?}",
                self.end, self.snapshots
            )));
        }
        self.next_snapshot = k;
        self.phi_sum = saved.phi_sum;
        self.phi_count = saved.phi_count;
        self.phi_last = saved.phi_last;
        Ok(())
    }

    pub fn add_phi(&mut self, n: u64, phi: f64) {
        if n + self.average_window > self.end {
            self.phi_sum += phi;
            self.phi_count += 1;
        }
        self.phi_last = Some(phi);
    }
}

/// When a checkpoint is due: the [`Schedule`], and when the last one was saved.
#[derive(Debug)]
pub struct CheckpointClock {
    every: Option<Duration>,
    every_steps: Option<u64>,
    /// The step and the time of the last checkpoint (or of the start).
    last: (u64, Instant),
    /// The step of the last look at the clock.
    last_clock: u64,
}

impl CheckpointClock {
    /// A clock started at `step`, `since`.
    pub fn new(schedule: &Schedule, step: u64, since: Instant) -> CheckpointClock {
        CheckpointClock {
            every: schedule.every,
            every_steps: schedule.every_steps,
            last: (step, since),
            last_clock: step,
        }
    }

    /// Whether a checkpoint is due at the event step `step`: always when the run is
    /// `stopping`.
    pub fn due(&mut self, step: u64, stopping: bool) -> bool {
        if stopping {
            return true;
        }
        let (at, when) = self.last;
        if self.every_steps.is_some_and(|k| step >= at + k) {
            return true;
        }
        // The clock is read at most every 64 steps.
        match self.every {
            Some(every) if step >= self.last_clock + 64 => {
                self.last_clock = step;
                when.elapsed() >= every
            }
            _ => false,
        }
    }

    /// A checkpoint of `step` has been saved, now.
    pub fn saved(&mut self, step: u64) {
        self.last = (step, Instant::now());
        self.last_clock = step;
    }
}
