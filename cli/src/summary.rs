//! `summary.json`: what a finished run reports (setup, counts, placement, results,
//! counters, performance and timing), and the results a sweep point keeps.

use serde::{Deserialize, Serialize};
use shaketray_kernel::{Counters, Counts, PlacementReport};

use crate::events::{Outcome, Timing};
use crate::setup::Setup;
use crate::snapshots::SnapshotEntry;

/// Where the initial state of a `--from-lammps` run came from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitialJson {
    pub file: String,
    /// "data file" or "dump frame K (the last)".
    pub source: String,
    pub step: u64,
    /// FNV-1a 64 of the file's bytes.
    pub fnv1a: String,
}

/// The numbers a run or a sweep point ends with (no timings: these must not depend on
/// the machine).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Results {
    pub steps: u64,
    /// 64-bit FNV-1a state hash of the final state (kernel `state_hash`).
    pub state_hash: String,
    /// 2D: Phi_av over (T - average_over, T] and the number of samples it averages.
    pub phi_av: Option<f64>,
    pub phi_av_samples: u64,
    pub phi_final: Option<f64>,
    /// 1D: x_ave^L (cm) and the MSD (cm^2) over [tau, T], sampled after every step.
    pub x_ave_l: Option<f64>,
    pub msd: Option<f64>,
    pub window_steps_sampled: u64,
    pub deepest_overlap_seen_cm: f64,
    pub neighbour_builds: u64,
}

impl Results {
    pub fn of(o: &Outcome) -> Results {
        Results {
            steps: o.steps,
            state_hash: format!("{:#018x}", o.state_hash),
            phi_av: o.phi_av,
            phi_av_samples: o.phi_av_samples,
            phi_final: o.phi_final,
            x_ave_l: o.x_ave,
            msd: o.msd,
            window_steps_sampled: o.window_samples,
            deepest_overlap_seen_cm: o.counters.deepest_overlap_seen,
            neighbour_builds: o.counters.neighbour_builds,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CountsJson {
    pub large: usize,
    pub small: usize,
}

impl From<Counts> for CountsJson {
    fn from(c: Counts) -> Self {
        CountsJson {
            large: c.large,
            small: c.small,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PlacementJson {
    pub fire_iterations: u32,
    pub max_overlap_cm: f64,
    pub max_overlap_fraction: f64,
}

impl From<&PlacementReport> for PlacementJson {
    fn from(r: &PlacementReport) -> Self {
        PlacementJson {
            fire_iterations: r.iterations,
            max_overlap_cm: r.max_overlap,
            max_overlap_fraction: r.max_overlap_fraction,
        }
    }
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Performance {
    pub wall_time_s: f64,
    pub steps_per_second: f64,
    pub particle_steps_per_second: f64,
    pub ns_per_particle_step: f64,
}

impl Performance {
    pub fn of(o: &Outcome) -> Performance {
        let ps = o.steps as f64 * o.counts.total() as f64;
        let t = o.wall_time_s.max(1e-9);
        Performance {
            wall_time_s: o.wall_time_s,
            steps_per_second: o.steps_per_second(),
            particle_steps_per_second: ps / t,
            ns_per_particle_step: if ps > 0.0 { t * 1e9 / ps } else { 0.0 },
        }
    }
}

/// `summary.json`'s `timing`: where the wall time went, s, as LAMMPS's end-of-run
/// breakdown. The kernel's phases (neighbour lists, forces, integration) and the CLI's
/// (placement, Phi or the 1D meter, outputs, checkpoints); `other_s` is the rest of
/// `wall_s` (the run loop, progress). Of this process only: a resumed run counts from the
/// resume.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TimingJson {
    pub placement_s: f64,
    pub neighbour_s: f64,
    pub force_s: f64,
    pub integration_s: f64,
    pub phi_s: f64,
    pub meter_s: f64,
    pub output_s: f64,
    pub checkpoint_s: f64,
    pub other_s: f64,
    pub wall_s: f64,
}

impl From<Timing> for TimingJson {
    fn from(t: Timing) -> Self {
        let p = t.phases;
        // p.total() holds the 1D meter's sampling inside the steps, shown in meter_s.
        let known = t.placement_s + p.total() + t.phi_s + t.meter_s + t.output_s + t.checkpoint_s;
        TimingJson {
            placement_s: t.placement_s,
            neighbour_s: p.neighbours,
            force_s: p.forces,
            integration_s: p.integration,
            phi_s: t.phi_s,
            meter_s: t.meter_s + p.sampling,
            output_s: t.output_s,
            checkpoint_s: t.checkpoint_s,
            other_s: (t.wall_s - known).max(0.0),
            wall_s: t.wall_s,
        }
    }
}

/// `summary.json` of a run.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    pub shaketray: String,
    pub setup: Setup,
    pub counts: CountsJson,
    pub placement: Option<PlacementJson>,
    pub results: Results,
    pub counters: CountersJson,
    pub performance: Performance,
    /// Where this process's wall time went (absent in summaries of older versions).
    #[serde(default)]
    pub timing: Option<TimingJson>,
    /// Data files, relative to the run folder.
    pub series: String,
    pub snapshots: Vec<SnapshotEntry>,
    /// `--from-lammps`: the file the run started from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_state: Option<InitialJson>,
    /// `--dump`: the trajectory files (`particles.pvd` lists the `.vtp` frames).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub dumps: Vec<String>,
    /// `--movie`: movie.gif, and movie.mp4 where ffmpeg made one.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub movie: Vec<String>,
}

#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CountersJson {
    pub contacts: u64,
    pub listed_pairs: u64,
    pub neighbour_builds: u64,
    pub neighbour_fallbacks: u64,
    pub deepest_overlap_cm: f64,
    pub deepest_overlap_seen_cm: f64,
}

impl From<Counters> for CountersJson {
    fn from(c: Counters) -> Self {
        CountersJson {
            contacts: c.contacts,
            listed_pairs: c.listed_pairs,
            neighbour_builds: c.neighbour_builds,
            neighbour_fallbacks: c.neighbour_fallbacks,
            deepest_overlap_cm: c.deepest_overlap,
            deepest_overlap_seen_cm: c.deepest_overlap_seen,
        }
    }
}

/// The summary's file name in a run folder: written last, so its presence means the run
/// finished.
pub const SUMMARY: &str = "summary.json";
