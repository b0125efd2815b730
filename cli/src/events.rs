//! What the run loop ([`crate::simulate`]) takes and hands out. A front end describes a run
//! ([`Plan`], [`Schedule`], a [`Saved`] state to continue from), then consumes the run's
//! [`Event`]s in order: samples, snapshots, dump frames, progress, checkpoints due, a stop,
//! and last the [`Outcome`]. Nothing flows back: a front end never calls into the loop.

use std::time::Duration;

use shaketray_kernel::{Counters, Counts, PhaseTimes, PlacementReport, Species};

/// One particle as drawn in a snapshot or written to a dump (1D: y = 0 and v_y = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub species: Species,
    /// Diameter, cm (the species').
    pub diameter: f64,
    /// Position in [0, W)^2, cm.
    pub pos: [f64; 2],
    /// Velocity, cm/s.
    pub vel: [f64; 2],
}

/// A state to start from instead of the random placement (2D) or the block (1D): read
/// from a LAMMPS data file or dump frame (`run --from-lammps`). 1D: only `pos[i][0]` and
/// `vel[i][0]` are used.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    pub species: Vec<Species>,
    pub pos: Vec<[f64; 2]>,
    pub vel: Vec<[f64; 2]>,
    /// Step count n of the state (t = n dt).
    pub step: u64,
}

impl Initial {
    pub fn counts(&self) -> Counts {
        let large = self
            .species
            .iter()
            .filter(|s| **s == Species::Large)
            .count();
        Counts {
            large,
            small: self.species.len() - large,
        }
    }
}

/// What a run does besides its samples: snapshots, dumps, checkpoints, and where it
/// starts.
#[derive(Clone, Copy, Debug, Default)]
pub struct Plan<'a> {
    /// Snapshot times, s (rounded to steps; times past T, or before the start, are
    /// ignored).
    pub snapshot_times: &'a [f64],
    /// Dump the particles every this many steps (at multiples of it, at the first step
    /// and at the last).
    pub dump_every: Option<u64>,
    /// The state to start from (None: the random placement or the 1D block).
    pub initial: Option<&'a Initial>,
    /// When checkpoints are due (default: never).
    pub checkpoints: Schedule,
}

/// A periodic sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// 2D: Phi(t) (Eq. 7).
    Phi { step: u64, t: f64, phi: f64 },
    /// 1D: the L span (x^L_{N_L} - x^L_1) mod W, its spacing span / (N_L - 1) (the
    /// integrand of Eq. 8), and x_ave^L so far (None before tau).
    Line {
        step: u64,
        t: f64,
        span: f64,
        spacing: f64,
        x_ave: Option<f64>,
    },
}

/// What happens in a run, in the order it happens. At each event step (a sample, a
/// snapshot, a dump frame, the end) the loop hands out that step's
/// observations ([`Sample`](Event::Sample), [`Snapshot`](Event::Snapshot),
/// [`Dump`](Event::Dump), in that order), then its [`Progress`](Event::Progress), then, if
/// the [`Schedule`] says one is due there, a [`Checkpoint`](Event::Checkpoint).
#[derive(Debug)]
pub enum Event {
    /// The initial state is made (a fresh run only; first): the counts and, for the 2D
    /// random placement, its report.
    Placed {
        counts: Counts,
        report: Option<PlacementReport>,
    },
    /// A periodic sample.
    Sample(Sample),
    /// The particles at one of the plan's snapshot times, s.
    Snapshot { t: f64, particles: Vec<Particle> },
    /// A dump frame (see [`Plan::dump_every`]).
    Dump {
        step: u64,
        t: f64,
        particles: Vec<Particle>,
    },
    /// The run has reached `step` of `end`, with this step's observations made.
    Progress { step: u64, end: u64 },
    /// A checkpoint is due: the loop's state after this step's observations, from which
    /// [`crate::simulate::events`] continues bit-exactly. The schedule's clock restarts
    /// when the front end asks for the next event (once it has saved this one).
    Checkpoint(Box<Saved>),
    /// A signal asked the run to stop ([`Schedule::stop`]): it follows the checkpoint saved
    /// for it, at `step`, and is the last event.
    Stopped { signal: i32, step: u64 },
    /// The run reached its end: the last event.
    Finished(Box<Outcome>),
}

/// When checkpoints are due. They are taken only at event steps, after that step's
/// observations, so they never move the chunks the loop steps in.
#[derive(Clone, Copy, Debug)]
pub struct Schedule {
    /// At most this much wall time between checkpoints (None: no clock).
    pub every: Option<Duration>,
    /// Also at the first event step at least this many steps after the previous checkpoint
    /// (or the start): deterministic, for tests.
    pub every_steps: Option<u64>,
    /// Polled at every event step: the signal that asked the run to stop, if one has
    /// (`crate::stop::requested`). The loop then hands out a checkpoint at once, and
    /// [`Event::Stopped`] after it.
    pub stop: fn() -> Option<i32>,
}

impl Default for Schedule {
    /// No checkpoints, no stop.
    fn default() -> Self {
        fn never() -> Option<i32> {
            None
        }
        Schedule {
            every: None,
            every_steps: None,
            stop: never,
        }
    }
}

/// Everything the run loop needs to continue from an event boundary bit-exactly: its state
/// after the observations of `step` (which a continued run does not repeat).
#[derive(Clone, Debug, PartialEq)]
pub struct Saved {
    pub step: u64,
    /// The kernel snapshot (`System::write_snapshot`).
    pub system: Vec<u8>,
    /// The 1D meter's saved state (`AgglutinationMeter::encode`); empty in 2D.
    pub meter: Vec<u8>,
    /// Where the neighbour list was built (`System::neighbour_reference`, D u64 per
    /// particle, little-endian), so that the continued run rebuilds it at the same steps
    /// and ends with the work counters of the run never stopped; empty: the list is built
    /// where the particles stand (checkpoints of format version 1).
    pub neighbours: Vec<u8>,
    /// Snapshot times already taken (an index into the sorted snapshot steps).
    pub next_snapshot: usize,
    /// The Phi_av accumulators and the last Phi.
    pub phi_sum: f64,
    pub phi_count: u64,
    pub phi_last: Option<f64>,
    /// The 2D placement, reported once in the summary.
    pub placement: Option<PlacementReport>,
    /// Work counters summed over the segments so far (a restore starts the kernel's at 0).
    pub neighbour_builds: u64,
    pub neighbour_fallbacks: u64,
    pub deepest_overlap_seen: f64,
    /// Wall time of the segments so far, s.
    pub wall_time_s: f64,
}

/// Where a run's wall time went, s: the kernel's phases (timed by the kernel's clock hook,
/// which changes no result) and the CLI's own. Of this process only: a run continued from
/// a checkpoint counts from the resume.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    /// Building the initial state (the 2D placement, the 1D block) or restoring the
    /// checkpoint's.
    pub placement_s: f64,
    /// The kernel's neighbour checks and list builds, contact forces, and integration.
    pub phases: PhaseTimes,
    /// Phi sampling (2D).
    pub phi_s: f64,
    /// The 1D meter and L-spacing samples.
    pub meter_s: f64,
    /// The front end's outputs: its handling of the samples, snapshots and dumps (the series
    /// CSV lines, snapshot CSVs and pictures, dump frames), and collecting the particles.
    pub output_s: f64,
    /// Checkpoints: the kernel snapshot and the front end's writing of the file.
    pub checkpoint_s: f64,
    /// This process's wall time of the run, all of the above included.
    pub wall_s: f64,
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub counts: Counts,
    pub placement: Option<PlacementReport>,
    pub steps: u64,
    pub state_hash: u64,
    /// 2D: Phi_av over (T - average_over, T], the samples it averages and the last Phi.
    pub phi_av: Option<f64>,
    pub phi_av_samples: u64,
    pub phi_final: Option<f64>,
    /// 1D: x_ave^L and the MSD over [tau, T] (sampled after every step), and how many
    /// steps they average.
    pub x_ave: Option<f64>,
    pub msd: Option<f64>,
    pub window_samples: u64,
    pub counters: Counters,
    pub wall_time_s: f64,
    pub timing: Timing,
}

impl Outcome {
    /// Steps per second of wall time (placement included); `Performance` has the
    /// particle-steps.
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.wall_time_s.max(1e-9)
    }
}
