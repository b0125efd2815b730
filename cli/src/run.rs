//! `shaketray run` (one simulation) and `shaketray plot series` (its curves).
//!
//! A run saves a checkpoint (`checkpoint.bin`, format in [`crate::checkpoint`]) into its
//! folder every so often, at an event boundary of the run loop; `--resume` cuts the series
//! CSV back to what the checkpoint covers and continues, so that the folder ends as that of
//! a run never interrupted (but for the timings).

use std::fs;
use std::io::{BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;
use serde::{Deserialize, Serialize};
use serde_json::Value;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::{Counters, Counts, PlacementReport, Species};

use crate::checkpoint::{self, Checkpoint, SeriesMark};
use crate::dump::{DumpFormat, Dumps, Tray};
use crate::events::{Event, Initial, Outcome, Particle, Plan, Sample, Saved, Schedule, Timing};
use crate::files::{create_dir, read_csv, read_json, remove_if_present, write_atomic, write_json};
use crate::plot::{Curve, Figure, Format, Series, Snapshot};
use crate::progress::{Progress, Style};
use crate::setup::Setup;
use crate::simulate;
use crate::Failure;

/// Every model parameter of MODEL.md and the run protocol; unset flags take the paper's
/// value for the chosen dimension.
#[derive(Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Dimension: 2 (the W x W tray) or 1 (the line of the paper's Fig. 5)
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub dim: Option<u8>,
    /// Box side (2D) or line length (1D) W, cm [default: 40 in 2D, 20 in 1D]
    #[arg(long, allow_negative_numbers = true)]
    pub w: Option<f64>,
    /// Time step dt, s [default: 1e-4]
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Elastic constant k, dyn/cm [default: 1e4]
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// Tray amplitude A, cm [default: 10]
    #[arg(long, allow_negative_numbers = true)]
    pub amplitude: Option<f64>,
    /// Tray frequency nu, Hz [default: 2]
    #[arg(long, allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Mass of an L particle m_L, g [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub m_l: Option<f64>,
    /// Mass of an S particle m_S, g [default: 0.025]
    #[arg(long, allow_negative_numbers = true)]
    pub m_s: Option<f64>,
    /// Diameter D_L, cm [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub d_l: Option<f64>,
    /// Diameter D_S, cm [default: 0.5]
    #[arg(long, allow_negative_numbers = true)]
    pub d_s: Option<f64>,
    /// Tray friction mu_L, g/s [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub mu_l: Option<f64>,
    /// Tray friction mu_S, g/s [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub mu_s: Option<f64>,
    /// Restitution e_LL [default: 0.2]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ll: Option<f64>,
    /// Restitution e_LS = e_SL [default: 0.5]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ls: Option<f64>,
    /// Restitution e_SS [default: 0.9]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ss: Option<f64>,
    /// Area fraction of L, 2D [default: 0.30]
    #[arg(long, allow_negative_numbers = true)]
    pub rho_l: Option<f64>,
    /// Area fraction of S, 2D [default: 0.25]
    #[arg(long, allow_negative_numbers = true)]
    pub rho_s: Option<f64>,
    /// Number of L particles (overrides --rho-l) [1D default: 6]
    #[arg(long)]
    pub n_l: Option<usize>,
    /// Number of S particles (overrides --rho-s) [1D default: 10]
    #[arg(long)]
    pub n_s: Option<usize>,
    /// Seed of the random initial state (2D); in a sweep, the base of the derived seeds
    /// [default: 1]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run length T, s [default: 200]
    #[arg(long, allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Sampling interval of Phi (2D) or of the L span (1D), s [default: 0.05]
    #[arg(long, allow_negative_numbers = true)]
    pub sample_every: Option<f64>,
    /// Phi_av averages the samples of the last this many seconds [default: 20 periods]
    #[arg(long, allow_negative_numbers = true)]
    pub average_over: Option<f64>,
    /// Start tau of the 1D window [tau, T] of x_ave^L and the MSD, s [default: 100, or T/2
    /// when T < 100 s]
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Cells per side M of the Phi grid [default: 40]
    #[arg(long)]
    pub cells: Option<usize>,
}

impl ModelArgs {
    /// The setup these flags describe, on top of the paper's defaults for `dim`.
    pub fn setup(&self, default_dim: u8) -> Result<Setup, Failure> {
        let dim = self.dim.unwrap_or(default_dim);
        let mut s = Setup::paper(dim);
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut s.w, self.w);
        set(&mut s.dt, self.dt);
        set(&mut s.k, self.k);
        set(&mut s.amplitude, self.amplitude);
        set(&mut s.m_l, self.m_l);
        set(&mut s.m_s, self.m_s);
        set(&mut s.d_l, self.d_l);
        set(&mut s.d_s, self.d_s);
        set(&mut s.mu_l, self.mu_l);
        set(&mut s.mu_s, self.mu_s);
        set(&mut s.e_ll, self.e_ll);
        set(&mut s.e_ls, self.e_ls);
        set(&mut s.e_ss, self.e_ss);
        set(&mut s.t_end, self.t_end);
        set(&mut s.sample_every, self.sample_every);
        if let Some(f) = self.frequency {
            s.frequency = f;
            if f > 0.0 {
                s.average_over = 20.0 / f;
            }
        }
        set(&mut s.average_over, self.average_over);
        if s.tau > s.t_end {
            s.tau = s.t_end / 2.0;
        }
        set(&mut s.tau, self.tau);
        if let Some(c) = self.cells {
            s.cells = c;
        }
        if let Some(seed) = self.seed {
            s.seed = seed;
        }
        if dim == 1 && (self.rho_l.is_some() || self.rho_s.is_some()) {
            return Err(Failure::Usage(
                "area fractions are 2D; a 1D run takes --n-l and --n-s".into(),
            ));
        }
        if let Some(r) = self.rho_l {
            s.rho_l = Some(r);
        }
        if let Some(r) = self.rho_s {
            s.rho_s = Some(r);
        }
        if let Some(n) = self.n_l {
            s.n_l = Some(n);
            s.rho_l = None;
        }
        if let Some(n) = self.n_s {
            s.n_s = Some(n);
            s.rho_s = None;
        }
        Ok(s)
    }
}

#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// Output folder
    #[arg(long, short, default_value = "shaketray-run")]
    pub out: PathBuf,
    /// Snapshot times, s, comma-separated [default: 0,30,60,70 (the paper's Fig. 4) and T;
    /// 1D: 0, tau and T]
    #[arg(long, value_delimiter = ',')]
    pub snapshots: Option<Vec<f64>>,
    /// Snapshot image formats
    #[arg(long, value_delimiter = ',', default_value = "png")]
    pub format: Vec<Format>,
    /// No progress output
    #[arg(long, short)]
    pub quiet: bool,
    /// Continue the run in --out from its checkpoint (the other arguments must be the
    /// same); with no checkpoint there, start from t = 0; a finished run is left as it is
    #[arg(long)]
    pub resume: bool,
    /// Save a checkpoint into --out every this many seconds of wall-clock time, at the next
    /// sample or snapshot (0: none but those of --checkpoint-every-steps); SIGTERM or
    /// Ctrl-C always saves one there and stops (exit 143 or 130)
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub checkpoint_every: f64,
    /// Also save a checkpoint at the first sample or snapshot
    /// at least N steps after the previous one (deterministic; for tests)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every_steps: Option<u64>,
    /// Write the particles during the run, every --dump-every: lammps (dump.lammpstrj,
    /// LAMMPS dump custom), xyz (particles.xyz, extended XYZ), vtk (vtk/frame_*.vtp and
    /// particles.pvd for ParaView); several, comma-separated or repeated
    #[arg(long, value_delimiter = ',', value_name = "FORMAT")]
    pub dump: Vec<DumpFormat>,
    /// Simulated seconds between dump frames (also at the first and the last step)
    /// [default: 1]
    #[arg(long, value_name = "SECONDS")]
    pub dump_every: Option<f64>,
    /// Write movie.gif (and movie.mp4 if ffmpeg is on the PATH) of the tray, one frame per
    /// dump (it dumps lammps for them if --dump does not)
    #[arg(long)]
    pub movie: bool,
    /// Start from this LAMMPS data file, or the last frame of this LAMMPS dump, instead of
    /// the random placement (2D) or the block (1D): W, the particles and the step come from
    /// it; types 1 = L, 2 = S
    #[arg(long, value_name = "FILE")]
    pub from_lammps: Option<PathBuf>,
    /// Print summary.json on stdout, and the summary lines on stderr
    #[arg(long)]
    pub json: bool,
}

/// What a run writes or starts from beyond the series and the snapshots.
#[derive(Clone, Debug, Default)]
pub struct Extras {
    /// Dump formats (empty: none) and the steps between frames.
    pub dumps: Vec<DumpFormat>,
    pub dump_every_steps: u64,
    pub movie: bool,
    /// The state to start from, and where it came from.
    pub initial: Option<(InitialJson, Initial)>,
}

impl Extras {
    /// The run's flags, in a setup whose W and counts come from --from-lammps if given.
    pub fn of(a: &RunArgs, setup: &mut Setup) -> Result<Extras, Failure> {
        let initial = match &a.from_lammps {
            Some(file) => Some(from_lammps(&a.model, setup, file)?),
            None => None,
        };
        let mut dumps = a.dump.clone();
        if a.movie && !dumps.contains(&DumpFormat::Lammps) {
            dumps.push(DumpFormat::Lammps);
        }
        dumps.sort_unstable();
        dumps.dedup();
        if a.dump_every.is_some() && dumps.is_empty() {
            return Err(Failure::Usage(
                "--dump-every needs --dump FORMAT or --movie".into(),
            ));
        }
        let every = a.dump_every.unwrap_or(1.0);
        if !(every.is_finite() && every > 0.0) {
            return Err(Failure::Usage(format!(
                "--dump-every = {every} must be a positive number of seconds"
            )));
        }
        Ok(Extras {
            dumps,
            dump_every_steps: ((every / setup.dt).round() as u64).max(1),
            movie: a.movie,
            initial,
        })
    }

    fn first_step(&self) -> u64 {
        self.initial.as_ref().map_or(0, |i| i.1.step)
    }

    /// What a resume must find the same (none of it for a plain run).
    fn arguments(&self, args: &mut Value) {
        let Some(map) = args.as_object_mut() else {
            return;
        };
        if !self.dumps.is_empty() {
            let names: Vec<&str> = self.dumps.iter().map(|d| d.name()).collect();
            map.insert("dump".into(), Value::from(names.join(",")));
            map.insert(
                "dump_every_steps".into(),
                Value::from(self.dump_every_steps),
            );
        }
        if self.movie {
            map.insert("movie".into(), Value::from(true));
        }
        if let Some((j, _)) = &self.initial {
            map.insert(
                "from_lammps".into(),
                Value::from(format!("{} (FNV-1a {})", j.file, j.fnv1a)),
            );
        }
    }

    /// Dump frames at steps up to `step` (first, multiples of the interval; `step` is
    /// before the end).
    fn frames_up_to(&self, step: u64) -> usize {
        let (first, k) = (self.first_step(), self.dump_every_steps);
        if self.dumps.is_empty() || step < first {
            return 0;
        }
        let multiples = |n: u64| n / k + 1; // of k in [0, n]
        let count = multiples(step) - if first > 0 { multiples(first - 1) } else { 0 };
        (count + u64::from(!first.is_multiple_of(k))) as usize
    }
}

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

/// Read `file` for a run of `setup`: W (unless --w says otherwise) and the counts are
/// set from it.
fn from_lammps(
    m: &ModelArgs,
    setup: &mut Setup,
    file: &Path,
) -> Result<(InitialJson, Initial), Failure> {
    for (flag, given) in [
        ("--n-l", m.n_l.is_some()),
        ("--n-s", m.n_s.is_some()),
        ("--rho-l", m.rho_l.is_some()),
        ("--rho-s", m.rho_s.is_some()),
    ] {
        if given {
            return Err(Failure::Usage(format!(
                "--from-lammps takes the particles from {}; drop {flag}",
                file.display()
            )));
        }
    }
    let state = crate::lammps::read(file)?;
    let (w, particles) = crate::lammps::particles(
        file,
        &state,
        setup.dimension,
        [setup.d_l, setup.d_s],
        [setup.m_l, setup.m_s],
    )?;
    if m.w.is_some_and(|given| given != w) {
        return Err(Failure::Usage(format!(
            "{} has a box of side {w} cm, not --w {}; drop --w to take the file's",
            file.display(),
            setup.w
        )));
    }
    setup.w = w;
    let initial = Initial {
        species: particles.iter().map(|p| p.species).collect(),
        pos: particles.iter().map(|p| p.pos).collect(),
        vel: particles.iter().map(|p| p.vel).collect(),
        step: state.step,
    };
    let counts = initial.counts();
    setup.n_l = Some(counts.large);
    setup.n_s = Some(counts.small);
    setup.rho_l = None;
    setup.rho_s = None;
    let bytes = fs::read(file).map_err(|e| Failure::Io(format!("{}: {e}", file.display())))?;
    let mut hash = Fnv1a::new();
    hash.bytes(&bytes);
    Ok((
        InitialJson {
            file: file.display().to_string(),
            source: state.what.clone(),
            step: state.step,
            fnv1a: format!("{:#018x}", hash.finish()),
        },
        initial,
    ))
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

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SnapshotEntry {
    pub t: f64,
    pub csv: String,
    pub images: Vec<String>,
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

/// The series CSV being written, with its length and running FNV-1a hash (what a
/// checkpoint records of it).
struct SeriesFile {
    file: BufWriter<fs::File>,
    bytes: u64,
    hash: Fnv1a,
}

impl SeriesFile {
    fn line(&mut self, line: &str) -> Result<(), Failure> {
        let mut b = line.as_bytes().to_vec();
        b.push(b'\n');
        self.file
            .write_all(&b)
            .map_err(|e| Failure::Io(format!("series CSV: {e}")))?;
        self.bytes += b.len() as u64;
        self.hash.bytes(&b);
        Ok(())
    }

    /// Everything written so far on the disk.
    fn sync(&mut self) -> Result<(), Failure> {
        let io = |e: std::io::Error| Failure::Io(format!("series CSV: {e}"));
        self.file.flush().map_err(io)?;
        self.file.get_ref().sync_data().map_err(io)
    }
}

/// The part of the series CSV a checkpoint covers, checked: its length, and the hasher
/// that has read it (to go on hashing what follows).
struct SeriesPrefix {
    bytes: u64,
    hash: Fnv1a,
}

/// When a run saves checkpoints, and how it starts.
#[derive(Clone, Debug)]
pub struct Checkpointing {
    /// At most this much wall time between checkpoints (None: no clock).
    pub every: Option<Duration>,
    /// Also at the first event boundary this many steps after the previous checkpoint.
    pub every_steps: Option<u64>,
    pub start: Start,
}

/// How a run treats what its folder already holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Start {
    /// From t = 0; refused while the folder holds the checkpoint of an unfinished run.
    Fresh,
    /// From the folder's checkpoint (same arguments); from t = 0 if there is none; a
    /// finished run with the same setup is left as it is.
    Resume,
    /// From t = 0, removing any checkpoint (for callers that rerun unconditionally).
    Overwrite,
}

impl Default for Checkpointing {
    fn default() -> Self {
        Checkpointing {
            every: Some(Duration::from_secs(60)),
            every_steps: None,
            start: Start::Overwrite,
        }
    }
}

/// Writes a run's folder from its events: the series CSV as it goes, the snapshots and the
/// dump frames as they come, the checkpoints handed out; and shows progress.
struct RunWriter<'a> {
    setup: &'a Setup,
    dir: &'a Path,
    formats: &'a [Format],
    series: SeriesFile,
    snapshots: Vec<SnapshotEntry>,
    dumps: Option<Dumps>,
    progress: Progress,
    note: String,
    style: Style,
    arguments: Value,
    /// The step this process started from.
    first_step: u64,
}

/// The dump files of a run (None without `--dump`), continued at `from`'s step: the frames
/// it covers are checked, those after it cut off.
fn open_dumps(
    dir: &Path,
    setup: &Setup,
    extras: &Extras,
    from: Option<&Saved>,
) -> Result<Option<Dumps>, Failure> {
    if extras.dumps.is_empty() {
        return Ok(None);
    }
    let tray = Tray {
        dimension: setup.dimension,
        w: setup.w,
        d_l: setup.d_l,
        d_s: setup.d_s,
    };
    let at = from.map(|s| (s.step, extras.frames_up_to(s.step)));
    Dumps::open(dir, tray, &extras.dumps, setup.dt, at).map(Some)
}

/// The series CSV: a new one with its header, or, continuing a checkpoint, the file cut
/// back to what the checkpoint covers (rows written after it are written again).
fn open_series(
    path: &Path,
    header: &str,
    prefix: Option<SeriesPrefix>,
) -> Result<SeriesFile, Failure> {
    let io = |e: std::io::Error| Failure::Io(format!("{}: {e}", path.display()));
    match prefix {
        Some(prefix) => {
            let mut f = fs::OpenOptions::new().write(true).open(path).map_err(io)?;
            f.set_len(prefix.bytes).map_err(io)?;
            f.seek(SeekFrom::End(0)).map_err(io)?;
            Ok(SeriesFile {
                file: BufWriter::new(f),
                bytes: prefix.bytes,
                hash: prefix.hash,
            })
        }
        None => {
            let f = fs::File::create(path).map_err(io)?;
            let mut s = SeriesFile {
                file: BufWriter::new(f),
                bytes: 0,
                hash: Fnv1a::new(),
            };
            s.line(header)?;
            Ok(s)
        }
    }
}

impl RunWriter<'_> {
    fn placed(&self, counts: Counts, report: Option<&PlacementReport>) {
        if self.style != Style::Quiet {
            match report {
                Some(r) => eprintln!(
                    "{} L + {} S particles placed ({} FIRE iterations, largest overlap {:.2e} cm)",
                    counts.large, counts.small, r.iterations, r.max_overlap
                ),
                None => eprintln!(
                    "{} L + {} S particles in the 1D block state",
                    counts.large, counts.small
                ),
            }
        }
    }

    fn sample(&mut self, s: &Sample) -> Result<(), Failure> {
        let line = match *s {
            Sample::Phi { t, phi, .. } => {
                self.note = format!("Phi = {phi:+.3}");
                format!("{t:.4},{phi:.6}")
            }
            Sample::Line {
                t,
                span,
                spacing,
                x_ave,
                ..
            } => {
                self.note = format!("L spacing = {spacing:.3} cm");
                let x = x_ave.map(|v| format!("{v:.6}")).unwrap_or_default();
                format!("{t:.4},{span:.6},{spacing:.6},{x}")
            }
        };
        self.series.line(&line)
    }

    fn dump(&mut self, step: u64, t: f64, particles: &[Particle]) -> Result<(), Failure> {
        match &mut self.dumps {
            Some(d) => d.frame(step, t, particles),
            None => Ok(()),
        }
    }

    fn snapshot(&mut self, t: f64, particles: &[Particle]) -> Result<(), Failure> {
        let name = format!("t{t:06.1}");
        let csv = snapshot_csv(particles);
        let rel = format!("snapshots/{name}.csv");
        write_atomic(&self.dir.join(&rel), csv.as_bytes())?;
        let fig = Figure::Snapshot(snapshot_of(
            self.setup,
            particles,
            format!("t = {} s", fmt_t(t)),
        ));
        let images = fig.save(&self.dir.join("snapshots").join(&name), self.formats)?;
        self.snapshots.push(SnapshotEntry {
            t,
            csv: rel,
            images: images
                .iter()
                .map(|p| format!("snapshots/{}", p.file_name().unwrap().to_string_lossy()))
                .collect(),
        });
        Ok(())
    }

    fn progress(&mut self, step: u64, end: u64) {
        let note = format!("t = {:.1} s  {}", step as f64 * self.setup.dt, self.note);
        // Counted from where this process started, so that the time left is right.
        let first = self.first_step.min(step);
        self.progress.update(step - first, end - first, &note);
    }

    /// Save the checkpoint handed out: the series and dumps reach the disk first, so that
    /// the checkpoint never covers more than they hold.
    fn checkpoint(&mut self, saved: Saved) -> Result<(), Failure> {
        if let Some(d) = &mut self.dumps {
            d.sync()?;
        }
        self.series.sync()?;
        let c = Checkpoint {
            shaketray: env!("CARGO_PKG_VERSION").into(),
            arguments: self.arguments.clone(),
            saved,
            series: SeriesMark {
                bytes: self.series.bytes,
                fnv1a: self.series.hash.finish(),
            },
            snapshots: self.snapshots.clone(),
        };
        checkpoint::write(self.dir, &c, self.setup.dt)
    }

    /// The run stopped on `signal` after saving its checkpoint of `step`.
    fn stopped(&mut self, signal: i32, step: u64) -> Failure {
        self.progress.break_line();
        Failure::Stopped {
            signal,
            message: format!(
                "{} at t = {} s (step {step}); checkpoint saved in {}: continue with the \
                 same command and --resume",
                crate::stop::name(signal),
                fmt_t(step as f64 * self.setup.dt),
                checkpoint::path(self.dir).display()
            ),
        }
    }
}

fn fmt_t(t: f64) -> String {
    crate::plot::fmt_num((t * 1000.0).round() / 1000.0)
}

/// A snapshot figure of these particles under `setup`.
pub fn snapshot_of(setup: &Setup, particles: &[Particle], title: String) -> Snapshot {
    Snapshot {
        particles: particles.to_vec(),
        dimension: setup.dimension,
        w: setup.w,
        d_l: setup.d_l,
        d_s: setup.d_s,
        title,
    }
}

/// species (0 = L, 1 = S), x, y, diameter in cm, v_x, v_y in cm/s.
pub fn snapshot_csv(particles: &[Particle]) -> String {
    let mut s = String::from("species,x_cm,y_cm,diameter_cm,vx_cm_s,vy_cm_s\n");
    for p in particles {
        s.push_str(&format!(
            "{},{:.6},{:.6},{},{:.6},{:.6}\n",
            p.species.index(),
            p.pos[0],
            p.pos[1],
            p.diameter,
            p.vel[0],
            p.vel[1]
        ));
    }
    s
}

pub fn read_snapshot_csv(path: &Path) -> Result<Vec<Particle>, Failure> {
    let (_, rows) = read_csv(path)?;
    rows.iter()
        .map(|r| {
            let species = match r.first().copied() {
                Some(0.0) => Species::Large,
                Some(1.0) => Species::Small,
                _ => return Err(Failure::Io(format!("{}: bad species", path.display()))),
            };
            let col = |k: usize| r.get(k).copied().filter(|v| v.is_finite());
            Ok(Particle {
                species,
                diameter: col(3).unwrap_or(f64::NAN),
                pos: [col(1).unwrap_or(0.0), col(2).unwrap_or(0.0)],
                vel: [col(4).unwrap_or(0.0), col(5).unwrap_or(0.0)],
            })
        })
        .collect()
}

/// The paper's Fig. 4 times and T (2D), or 0, tau and T (1D); for a run that starts at
/// step n > 0 (`--from-lammps`), its start and those after it.
fn default_snapshots(s: &Setup, first_step: u64) -> Vec<f64> {
    let start = first_step as f64 * s.dt;
    let mut v = if s.dimension == 1 {
        vec![0.0, s.tau, s.t_end]
    } else {
        let mut v: Vec<f64> = [0.0, 30.0, 60.0, 70.0]
            .into_iter()
            .filter(|t| *t <= s.t_end)
            .collect();
        v.push(s.t_end);
        v
    };
    if first_step > 0 {
        v.retain(|t| *t > start);
        v.insert(0, start);
    }
    v
}

pub fn command(a: &RunArgs) -> Result<(), Failure> {
    let mut setup = a.model.setup(2)?;
    let extras = Extras::of(a, &mut setup)?;
    if !(a.checkpoint_every.is_finite() && a.checkpoint_every >= 0.0) {
        return Err(Failure::Usage(format!(
            "--checkpoint-every = {} must be a number of seconds >= 0",
            a.checkpoint_every
        )));
    }
    let checkpoints = Checkpointing {
        every: (a.checkpoint_every > 0.0).then(|| Duration::from_secs_f64(a.checkpoint_every)),
        every_steps: a.checkpoint_every_steps,
        start: if a.resume {
            Start::Resume
        } else {
            Start::Fresh
        },
    };
    crate::stop::install()?;
    let summary = execute_full(
        &setup,
        a.snapshots.clone(),
        &a.out,
        &a.format,
        a.quiet,
        &checkpoints,
        &extras,
    )?;
    // With --json, stdout is the summary alone.
    let say = |line: String| {
        if a.json {
            eprintln!("{line}");
        } else {
            println!("{line}");
        }
    };
    let r = &summary.results;
    if setup.dimension == 2 {
        say(format!(
            "Phi_av = {:.4} over the last {} s ({} samples), final Phi = {:.4}, state hash {}",
            r.phi_av.unwrap_or(f64::NAN),
            setup.average_over.min(setup.t_end),
            r.phi_av_samples,
            r.phi_final.unwrap_or(f64::NAN),
            r.state_hash
        ));
    } else {
        say(format!(
            "x_ave^L = {} cm, MSD = {} cm^2 over [{}, {}] s, state hash {}",
            r.x_ave_l.map_or("n/a".into(), |v| format!("{v:.4}")),
            r.msd.map_or("n/a".into(), |v| format!("{v:.4}")),
            setup.tau,
            setup.t_end,
            r.state_hash
        ));
    }
    say(format!(
        "{} steps in {:.1} s ({:.0} steps/s); results in {}",
        r.steps,
        summary.performance.wall_time_s,
        summary.performance.steps_per_second,
        a.out.display()
    ));
    if a.json {
        print!(
            "{}",
            String::from_utf8_lossy(&crate::files::json_bytes(&summary))
        );
    }
    Ok(())
}

const SUMMARY: &str = "summary.json";

/// Run `setup` into `dir`: the series CSV, snapshots and `summary.json` (written last, so
/// its presence means the run finished), with the given checkpoints and start (see
/// [`Start`]). Nothing in `dir` is changed before a checkpoint to continue from, and the
/// series CSV it covers, are checked.
pub fn execute_with(
    setup: &Setup,
    snapshots: Option<Vec<f64>>,
    dir: &Path,
    formats: &[Format],
    quiet: bool,
    checkpoints: &Checkpointing,
) -> Result<RunSummary, Failure> {
    execute_full(
        setup,
        snapshots,
        dir,
        formats,
        quiet,
        checkpoints,
        &Extras::default(),
    )
}

/// [`execute_with`] with dumps, a movie or an initial state.
pub fn execute_full(
    setup: &Setup,
    snapshots: Option<Vec<f64>>,
    dir: &Path,
    formats: &[Format],
    quiet: bool,
    checkpoints: &Checkpointing,
    extras: &Extras,
) -> Result<RunSummary, Failure> {
    setup.check()?;
    let params = setup.params()?;
    setup.counts(&params)?;
    let first_step = extras.first_step();
    if first_step >= setup.end_step() && extras.initial.is_some() {
        return Err(Failure::Usage(format!(
            "the initial state is at t = {} s (step {first_step}), not before --t-end {} s",
            fmt_t(first_step as f64 * setup.dt),
            setup.t_end
        )));
    }
    let series_name = if setup.dimension == 2 {
        "phi.csv"
    } else {
        "line.csv"
    };
    let series_path = dir.join(series_name);
    let times = snapshots.unwrap_or_else(|| default_snapshots(setup, first_step));
    let format_names: Vec<String> = formats
        .iter()
        .map(|f| format!("{f:?}").to_lowercase())
        .collect();
    let mut arguments = checkpoint::arguments(setup, &times, &format_names);
    extras.arguments(&mut arguments);
    let ckpt_path = checkpoint::path(dir);

    let mut from: Option<Checkpoint> = None;
    let mut prefix = None;
    match checkpoints.start {
        Start::Resume => {
            if let Some(summary) = finished(dir, setup)? {
                eprintln!(
                    "{} holds this run, finished (summary.json); nothing to do",
                    dir.display()
                );
                checkpoint::remove(dir)?;
                return Ok(summary);
            }
            match checkpoint::read(dir).map_err(|e| {
                Failure::Io(format!(
                    "cannot resume: {e}; nothing was changed (delete the checkpoint to start \
                     the run over)"
                ))
            })? {
                None => eprintln!("no checkpoint in {}: starting from t = 0", dir.display()),
                Some(c) => {
                    check_arguments(&c, &arguments, &ckpt_path)?;
                    prefix = Some(series_prefix(&series_path, &c.series)?);
                    check_snapshot_files(dir, &c.snapshots)?;
                    eprintln!(
                        "resuming from the checkpoint at t = {} s (step {} of {})",
                        fmt_t(c.saved.step as f64 * setup.dt),
                        c.saved.step,
                        setup.end_step()
                    );
                    from = Some(c);
                }
            }
        }
        Start::Fresh => {
            if ckpt_path.exists() {
                let at = match checkpoint::read(dir) {
                    Ok(Some(c)) => format!(
                        " (saved at t = {} s of {} s)",
                        fmt_t(c.saved.step as f64 * setup.dt),
                        fmt_t(setup.t_end)
                    ),
                    _ => String::new(),
                };
                return Err(Failure::Usage(format!(
                    "{} holds the checkpoint of an unfinished run{at}; continue it with \
                     --resume, or delete {} to start over",
                    dir.display(),
                    ckpt_path.display()
                )));
            }
        }
        Start::Overwrite => {}
    }

    create_dir(dir)?;
    if from.is_none() {
        // A new run: what an earlier one left must not pass for this one's.
        checkpoint::remove(dir)?;
        remove_if_present(&dir.join(SUMMARY))?;
    } else {
        checkpoint::remove_stale_temporaries(dir);
    }
    let plan = Plan {
        snapshot_times: &times,
        dump_every: (!extras.dumps.is_empty()).then_some(extras.dump_every_steps),
        initial: extras.initial.as_ref().map(|i| &i.1),
        checkpoints: Schedule {
            every: checkpoints.every,
            every_steps: checkpoints.every_steps,
            stop: crate::stop::requested,
        },
    };
    let saved = from.as_ref().map(|c| &c.saved);
    // The system is built and a checkpoint checked against the run before any file changes.
    let events = simulate::events(setup, &plan, saved)?;
    let dumps = open_dumps(dir, setup, extras, saved)?;
    let header = if setup.dimension == 2 {
        "t_s,phi"
    } else {
        "t_s,l_span_cm,l_spacing_cm,x_ave_l_so_far_cm"
    };
    let series = open_series(&series_path, header, prefix)?;
    let style = Style::detect(quiet);
    let mut w = RunWriter {
        setup,
        dir,
        formats,
        series,
        snapshots: from
            .as_ref()
            .map(|c| c.snapshots.clone())
            .unwrap_or_default(),
        dumps,
        progress: Progress::new(style, format!("run to T = {} s", setup.t_end)),
        note: String::new(),
        style,
        arguments,
        first_step: saved.map_or(first_step, |s| s.step),
    };
    let mut outcome = None;
    for event in events {
        match event? {
            Event::Placed { counts, report } => w.placed(counts, report.as_ref()),
            Event::Sample(sample) => w.sample(&sample)?,
            Event::Snapshot { t, particles } => w.snapshot(t, &particles)?,
            Event::Dump { step, t, particles } => w.dump(step, t, &particles)?,
            Event::Progress { step, end } => w.progress(step, end),
            Event::Checkpoint(saved) => w.checkpoint(*saved)?,
            Event::Stopped { signal, step } => return Err(w.stopped(signal, step)),
            Event::Finished(o) => outcome = Some(*o),
        }
    }
    let outcome = outcome.ok_or_else(|| Failure::Io("the run loop ended early".into()))?;
    w.series.sync()?;
    let dumps = w.dumps.as_ref().map(Dumps::files).unwrap_or_default();
    drop(w.dumps.take());
    let movie = if extras.movie {
        crate::movie::from_dump(dir, setup)?
    } else {
        Vec::new()
    };
    let summary = RunSummary {
        shaketray: env!("CARGO_PKG_VERSION").into(),
        setup: setup.clone(),
        counts: outcome.counts.into(),
        placement: outcome.placement.as_ref().map(PlacementJson::from),
        results: Results::of(&outcome),
        counters: outcome.counters.into(),
        performance: Performance::of(&outcome),
        timing: Some(outcome.timing.into()),
        series: series_name.into(),
        snapshots: w.snapshots,
        initial_state: extras.initial.as_ref().map(|i| i.0.clone()),
        dumps,
        movie,
    };
    write_json(&dir.join(SUMMARY), &summary)?;
    checkpoint::remove(dir)?;
    Ok(summary)
}

/// The summary of a finished run of `setup` in `dir`; refused if it is another run's.
fn finished(dir: &Path, setup: &Setup) -> Result<Option<RunSummary>, Failure> {
    let path = dir.join(SUMMARY);
    if !path.exists() {
        return Ok(None);
    }
    let summary: RunSummary = read_json(&path)?;
    let args = |s: &Setup| checkpoint::arguments(s, &[], &[]);
    let diff = checkpoint::differences(&args(&summary.setup), &args(setup));
    if !diff.is_empty() {
        return Err(Failure::Usage(format!(
            "cannot resume: {} holds a finished run with other arguments: {}; use another \
             --out, or run without --resume to replace it",
            dir.display(),
            diff.join(", ")
        )));
    }
    Ok(Some(summary))
}

/// Refuse a checkpoint written by another version or with other arguments.
fn check_arguments(c: &Checkpoint, now: &Value, path: &Path) -> Result<(), Failure> {
    let version = env!("CARGO_PKG_VERSION");
    if c.shaketray != version {
        return Err(Failure::Usage(format!(
            "cannot resume: {} was written by shaketray {}, this is {version}; its run would \
             not continue bit-exactly (delete it to start over)",
            path.display(),
            c.shaketray
        )));
    }
    let mut diff = checkpoint::differences(&c.arguments, now);
    for key in ["dump", "dump_every_steps", "movie", "from_lammps"] {
        let (was, is) = (c.arguments.get(key), now.get(key));
        if was != is {
            let show = |v: Option<&Value>| {
                v.map_or("unset".to_string(), |v| {
                    v.to_string().trim_matches('"').to_string()
                })
            };
            diff.push(format!(
                "--{} {} (now {})",
                key.replace('_', "-"),
                show(was),
                show(is)
            ));
        }
    }
    if !diff.is_empty() || c.arguments != *now {
        return Err(Failure::Usage(format!(
            "cannot resume: {} was written by a run with other arguments: {}; resume with \
             the same ones, or use another --out for a new run",
            path.display(),
            if diff.is_empty() {
                "(the setups differ)".into()
            } else {
                diff.join(", ")
            }
        )));
    }
    Ok(())
}

/// Check that the snapshot files a checkpoint lists are still there.
fn check_snapshot_files(dir: &Path, snapshots: &[SnapshotEntry]) -> Result<(), Failure> {
    for e in snapshots {
        for f in std::iter::once(&e.csv).chain(&e.images) {
            if !dir.join(f).is_file() {
                return Err(Failure::Io(format!(
                    "cannot resume: {}, written before the checkpoint, is missing; nothing was \
                     changed (delete the checkpoint to start the run over)",
                    dir.join(f).display()
                )));
            }
        }
    }
    Ok(())
}

/// Check that the series CSV still starts with what the checkpoint recorded of it.
fn series_prefix(path: &Path, mark: &SeriesMark) -> Result<SeriesPrefix, Failure> {
    let bad = |why: String| {
        Failure::Io(format!(
            "cannot resume: {} {why}; nothing was changed (delete the checkpoint to start \
             the run over)",
            path.display()
        ))
    };
    let mut head = Vec::new();
    fs::File::open(path)
        .and_then(|f| f.take(mark.bytes).read_to_end(&mut head))
        .map_err(|e| bad(format!("cannot be read ({e})")))?;
    if (head.len() as u64) < mark.bytes {
        return Err(bad(format!(
            "holds {} bytes, fewer than the {} the checkpoint covers",
            head.len(),
            mark.bytes
        )));
    }
    let mut hash = Fnv1a::new();
    hash.bytes(&head);
    if hash.finish() != mark.fnv1a {
        return Err(bad(
            "no longer starts with the rows the checkpoint covers".into()
        ));
    }
    Ok(SeriesPrefix {
        bytes: mark.bytes,
        hash,
    })
}

#[derive(Args, Debug, Clone)]
pub struct SeriesArgs {
    /// Run folders (each with summary.json and phi.csv or line.csv)
    #[arg(required = true)]
    pub runs: Vec<PathBuf>,
    /// Snapshot panels of the first run at these times, s (comma-separated; those the
    /// run saved) [default: every saved snapshot before T, up to 5]
    #[arg(long, value_delimiter = ',')]
    pub snapshots: Option<Vec<f64>>,
    /// No snapshot panels
    #[arg(long)]
    pub no_snapshots: bool,
    /// Output file without extension [default: <first run>/series]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
}

pub fn series_command(a: &SeriesArgs) -> Result<(), Failure> {
    let fig = series_figure(a)?;
    let base = a.out.clone().unwrap_or_else(|| a.runs[0].join("series"));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

pub fn series_figure(a: &SeriesArgs) -> Result<Figure, Failure> {
    let mut curves = Vec::new();
    let mut first: Option<RunSummary> = None;
    for dir in &a.runs {
        let summary: RunSummary = read_json(&dir.join("summary.json"))?;
        let (_, rows) = read_csv(&dir.join(&summary.series))?;
        let col = if summary.setup.dimension == 2 { 1 } else { 2 };
        let s = &summary.setup;
        let label = if s.dimension == 2 {
            format!(
                "{}: {} L + {} S, seed {}",
                dir.file_name()
                    .map(|n| n.to_string_lossy().to_string())
                    .unwrap_or_default(),
                summary.counts.large,
                summary.counts.small,
                s.seed
            )
        } else {
            format!(
                "N_L = {}, N_S = {}",
                summary.counts.large, summary.counts.small
            )
        };
        curves.push(Curve {
            label,
            points: rows
                .iter()
                .filter(|r| r.len() > col && r[col].is_finite())
                .map(|r| (r[0], r[col]))
                .collect(),
        });
        if first.is_none() {
            first = Some(summary);
        }
    }
    let first = first.expect("at least one run");
    let two_d = first.setup.dimension == 2;
    let mut snaps = Vec::new();
    if !a.no_snapshots {
        let wanted: Vec<&SnapshotEntry> = match &a.snapshots {
            Some(ts) => ts
                .iter()
                .map(|t| {
                    first
                        .snapshots
                        .iter()
                        .find(|e| (e.t - t).abs() < 1e-6)
                        .ok_or_else(|| {
                            Failure::Usage(format!(
                                "{} has no snapshot at t = {t} s (it has {:?})",
                                a.runs[0].display(),
                                first.snapshots.iter().map(|e| e.t).collect::<Vec<_>>()
                            ))
                        })
                })
                .collect::<Result<_, _>>()?,
            None => first
                .snapshots
                .iter()
                .filter(|e| e.t < first.setup.t_end || first.snapshots.len() <= 5)
                .take(5)
                .collect(),
        };
        for e in wanted {
            let particles = read_snapshot_csv(&a.runs[0].join(&e.csv))?;
            snaps.push((
                e.t,
                snapshot_of(&first.setup, &particles, format!("t = {} s", fmt_t(e.t))),
            ));
        }
    }
    let s = &first.setup;
    let title = if two_d {
        match (s.rho_l, s.rho_s) {
            (Some(l), Some(r)) => format!("Φ(t) at (ρ_L, ρ_S) = ({l:.2}, {r:.2}), W = {} cm", s.w),
            _ => format!(
                "Φ(t), {} L + {} S, W = {} cm",
                first.counts.large, first.counts.small, s.w
            ),
        }
    } else {
        format!("1D: L spacing, W = {} cm", s.w)
    };
    Ok(Figure::Series(Series {
        title,
        y_label: if two_d {
            "Φ(t)".into()
        } else {
            "L spacing (cm)".into()
        },
        curves,
        y_range: if two_d { Some((-1.0, 1.0)) } else { None },
        snapshots: snaps,
    }))
}
