//! `shaketray sweep` and `merge`: grids of runs (the grids in [`crate::grid`], one point's
//! run in [`crate::point`], their figures in [`crate::maps`]).
//!
//! Layout of a sweep folder:
//! - `sweep.json`: the grid (axes, point keys, the base setup); a rerun checks it matches.
//! - `points/<key>.json`: one finished point (setup, derived seed, status, results). Its
//!   bytes depend only on the point, never on worker count, shard or machine, and it is
//!   written atomically when the point ends; a rerun skips the points that have one.
//! - `states/<key>.csv`: final particles, with `--save-states` (written before the point).
//! - `timing/<key>.json`: wall time of the point (kept apart so results stay identical).
//! - `results.csv`: every finished point in grid order, rewritten at the end of each run.
//! - `checkpoints/<key>/`: while a point runs, its latest checkpoint (`checkpoint.bin`, the
//!   format and rules of `run`'s, [`crate::checkpoint`]) and the Phi series it covers
//!   (`phi_series.csv`). Saved every `--checkpoint-every` seconds and on SIGTERM or Ctrl-C
//!   (which then stop the sweep); a rerun continues the point from it, bit for bit, and
//!   removes the folder once the point file is written. Never data: no finished point
//!   leaves one behind, and `merge` ignores it.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::Args;
use serde::Serialize;

use crate::checkpoint;
use crate::events::Schedule;
use crate::failure::Failure;
use crate::files::{create_dir, json_bytes, read_json, write_atomic, write_json};
use crate::flags::ModelArgs;
use crate::grid::{
    explicit, manifest_of, parse_axis, point_setup, preset, product, spec_of, GridSpec, Manifest,
    Preset,
};
use crate::point::{
    checkpoint_dir, finished_status, point_path, remove_checkpoint, run_point, PointResult,
};
use crate::progress::{clock, Style};
use crate::setup::Setup;

#[derive(Args, Debug, Clone)]
pub struct SweepArgs {
    #[command(flatten)]
    pub model: ModelArgs,
    /// One of the paper's grids
    #[arg(long, value_enum)]
    pub grid: Option<Preset>,
    /// An axis of a user grid, NAME=VALUES (repeat for more axes; the grid is their
    /// product). VALUES: a,b,c | start:stop:step | log:start:stop:count. NAMEs: rho_l,
    /// rho_s, n_l, n_s, mu_l, mu_s, m_l, m_s, d_l, d_s, e_ll, e_ls, e_ss, k, amplitude,
    /// frequency, w, dt, t_end, tau, replicate
    #[arg(long = "vary", value_name = "NAME=VALUES")]
    pub vary: Vec<String>,
    /// One point of an explicit list, NAME=V,NAME=V (repeat; instead of --vary)
    #[arg(long = "point", value_name = "NAME=V,...")]
    pub point: Vec<String>,
    /// Keep only points with rho_l + rho_s <= this (Fig. 2 uses 0.85)
    #[arg(long)]
    pub max_rho_sum: Option<f64>,
    /// Save each point's final particles in states/
    #[arg(long)]
    pub save_states: bool,
    /// Sweep folder
    #[arg(long, short)]
    pub out: PathBuf,
    /// Points run at once [default: all cores]
    #[arg(long, short)]
    pub jobs: Option<usize>,
    /// Run only shard K of N (1-based): the points whose grid index is K-1 modulo N
    #[arg(long, value_name = "K/N")]
    pub shard: Option<String>,
    /// No progress lines
    #[arg(long, short)]
    pub quiet: bool,
    /// Save each running point's checkpoint (checkpoints/<key>/) every this many seconds of
    /// wall-clock time, at its next sample (0: none but those of --checkpoint-every-steps);
    /// SIGTERM or Ctrl-C always saves one for every running point and stops the sweep
    /// (exit 143 or 130). A rerun continues each point from its checkpoint
    #[arg(long, value_name = "SECONDS", default_value_t = 60.0)]
    pub checkpoint_every: f64,
    /// Also save a point's checkpoint at the first sample at
    /// least N steps after its previous one (deterministic; for tests)
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u64).range(1..))]
    pub checkpoint_every_steps: Option<u64>,
    /// Print the results table (results.csv) as JSON on stdout, and the summary line on
    /// stderr
    #[arg(long)]
    pub json: bool,
    /// Run again the points that stopped with a kernel error (status `error`), not only
    /// the unfinished ones: after an upgrade that fixes what stopped them
    #[arg(long)]
    pub retry_errors: bool,
}

fn parse_shard(s: &str) -> Result<(usize, usize), Failure> {
    let bad = || Failure::Usage(format!("--shard '{s}': expected K/N with 1 <= K <= N"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (usize, usize) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || n == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

pub struct SweepOptions {
    pub jobs: usize,
    pub shard: (usize, usize),
    pub quiet: bool,
    /// At most this much wall time between a running point's checkpoints (None: no clock).
    pub checkpoint_every: Option<Duration>,
    /// Also at the first event boundary this many steps after a point's previous one.
    pub checkpoint_every_steps: Option<u64>,
    /// Run the points recorded with status `error` again.
    pub retry_errors: bool,
}

/// What a sweep run did.
#[derive(Debug, Default)]
pub struct SweepReport {
    pub ran: usize,
    /// Of those, how many continued from a checkpoint.
    pub resumed: usize,
    pub skipped: usize,
    pub does_not_fit: usize,
    pub errors: usize,
    pub present: usize,
    pub total: usize,
}

pub fn command(a: &SweepArgs) -> Result<(), Failure> {
    let default_dim = if a.grid == Some(Preset::Fig6) { 1 } else { 2 };
    if a.grid == Some(Preset::Fig6) && a.model.dim == Some(2) {
        return Err(Failure::Usage(
            "--grid fig6 is the 1D model; drop --dim 2".into(),
        ));
    }
    let mut base = a.model.setup(default_dim)?;
    let mut spec = match (a.grid, a.vary.is_empty(), a.point.is_empty()) {
        (Some(p), true, true) => preset(p, &mut base),
        (None, false, true) => {
            let axes = a.vary.iter().map(|s| parse_axis(s)).collect::<Result<Vec<_>, _>>()?;
            let mut names: Vec<&str> = axes.iter().map(|a| a.0.as_str()).collect();
            names.sort_unstable();
            if names.windows(2).any(|w| w[0] == w[1]) {
                return Err(Failure::Usage("an axis is given twice in --vary".into()));
            }
            GridSpec {
                name: "custom".into(),
                axes: axes.iter().map(|a| a.0.clone()).collect(),
                points: product(&axes, a.max_rho_sum),
                save_states: false,
            }
        }
        (None, true, false) => explicit("custom", &a.point)?,
        (None, true, true) => {
            return Err(Failure::Usage(
                "say what to sweep: --grid fig1|fig2|fig3|fig6, --vary NAME=VALUES or --point NAME=V,..."
                    .into(),
            ))
        }
        _ => {
            return Err(Failure::Usage(
                "use one of --grid, --vary and --point, not several".into(),
            ))
        }
    };
    let m = &a.model;
    let given = [
        ("rho_l", m.rho_l.is_some()),
        ("rho_s", m.rho_s.is_some()),
        ("n_l", m.n_l.is_some()),
        ("n_s", m.n_s.is_some()),
        ("mu_l", m.mu_l.is_some()),
        ("mu_s", m.mu_s.is_some()),
        ("w", m.w.is_some()),
        ("dt", m.dt.is_some()),
        ("t_end", m.t_end.is_some()),
    ];
    for (name, set) in given {
        if set && spec.axes.iter().any(|n| n == name) {
            eprintln!(
                "note: --{} is also a sweep axis; the axis values win",
                name.replace('_', "-")
            );
        }
    }
    spec.save_states |= a.save_states;
    if spec.points.is_empty() {
        return Err(Failure::Usage("the grid has no points".into()));
    }
    if !(a.checkpoint_every.is_finite() && a.checkpoint_every >= 0.0) {
        return Err(Failure::Usage(format!(
            "--checkpoint-every = {} must be a number of seconds >= 0",
            a.checkpoint_every
        )));
    }
    let opt = SweepOptions {
        jobs: match a.jobs {
            Some(0) => return Err(Failure::Usage("--jobs must be at least 1".into())),
            Some(j) => j,
            None => std::thread::available_parallelism().map_or(1, |n| n.get()),
        },
        shard: match &a.shard {
            Some(s) => parse_shard(s)?,
            None => (1, 1),
        },
        quiet: a.quiet,
        checkpoint_every: (a.checkpoint_every > 0.0)
            .then(|| Duration::from_secs_f64(a.checkpoint_every)),
        checkpoint_every_steps: a.checkpoint_every_steps,
        retry_errors: a.retry_errors,
    };
    crate::stop::install()?;
    let r = execute(&spec, &base, &a.out, &opt)?;
    let line = format!(
        "{}: ran {} points{}, skipped {} already finished; {} of {} grid points are in {}{}{}",
        spec.name,
        r.ran,
        if r.resumed > 0 {
            format!(" ({} continued from checkpoints)", r.resumed)
        } else {
            String::new()
        },
        r.skipped,
        r.present,
        r.total,
        a.out.display(),
        if r.does_not_fit > 0 {
            format!(
                "; {} do not fit (1D block longer than the line)",
                r.does_not_fit
            )
        } else {
            String::new()
        },
        if r.errors > 0 {
            format!(
                "; {} stopped with a kernel error (see points/*.json; --retry-errors runs them again)",
                r.errors
            )
        } else {
            String::new()
        },
    );
    if a.json {
        eprintln!("{line}");
        let counts = [
            ("ran", r.ran),
            ("resumed", r.resumed),
            ("skipped", r.skipped),
            ("present", r.present),
            ("total", r.total),
        ];
        print!(
            "{}",
            crate::files::results_json(&a.out, &spec.name, &counts)?
        );
    } else {
        println!("{line}");
    }
    Ok(())
}

/// Check or write `sweep.json`.
fn claim(dir: &Path, manifest: &Manifest) -> Result<(), Failure> {
    let path = dir.join("sweep.json");
    if path.exists() {
        let old: Manifest = read_json(&path)?;
        if old != *manifest {
            return Err(Failure::Usage(format!(
                "{} holds a different sweep (grid '{}', {} points); choose another --out or remove it",
                dir.display(),
                old.grid,
                old.points.len()
            )));
        }
        return Ok(());
    }
    write_json(&path, manifest)
}

#[derive(Serialize)]
struct Timing {
    wall_time_s: f64,
    steps_per_second: f64,
}

enum Message {
    Done {
        index: usize,
        result: Box<PointResult>,
        wall: f64,
        resumed: bool,
    },
    /// A signal stopped the point after it saved its checkpoint: where.
    Stopped(String),
    Failed(Failure),
}

/// Run the points of `spec` on `base` into `dir` that this shard owns and that are not
/// finished yet, `opt.jobs` at a time.
pub fn execute(
    spec: &GridSpec,
    base: &Setup,
    dir: &Path,
    opt: &SweepOptions,
) -> Result<SweepReport, Failure> {
    // Every point's setup is checked before anything runs.
    let mut setups = Vec::with_capacity(spec.points.len());
    for p in &spec.points {
        let (key, s) = point_setup(spec, base, p)?;
        s.check()?;
        s.params()
            .map_err(|e| Failure::Usage(format!("point {key}: {e}")))?;
        setups.push((key, s));
    }
    create_dir(dir)?;
    claim(dir, &manifest_of(spec, base))?;
    let (k, n) = opt.shard;
    let mine: Vec<usize> = (0..spec.points.len()).filter(|i| i % n == k - 1).collect();
    let todo: Vec<usize> = mine
        .iter()
        .copied()
        .filter(|&i| match finished_status(dir, &setups[i].0) {
            None => true,
            Some(status) => opt.retry_errors && status == "error",
        })
        .collect();
    for &i in &mine {
        if !todo.contains(&i) {
            remove_checkpoint(dir, &setups[i].0)?;
        }
    }
    let mut report = SweepReport {
        skipped: mine.len() - todo.len(),
        total: spec.points.len(),
        ..SweepReport::default()
    };
    let style = Style::detect(opt.quiet);
    if style != Style::Quiet {
        let with_checkpoint = todo
            .iter()
            .filter(|&&i| checkpoint::path(&checkpoint_dir(dir, &setups[i].0)).exists())
            .count();
        eprintln!(
            "{}: {} points in the grid, {} in shard {k}/{n}, {} already finished, {} to run{} on {} workers",
            spec.name,
            spec.points.len(),
            mine.len(),
            report.skipped,
            todo.len(),
            if with_checkpoint > 0 {
                format!(" ({with_checkpoint} from their checkpoints)")
            } else {
                String::new()
            },
            opt.jobs.min(todo.len().max(1))
        );
    }
    let checkpoints = Schedule {
        every: opt.checkpoint_every,
        every_steps: opt.checkpoint_every_steps,
        stop: crate::stop::requested,
    };
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let start = Instant::now();
    let (tx, rx) = mpsc::channel::<Message>();
    let mut failure = None;
    let mut stopped = Vec::new();
    std::thread::scope(|scope| {
        for _ in 0..opt.jobs.min(todo.len()) {
            let tx = tx.clone();
            let (next, stop, todo, setups) = (&next, &stop, &todo, &setups);
            scope.spawn(move || loop {
                // After a signal no new point starts.
                if stop.load(Ordering::Relaxed) || crate::stop::requested().is_some() {
                    break;
                }
                let j = next.fetch_add(1, Ordering::Relaxed);
                let Some(&i) = todo.get(j) else { break };
                let (key, setup) = &setups[i];
                let msg = match run_point(spec, dir, key, &spec.points[i], setup, checkpoints) {
                    Ok((result, wall, resumed)) => {
                        let steps = result.results.as_ref().map_or(0, |r| r.steps);
                        let written = write_atomic(&point_path(dir, key), &json_bytes(&result))
                            .and_then(|()| {
                                write_json(
                                    &dir.join("timing").join(format!("{key}.json")),
                                    &Timing {
                                        wall_time_s: wall,
                                        steps_per_second: steps as f64 / wall.max(1e-9),
                                    },
                                )
                            })
                            // The point file is final: its checkpoint is no longer needed.
                            .and_then(|()| remove_checkpoint(dir, key));
                        match written {
                            Ok(()) => Message::Done {
                                index: i,
                                result: Box::new(result),
                                wall,
                                resumed,
                            },
                            Err(e) => Message::Failed(e),
                        }
                    }
                    Err(Failure::Stopped { message, .. }) => Message::Stopped(message),
                    Err(e) => Message::Failed(e),
                };
                if matches!(msg, Message::Failed(_)) {
                    // No worker starts another point (this one included).
                    stop.store(true, Ordering::Relaxed);
                }
                if tx.send(msg).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        let mut done = 0;
        for msg in rx {
            match msg {
                Message::Done {
                    index,
                    result,
                    wall,
                    resumed,
                } => {
                    done += 1;
                    report.ran += 1;
                    report.resumed += usize::from(resumed);
                    match result.status.as_str() {
                        "does_not_fit" => report.does_not_fit += 1,
                        "error" => report.errors += 1,
                        _ => {}
                    }
                    if style != Style::Quiet {
                        let elapsed = start.elapsed().as_secs_f64();
                        let left = elapsed / done as f64 * (todo.len() - done) as f64;
                        eprintln!(
                            "[{done}/{}] {}: {} ({}; {} left)",
                            todo.len(),
                            setups[index].0,
                            describe(&result),
                            clock(std::time::Duration::from_secs_f64(wall)),
                            clock(std::time::Duration::from_secs_f64(left)),
                        );
                    }
                }
                Message::Stopped(at) => stopped.push(at),
                Message::Failed(e) => {
                    stop.store(true, Ordering::Relaxed);
                    failure.get_or_insert(e);
                }
            }
        }
    });
    // No longer needed once empty (another shard may still be filling it: then it stays).
    let _ = std::fs::remove_dir(dir.join("checkpoints"));
    if let Some(e) = failure {
        return Err(e);
    }
    let keys: Vec<&str> = setups.iter().map(|(k, _)| k.as_str()).collect();
    report.present = write_results_csv(dir, spec, &keys)?;
    if let Some(signal) = crate::stop::requested() {
        if report.ran < todo.len() {
            return Err(Failure::Stopped {
                signal,
                message: format!(
                    "{}: {} point{} in flight saved {} checkpoint{} in {} ({}); {} of {} grid \
                     points are finished: run the same command again to continue",
                    crate::stop::name(signal),
                    stopped.len(),
                    if stopped.len() == 1 { "" } else { "s" },
                    if stopped.len() == 1 { "its" } else { "their" },
                    if stopped.len() == 1 { "" } else { "s" },
                    dir.join("checkpoints").display(),
                    stopped.join(", "),
                    report.present,
                    report.total
                ),
            });
        }
    }
    Ok(report)
}

fn describe(r: &PointResult) -> String {
    match (r.status.as_str(), &r.results) {
        ("ok", Some(res)) => match (res.phi_av, res.x_ave_l) {
            (Some(p), _) => format!("Phi_av = {p:+.3}"),
            (_, Some(x)) => format!(
                "x_ave^L = {x:.3} cm, MSD = {:.3} cm^2",
                res.msd.unwrap_or(f64::NAN)
            ),
            _ => "ok".into(),
        },
        ("does_not_fit", _) => "block does not fit".into(),
        _ => format!("error: {}", r.message.as_deref().unwrap_or("?")),
    }
}

fn opt_num(v: Option<f64>) -> String {
    v.map(|v| v.to_string()).unwrap_or_default()
}

/// `results.csv`: every finished point, in grid order. Returns how many.
fn write_results_csv(dir: &Path, spec: &GridSpec, keys: &[&str]) -> Result<usize, Failure> {
    let mut out = spec.axes.join(",");
    out.push_str(",status,n_l,n_s,seed,phi_av,phi_final,x_ave_l,msd,steps,state_hash\n");
    let mut present = 0;
    for (p, key) in spec.points.iter().zip(keys) {
        let Ok(r) = read_json::<PointResult>(&point_path(dir, key)) else {
            continue;
        };
        present += 1;
        let vals: Vec<String> = p.iter().map(|v| v.to_string()).collect();
        let (nl, ns) = r
            .counts
            .as_ref()
            .map_or((String::new(), String::new()), |c| {
                (c.large.to_string(), c.small.to_string())
            });
        let res = r.results.as_ref();
        out.push_str(&format!(
            "{},{},{nl},{ns},{},{},{},{},{},{},{}\n",
            vals.join(","),
            r.status,
            r.seed,
            opt_num(res.and_then(|r| r.phi_av)),
            opt_num(res.and_then(|r| r.phi_final)),
            opt_num(res.and_then(|r| r.x_ave_l)),
            opt_num(res.and_then(|r| r.msd)),
            res.map_or(String::new(), |r| r.steps.to_string()),
            res.map_or(String::new(), |r| r.state_hash.clone()),
        ));
    }
    write_atomic(&dir.join("results.csv"), out.as_bytes())?;
    Ok(present)
}

#[derive(Args, Debug, Clone)]
pub struct MergeArgs {
    /// Folder to merge into (created if needed)
    #[arg(long, short)]
    pub out: PathBuf,
    /// Sweep folders of the same sweep (e.g. its shards)
    #[arg(required = true)]
    pub sources: Vec<PathBuf>,
}

pub fn merge_command(a: &MergeArgs) -> Result<(), Failure> {
    let mut manifest: Option<Manifest> = None;
    for src in &a.sources {
        let m: Manifest = read_json(&src.join("sweep.json"))?;
        match &manifest {
            None => manifest = Some(m),
            Some(first) if *first == m => {}
            Some(_) => {
                return Err(Failure::Usage(format!(
                    "{} is a different sweep from {}: only shards of one sweep merge",
                    src.display(),
                    a.sources[0].display()
                )))
            }
        }
    }
    let manifest = manifest.expect("at least one source");
    create_dir(&a.out)?;
    claim(&a.out, &manifest)?;
    let mut copied = 0;
    for src in &a.sources {
        for sub in ["points", "states", "timing"] {
            let Ok(entries) = std::fs::read_dir(src.join(sub)) else {
                continue;
            };
            for e in entries.flatten() {
                let name = e.file_name();
                if name.to_string_lossy().starts_with('.') {
                    continue;
                }
                let bytes = std::fs::read(e.path())
                    .map_err(|err| Failure::Io(format!("{}: {err}", e.path().display())))?;
                let dest = a.out.join(sub).join(&name);
                if let Ok(existing) = std::fs::read(&dest) {
                    if existing != bytes && sub == "points" {
                        return Err(Failure::Io(format!(
                            "{} differs between sources: the same point gave different results",
                            dest.display()
                        )));
                    }
                    if sub != "timing" {
                        continue;
                    }
                }
                write_atomic(&dest, &bytes)?;
                if sub == "points" {
                    copied += 1;
                }
            }
        }
    }
    let spec = spec_of(&manifest);
    let keys: Vec<&str> = manifest.points.iter().map(String::as_str).collect();
    let present = write_results_csv(&a.out, &spec, &keys)?;
    println!(
        "merged {copied} point files into {}: {present} of {} grid points present",
        a.out.display(),
        manifest.points.len()
    );
    Ok(())
}
