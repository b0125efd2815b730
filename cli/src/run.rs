//! `shaketray run`: one simulation into a folder. The command decides how the run starts
//! (fresh, refused, resumed after the checks of [`crate::resume`]), makes the run's events
//! ([`crate::simulate`]), has [`RunWriter`] write them into the folder, and writes
//! `summary.json` last.
//!
//! A run saves a checkpoint (`checkpoint.bin`, format in [`crate::checkpoint`]) into its
//! folder every so often, at an event step of the run loop; `--resume` cuts the series CSV
//! back to what the checkpoint covers and continues, so that the folder ends as that of a
//! run never interrupted (but for the timings).

use std::fs;
use std::path::{Path, PathBuf};
use std::time::Duration;

use clap::Args;
use serde_json::Value;
use shaketray_kernel::hash::Fnv1a;

use crate::checkpoint::{self, Checkpoint};
use crate::dump::{DumpFormat, Dumps};
use crate::events::{Initial, Plan, Schedule};
use crate::failure::Failure;
use crate::files::{create_dir, remove_if_present, write_json};
use crate::flags::ModelArgs;
use crate::plot::Format;
use crate::progress::{Progress, Style};
use crate::resume::{check_arguments, check_snapshot_files, finished, series_prefix};
use crate::run_writer::{open_dumps, open_series, RunWriter};
use crate::setup::Setup;
use crate::simulate;
use crate::style::fmt_t;
use crate::summary::{InitialJson, Performance, PlacementJson, Results, RunSummary, SUMMARY};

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
    let continue_at = saved.map(|s| (s.step, extras.frames_up_to(s.step)));
    let dumps = open_dumps(dir, setup, &extras.dumps, continue_at)?;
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
    let outcome = w.write(events)?;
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
