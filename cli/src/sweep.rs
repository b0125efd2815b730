//! `shaketray sweep`, `merge` and `plot map`: grids of runs.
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

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::{Duration, Instant};

use clap::{Args, ValueEnum};
use serde::{Deserialize, Serialize};
use serde_json::Value as Json;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::rng::SplitMix64;
use shaketray_kernel::Error as KernelError;

use crate::checkpoint::{self, Checkpoint, SeriesMark};
use crate::events::{Event, Outcome, Particle, Plan, Sample, Saved, Schedule};
use crate::files::{create_dir, json_bytes, read_json, write_atomic, write_json};
use crate::plot::{Axis, Cell, Figure, Format, HeatMap, Outline};
use crate::progress::{clock, Style};
use crate::run::{snapshot_csv, CountsJson, ModelArgs, Results};
use crate::setup::{axis_label, Setup, AXES};
use crate::simulate::{self, Events};
use crate::Failure;

/// The paper's grids.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Preset {
    /// Fig. 1: the four typical states (a) (0.10, 0.65), (b) (0.30, 0.55), (c) (0.30, 0.25),
    /// (d) (0.40, 0.40), final states saved.
    Fig1,
    /// Fig. 2: rho_L, rho_S in 0.05..0.80 step 0.05 with rho_L + rho_S <= 0.85 (136 points).
    Fig2,
    /// Fig. 3: mu_L x mu_S in 0.01..10, 13 values a quarter-decade apart, at (0.25, 0.30).
    Fig3,
    /// Fig. 6: 1D, N_L = 2..20 x N_S = 0..32 step 2 (points whose block does not fit are
    /// reported as such).
    Fig6,
}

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
}

/// A grid: named axes and the points (one value per axis) in grid order.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridSpec {
    pub name: String,
    pub axes: Vec<String>,
    pub points: Vec<Vec<f64>>,
    pub save_states: bool,
}

/// `sweep.json`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Manifest {
    pub format: String,
    pub grid: String,
    pub axes: Vec<AxisValues>,
    pub base: Setup,
    pub save_states: bool,
    /// Point keys in grid order, and their values (one per axis).
    pub points: Vec<String>,
    pub point_values: Vec<Vec<f64>>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AxisValues {
    pub name: String,
    pub values: Vec<f64>,
}

const MANIFEST_FORMAT: &str = "shaketray-sweep/1";

/// `points/<key>.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PointResult {
    pub key: String,
    pub point: BTreeMap<String, f64>,
    pub seed: u64,
    /// "ok", "does_not_fit" (1D block longer than the line) or "error".
    pub status: String,
    pub message: Option<String>,
    pub counts: Option<CountsJson>,
    pub results: Option<Results>,
    /// 2D: Phi(t) every second, [t, Phi].
    pub phi_series: Vec<[f64; 2]>,
    pub setup: Setup,
}

/// Values of an axis: `a,b,c`, `start:stop:step` or `log:start:stop:count`.
pub fn parse_values(spec: &str) -> Result<Vec<f64>, Failure> {
    let bad = |why: &str| {
        Failure::Usage(format!(
            "bad axis values '{spec}': {why} (use a,b,c | start:stop:step | log:start:stop:count)"
        ))
    };
    let num = |s: &str| {
        s.trim()
            .parse::<f64>()
            .map_err(|_| bad(&format!("'{s}' is not a number")))
    };
    let parts: Vec<&str> = spec.split(':').collect();
    let values = match parts.as_slice() {
        ["log", a, b, n] => {
            let (a, b) = (num(a)?, num(b)?);
            let n: usize = n
                .trim()
                .parse()
                .map_err(|_| bad("count must be a whole number"))?;
            if !(a > 0.0 && b > 0.0) || n < 2 {
                return Err(bad("a log range needs positive ends and at least 2 values"));
            }
            (0..n)
                .map(|i| {
                    10f64.powf(a.log10() + (b.log10() - a.log10()) * i as f64 / (n - 1) as f64)
                })
                .collect()
        }
        [a, b, step] => {
            let (a, b, step) = (num(a)?, num(b)?, num(step)?);
            if step.is_nan() || step <= 0.0 || b < a {
                return Err(bad("a range needs start <= stop and a positive step"));
            }
            let n = ((b - a) / step + 1e-9).floor() as usize + 1;
            if n > 100_000 {
                return Err(bad("more than 100000 values"));
            }
            (0..n).map(|i| a + step * i as f64).collect()
        }
        [_] => spec.split(',').map(num).collect::<Result<Vec<_>, _>>()?,
        _ => return Err(bad("unrecognised form")),
    };
    if values.iter().any(|v: &f64| !v.is_finite()) {
        return Err(bad("values must be finite"));
    }
    Ok(values.into_iter().map(clean).collect())
}

/// Round to 10 significant digits so that 0.05 * 3 is 0.15 and keys read naturally.
fn clean(v: f64) -> f64 {
    format!("{v:.9e}").parse().unwrap_or(v)
}

fn parse_axis(s: &str) -> Result<(String, Vec<f64>), Failure> {
    let (name, values) = s
        .split_once('=')
        .ok_or_else(|| Failure::Usage(format!("--vary '{s}': expected NAME=VALUES")))?;
    let name = name.trim().to_string();
    if !AXES.contains(&name.as_str()) {
        return Err(Failure::Usage(format!(
            "unknown sweep axis '{name}'; axes: {}",
            AXES.join(", ")
        )));
    }
    Ok((name, parse_values(values)?))
}

fn product(axes: &[(String, Vec<f64>)], max_rho_sum: Option<f64>) -> Vec<Vec<f64>> {
    let mut points: Vec<Vec<f64>> = vec![vec![]];
    for (_, values) in axes {
        points = points
            .into_iter()
            .flat_map(|p| {
                values.iter().map(move |v| {
                    let mut q = p.clone();
                    q.push(*v);
                    q
                })
            })
            .collect();
    }
    if let Some(max) = max_rho_sum {
        let il = axes.iter().position(|(n, _)| n == "rho_l");
        let is = axes.iter().position(|(n, _)| n == "rho_s");
        if let (Some(il), Some(is)) = (il, is) {
            points.retain(|p| p[il] + p[is] <= max + 1e-9);
        }
    }
    points
}

/// The paper's grid `preset`, with the base setup it implies (dimension, densities).
pub fn preset(preset: Preset, base: &mut Setup) -> GridSpec {
    let range = |a: f64, b: f64, s: f64| parse_values(&format!("{a}:{b}:{s}")).expect("preset");
    let axes_spec = |axes: Vec<(String, Vec<f64>)>, max: Option<f64>, name: &str| GridSpec {
        name: name.into(),
        axes: axes.iter().map(|a| a.0.clone()).collect(),
        points: product(&axes, max),
        save_states: false,
    };
    match preset {
        Preset::Fig1 => {
            let mut g = explicit(
                "fig1",
                &[
                    "rho_l=0.1,rho_s=0.65",
                    "rho_l=0.3,rho_s=0.55",
                    "rho_l=0.3,rho_s=0.25",
                    "rho_l=0.4,rho_s=0.4",
                ],
            )
            .expect("preset");
            g.save_states = true;
            g
        }
        Preset::Fig2 => {
            let v = range(0.05, 0.80, 0.05);
            axes_spec(
                vec![("rho_l".into(), v.clone()), ("rho_s".into(), v)],
                Some(0.85),
                "fig2",
            )
        }
        Preset::Fig3 => {
            base.rho_l = Some(0.25);
            base.rho_s = Some(0.30);
            let v = parse_values("log:0.01:10:13").expect("preset");
            axes_spec(
                vec![("mu_l".into(), v.clone()), ("mu_s".into(), v)],
                None,
                "fig3",
            )
        }
        Preset::Fig6 => axes_spec(
            vec![
                ("n_l".into(), range(2.0, 20.0, 1.0)),
                ("n_s".into(), range(0.0, 32.0, 2.0)),
            ],
            None,
            "fig6",
        ),
    }
}

/// A grid from an explicit list of points `NAME=V,NAME=V`.
pub fn explicit(name: &str, points: &[impl AsRef<str>]) -> Result<GridSpec, Failure> {
    let mut axes: Option<Vec<String>> = None;
    let mut out = Vec::new();
    for p in points {
        let p = p.as_ref();
        let mut names = Vec::new();
        let mut values = Vec::new();
        for pair in p.split(',') {
            let (n, v) = pair
                .split_once('=')
                .ok_or_else(|| Failure::Usage(format!("--point '{p}': expected NAME=V,NAME=V")))?;
            let n = n.trim().to_string();
            if !AXES.contains(&n.as_str()) {
                return Err(Failure::Usage(format!(
                    "unknown sweep axis '{n}'; axes: {}",
                    AXES.join(", ")
                )));
            }
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| Failure::Usage(format!("--point '{p}': '{v}' is not a number")))?;
            names.push(n);
            values.push(clean(v));
        }
        match &axes {
            None => axes = Some(names),
            Some(a) if *a == names => {}
            Some(a) => {
                return Err(Failure::Usage(format!(
                    "every --point must name the same axes in the same order ({})",
                    a.join(",")
                )))
            }
        }
        out.push(values);
    }
    Ok(GridSpec {
        name: name.into(),
        axes: axes.unwrap_or_default(),
        points: out,
        save_states: false,
    })
}

/// The file-name key of a point: `rho_l=0.25_rho_s=0.3`.
pub fn point_key(axes: &[String], values: &[f64]) -> String {
    axes.iter()
        .zip(values)
        .map(|(n, v)| format!("{n}={v}"))
        .collect::<Vec<_>>()
        .join("_")
}

/// The seed of a point: SplitMix64 of FNV-1a over "shaketray-sweep-seed/1|<base>|<key>".
pub fn derived_seed(base_seed: u64, key: &str) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(format!("shaketray-sweep-seed/1|{base_seed}|{key}").as_bytes());
    SplitMix64::new(h.finish()).next_u64()
}

/// The setup of point `values` on `base`.
pub fn point_setup(
    spec: &GridSpec,
    base: &Setup,
    values: &[f64],
) -> Result<(String, Setup), Failure> {
    let key = point_key(&spec.axes, values);
    let mut s = base.clone();
    for (n, v) in spec.axes.iter().zip(values) {
        s.set(n, *v)?;
    }
    if s.tau > s.t_end {
        s.tau = s.t_end / 2.0;
    }
    s.seed = derived_seed(base.seed, &key);
    Ok((key, s))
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
                "; {} stopped with a kernel error (see points/*.json)",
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

fn manifest_of(spec: &GridSpec, base: &Setup) -> Manifest {
    Manifest {
        format: MANIFEST_FORMAT.into(),
        grid: spec.name.clone(),
        axes: spec
            .axes
            .iter()
            .enumerate()
            .map(|(i, n)| {
                let mut values: Vec<f64> = Vec::new();
                for p in &spec.points {
                    if !values.contains(&p[i]) {
                        values.push(p[i]);
                    }
                }
                AxisValues {
                    name: n.clone(),
                    values,
                }
            })
            .collect(),
        base: base.clone(),
        save_states: spec.save_states,
        points: spec
            .points
            .iter()
            .map(|p| point_key(&spec.axes, p))
            .collect(),
        point_values: spec.points.clone(),
    }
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

fn point_path(dir: &Path, key: &str) -> PathBuf {
    dir.join("points").join(format!("{key}.json"))
}

fn is_finished(dir: &Path, key: &str) -> bool {
    read_json::<PointResult>(&point_path(dir, key)).is_ok()
}

/// The folder of a running point's checkpoint.
fn checkpoint_dir(dir: &Path, key: &str) -> PathBuf {
    dir.join("checkpoints").join(key)
}

/// The Phi series a point's checkpoint covers, beside it.
const SERIES: &str = "phi_series.csv";

/// `phi_series.csv`: `t_s,phi`, every value in Rust's shortest text that reads back to
/// the same bits.
fn series_csv(series: &[[f64; 2]]) -> String {
    let mut out = String::from("t_s,phi\n");
    for [t, phi] in series {
        out.push_str(&format!("{t},{phi}\n"));
    }
    out
}

fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h = Fnv1a::new();
    h.bytes(bytes);
    h.finish()
}

/// What a running point keeps of its events (Phi every second, the final particles), and
/// where it saves the checkpoints handed out (`checkpoints/<key>/`).
struct PointWriter {
    /// Steps between the kept Phi values (1 s), and the last step.
    every: u64,
    end: u64,
    series: Vec<[f64; 2]>,
    state: Option<Vec<Particle>>,
    dir: PathBuf,
    key: String,
    dt: f64,
    arguments: Json,
}

impl PointWriter {
    /// Consume the point's events; its outcome, or why it stopped.
    fn write(&mut self, events: Events) -> Result<Outcome, Failure> {
        for event in events {
            match event? {
                Event::Sample(s) => self.sample(&s),
                Event::Snapshot { particles, .. } => self.state = Some(particles),
                Event::Checkpoint(saved) => self.checkpoint(*saved)?,
                Event::Stopped { signal, step } => {
                    return Err(Failure::Stopped {
                        signal,
                        message: format!(
                            "{} at t = {} s (step {step})",
                            self.key,
                            fmt_t(step as f64 * self.dt)
                        ),
                    })
                }
                Event::Finished(outcome) => return Ok(*outcome),
                Event::Placed { .. } | Event::Dump { .. } | Event::Progress { .. } => {}
            }
        }
        Err(Failure::Io("the run loop ended early".into()))
    }

    fn sample(&mut self, s: &Sample) {
        if let Sample::Phi { step, t, phi } = *s {
            if step.is_multiple_of(self.every) || step == self.end {
                self.series.push([t, phi]);
            }
        }
    }

    fn checkpoint(&self, saved: Saved) -> Result<(), Failure> {
        // The series first: a kill between the two leaves the previous checkpoint, which
        // covers the start of the new series.
        let csv = series_csv(&self.series);
        let c = Checkpoint {
            shaketray: env!("CARGO_PKG_VERSION").into(),
            arguments: self.arguments.clone(),
            saved,
            series: SeriesMark {
                bytes: csv.len() as u64,
                fnv1a: fnv1a(csv.as_bytes()),
            },
            snapshots: Vec::new(),
        };
        let write = || -> Result<(), Failure> {
            write_atomic(&self.dir.join(SERIES), csv.as_bytes())?;
            checkpoint::write(&self.dir, &c, self.dt)
        };
        // Once more if another process removed the empty checkpoints/ folder meanwhile.
        write().or_else(|_| write())
    }
}

fn fmt_t(t: f64) -> String {
    crate::plot::fmt_num((t * 1000.0).round() / 1000.0)
}

/// A point's checkpoint and the Phi series it covers.
type PointCheckpoint = (Checkpoint, Vec<[f64; 2]>);

/// The checkpoint a point continues from, checked as `run --resume` checks its own
/// (checksum, version, arguments, the series it covers), and that series; None when there
/// is none. Nothing is changed when it is refused.
fn point_checkpoint(
    ckdir: &Path,
    key: &str,
    arguments: &Json,
) -> Result<Option<PointCheckpoint>, Failure> {
    let refuse = |why: String| {
        Failure::Io(format!(
            "cannot continue point {key}: {why}; nothing was changed (delete {} to run the \
             point from t = 0)",
            ckdir.display()
        ))
    };
    let Some(c) = checkpoint::read(ckdir).map_err(|e| refuse(e.to_string()))? else {
        return Ok(None);
    };
    let version = env!("CARGO_PKG_VERSION");
    if c.shaketray != version {
        return Err(Failure::Usage(format!(
            "cannot continue point {key}: {} was written by shaketray {}, this is {version} \
             (delete {} to run the point from t = 0)",
            checkpoint::path(ckdir).display(),
            c.shaketray,
            ckdir.display()
        )));
    }
    let diff = checkpoint::differences(&c.arguments, arguments);
    if !diff.is_empty() || c.arguments != *arguments || !c.snapshots.is_empty() {
        return Err(Failure::Usage(format!(
            "cannot continue point {key}: {} was written for another setup: {} (delete {} \
             to run the point from t = 0)",
            checkpoint::path(ckdir).display(),
            if diff.is_empty() {
                "(the setups differ)".into()
            } else {
                diff.join(", ")
            },
            ckdir.display()
        )));
    }
    let path = ckdir.join(SERIES);
    let bytes = std::fs::read(&path)
        .map_err(|e| refuse(format!("{} cannot be read ({e})", path.display())))?;
    let head = usize::try_from(c.series.bytes)
        .ok()
        .and_then(|n| bytes.get(..n))
        .filter(|h| fnv1a(h) == c.series.fnv1a)
        .ok_or_else(|| {
            refuse(format!(
                "{} no longer starts with the series the checkpoint covers",
                path.display()
            ))
        })?;
    let text =
        std::str::from_utf8(head).map_err(|_| refuse(format!("{} is not text", path.display())))?;
    let mut series = Vec::new();
    for line in text.lines().skip(1) {
        let pair = line
            .split_once(',')
            .and_then(|(t, p)| Some([t.parse().ok()?, p.parse().ok()?]))
            .ok_or_else(|| refuse(format!("{}: bad line '{line}'", path.display())))?;
        series.push(pair);
    }
    Ok(Some((c, series)))
}

/// Run one point, from its checkpoint in `checkpoints/<key>/` if it has one. Returns the
/// result, the wall time of every segment, and whether it continued a checkpoint.
fn run_point(
    spec: &GridSpec,
    dir: &Path,
    key: &str,
    values: &[f64],
    setup: &Setup,
    opt: &SweepOptions,
) -> Result<(PointResult, f64, bool), Failure> {
    let start = Instant::now();
    let snaps = if spec.save_states {
        vec![setup.t_end]
    } else {
        vec![]
    };
    let ckdir = checkpoint_dir(dir, key);
    let arguments = checkpoint::arguments(setup, &snaps, &[]);
    let from = point_checkpoint(&ckdir, key, &arguments)?;
    if let Some((c, _)) = &from {
        eprintln!(
            "resuming {key} from its checkpoint at t = {} s (step {} of {})",
            fmt_t(c.saved.step as f64 * setup.dt),
            c.saved.step,
            setup.end_step()
        );
    }
    let resumed = from.is_some();
    let (saved, series) = match from {
        Some((c, series)) => (Some(c.saved), series),
        None => (None, Vec::new()),
    };
    let earlier = saved.as_ref().map_or(0.0, |s| s.wall_time_s);
    let plan = Plan {
        snapshot_times: &snaps,
        checkpoints: Schedule {
            every: opt.checkpoint_every,
            every_steps: opt.checkpoint_every_steps,
            stop: crate::stop::requested,
        },
        ..Plan::default()
    };
    let mut w = PointWriter {
        every: ((1.0 / setup.dt).round() as u64).max(1),
        end: setup.end_step(),
        series,
        state: None,
        dir: ckdir,
        key: key.into(),
        dt: setup.dt,
        arguments,
    };
    let outcome = simulate::events(setup, &plan, saved.as_ref()).and_then(|e| w.write(e));
    let point: BTreeMap<String, f64> = spec
        .axes
        .iter()
        .cloned()
        .zip(values.iter().copied())
        .collect();
    let mut r = PointResult {
        key: key.into(),
        point,
        seed: setup.seed,
        status: "ok".into(),
        message: None,
        counts: None,
        results: None,
        phi_series: Vec::new(),
        setup: setup.clone(),
    };
    match outcome {
        Ok(o) => {
            r.counts = Some(o.counts.into());
            r.results = Some(Results::of(&o));
            r.phi_series = w.series;
            if let Some(state) = &w.state {
                write_atomic(
                    &dir.join("states").join(format!("{key}.csv")),
                    snapshot_csv(state).as_bytes(),
                )?;
            }
        }
        Err(Failure::Kernel(e @ KernelError::BlockDoesNotFit { .. })) => {
            r.status = "does_not_fit".into();
            r.message = Some(e.to_string());
        }
        Err(Failure::Kernel(e)) => {
            r.status = "error".into();
            r.message = Some(e.to_string());
        }
        Err(other) => return Err(other),
    }
    Ok((r, earlier + start.elapsed().as_secs_f64(), resumed))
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

/// Remove a finished point's checkpoint folder (one a killed sweep left behind after
/// writing the point file, or the point's own).
fn remove_checkpoint(dir: &Path, key: &str) -> Result<(), Failure> {
    let ckdir = checkpoint_dir(dir, key);
    match std::fs::remove_dir_all(&ckdir) {
        Ok(()) => Ok(()),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(()),
        Err(e) => Err(Failure::Io(format!(
            "cannot remove {}: {e}",
            ckdir.display()
        ))),
    }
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
        .filter(|&i| !is_finished(dir, &setups[i].0))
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
                let msg = match run_point(spec, dir, key, &spec.points[i], setup, opt) {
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

fn spec_of(m: &Manifest) -> GridSpec {
    GridSpec {
        name: m.grid.clone(),
        axes: m.axes.iter().map(|a| a.name.clone()).collect(),
        points: m.point_values.clone(),
        save_states: m.save_states,
    }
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

/// What a heat map shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Value {
    /// Phi_av (2D)
    PhiAv,
    /// Phi at the end of the run (2D)
    PhiFinal,
    /// x_ave^L (1D)
    XAve,
    /// MSD of the L particles (1D)
    Msd,
}

#[derive(Args, Debug, Clone)]
pub struct MapArgs {
    /// Sweep folder
    pub sweep: PathBuf,
    /// Value to map [default: phi-av in 2D, x-ave in 1D]
    #[arg(long, value_enum)]
    pub value: Option<Value>,
    /// Colour range LO:HI [default: -1:1 for Phi; the data's range otherwise]
    #[arg(long)]
    pub range: Option<String>,
    /// Output file without extension [default: <sweep>/map_<value>]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
    /// Title [default: from the grid]
    #[arg(long)]
    pub title: Option<String>,
    /// Outline the paper's Fig. 2 regions (a)-(d) (MODEL.md section 7); needs the axes
    /// rho_l and rho_s
    #[arg(long)]
    pub regions: bool,
}

/// A region of the paper's Fig. 2 (MODEL.md section 7): label, what the paper reports there,
/// outline colour, and the test on (rho_L, rho_S).
type Region = (
    &'static str,
    &'static str,
    (u8, u8, u8),
    fn(f64, f64) -> bool,
);

/// The paper's four regions of Fig. 2. scripts/regions.py states the same four, to
/// tabulate a sweep's results.csv against them.
const PAPER_REGIONS: [Region; 4] = {
    const E: f64 = 1e-9;
    [
        ("(a)", "no stripes, Φ_av ≈ 0", (255, 127, 14), |l, s| {
            l <= 0.1 + E || s <= 0.1 + E
        }),
        (
            "(b)",
            "perpendicular, Φ_av ≈ -1",
            (214, 39, 40),
            |l, s| l >= 0.15 - E && s >= 0.45 - E,
        ),
        ("(c)", "parallel, Φ_av ≈ +1", (227, 119, 194), |l, s| {
            l + s <= 0.55 + E
                && (0.15 - E..=0.40 + E).contains(&l)
                && (0.15 - E..=0.35 + E).contains(&s)
        }),
        ("(d)", "crossed, Φ_av ≈ 0", (23, 190, 207), |l, s| {
            (0.55 - E..=0.85 + E).contains(&(l + s)) && (0.20 - E..=0.40 + E).contains(&s)
        }),
    ]
};

/// The outlines of the paper's regions on a map with axes x = rho_l, y = rho_s: every grid
/// cell inside each (the grid's own points only: `--max-rho-sum` cells stay out).
fn paper_outlines(
    xa: &AxisValues,
    ya: &AxisValues,
    points: &[Vec<f64>],
    dims: (usize, usize),
) -> Result<Vec<Outline>, Failure> {
    if xa.name != "rho_l" || ya.name != "rho_s" {
        return Err(Failure::Usage(format!(
            "--regions needs a map of rho_s over rho_l; this one is {} over {}",
            ya.name, xa.name
        )));
    }
    Ok(PAPER_REGIONS
        .iter()
        .map(|(label, paper, colour, inside)| {
            let mut cells: Vec<(usize, usize)> = points
                .iter()
                .filter(|p| inside(p[dims.0], p[dims.1]))
                .filter_map(|p| {
                    let i = xa.values.iter().position(|v| *v == p[dims.0])?;
                    let j = ya.values.iter().position(|v| *v == p[dims.1])?;
                    Some((i, j))
                })
                .collect();
            cells.sort_unstable();
            cells.dedup();
            Outline {
                label: label.to_string(),
                legend: format!("{label} {paper}"),
                colour: *colour,
                cells,
            }
        })
        .collect())
}

pub fn map_command(a: &MapArgs) -> Result<(), Failure> {
    let (fig, value) = map_figure(a)?;
    let name = match value {
        Value::PhiAv => "phi_av",
        Value::PhiFinal => "phi_final",
        Value::XAve => "x_ave",
        Value::Msd => "msd",
    };
    let base = a
        .out
        .clone()
        .unwrap_or_else(|| a.sweep.join(format!("map_{name}")));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

fn is_geometric(v: &[f64]) -> bool {
    v.len() >= 3
        && v.iter().all(|x| *x > 0.0)
        && v.windows(2)
            .all(|w| ((w[1] / w[0]) / (v[1] / v[0]) - 1.0).abs() < 1e-6)
        && ((v[2] - v[1]) / (v[1] - v[0]) - 1.0).abs() > 1e-3
}

pub fn map_figure(a: &MapArgs) -> Result<(Figure, Value), Failure> {
    let m: Manifest = read_json(&a.sweep.join("sweep.json"))?;
    let dims: Vec<usize> = (0..m.axes.len())
        .filter(|&i| m.axes[i].name != "replicate" && m.axes[i].values.len() > 1)
        .collect();
    if dims.len() != 2 {
        return Err(Failure::Usage(format!(
            "a map needs a sweep with two axes of several values; {} has {}",
            a.sweep.display(),
            dims.len()
        )));
    }
    let value = a.value.unwrap_or(if m.base.dimension == 1 {
        Value::XAve
    } else {
        Value::PhiAv
    });
    let two_d = m.base.dimension == 2;
    if two_d != matches!(value, Value::PhiAv | Value::PhiFinal) {
        return Err(Failure::Usage(format!(
            "{value:?} is not measured in a {}D sweep",
            m.base.dimension
        )));
    }
    let (xa, ya) = (&m.axes[dims[0]], &m.axes[dims[1]]);
    // Mean over replicates (and any other axis of one value) per cell.
    let mut sums: BTreeMap<(usize, usize), (f64, usize, Option<Cell>)> = BTreeMap::new();
    let mut all = Vec::new();
    let spec = spec_of(&m);
    let mut present = 0;
    for (p, key) in spec.points.iter().zip(&m.points) {
        let Ok(r) = read_json::<PointResult>(&point_path(&a.sweep, key)) else {
            continue;
        };
        present += 1;
        let xi = xa.values.iter().position(|v| *v == p[dims[0]]).unwrap_or(0);
        let yi = ya.values.iter().position(|v| *v == p[dims[1]]).unwrap_or(0);
        let e = sums.entry((xi, yi)).or_insert((0.0, 0, None));
        let v = r.results.as_ref().and_then(|res| match value {
            Value::PhiAv => res.phi_av,
            Value::PhiFinal => res.phi_final,
            Value::XAve => res.x_ave_l,
            Value::Msd => res.msd,
        });
        match (r.status.as_str(), v) {
            ("ok", Some(v)) => {
                e.0 += v;
                e.1 += 1;
                all.push(v);
            }
            ("does_not_fit", _) => e.2 = Some(Cell::DoesNotFit),
            _ => e.2 = Some(Cell::Failed),
        }
    }
    let cells: Vec<(usize, usize, Cell)> = sums
        .into_iter()
        .map(|((i, j), (s, n, other))| {
            (
                i,
                j,
                if n > 0 {
                    Cell::Value(s / n as f64)
                } else {
                    other.unwrap_or(Cell::Failed)
                },
            )
        })
        .collect();
    let range = match &a.range {
        Some(r) => {
            let (lo, hi) = r
                .split_once(':')
                .and_then(|(l, h)| Some((l.parse::<f64>().ok()?, h.parse::<f64>().ok()?)))
                .filter(|(l, h)| l < h)
                .ok_or_else(|| {
                    Failure::Usage(format!("--range '{r}': expected LO:HI with LO < HI"))
                })?;
            (lo, hi)
        }
        None if two_d => (-1.0, 1.0),
        None => {
            let lo = all.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = all.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            if lo.is_finite() && hi > lo {
                if value == Value::XAve {
                    (lo.min(0.9), hi.max(1.1))
                } else {
                    (lo.min(0.0), hi)
                }
            } else {
                (0.0, 1.0)
            }
        }
    };
    let value_label = match value {
        Value::PhiAv => "Φ_av",
        Value::PhiFinal => "Φ(T)",
        Value::XAve => "x_ave^L (cm)",
        Value::Msd => "MSD (cm²)",
    };
    let b = &m.base;
    let where_ = if two_d {
        let mut s = format!("W = {} cm, T = {} s", b.w, b.t_end);
        if !m.axes.iter().any(|a| a.name == "rho_l") {
            if let (Some(l), Some(r)) = (b.rho_l, b.rho_s) {
                s = format!("(ρ_L, ρ_S) = ({l}, {r}), {s}");
            }
        }
        s
    } else {
        format!("1D, W = {} cm, window [{}, {}] s", b.w, b.tau, b.t_end)
    };
    let title = a
        .title
        .clone()
        .unwrap_or_else(|| format!("{value_label}: {where_}"));
    let note = format!(
        "{present} of {} grid points run{}",
        m.points.len(),
        if two_d {
            ""
        } else {
            "; grey: the block state does not fit (N_L D_L + N_S D_S > W)"
        }
    );
    let outlines = if a.regions {
        paper_outlines(xa, ya, &spec.points, (dims[0], dims[1]))?
    } else {
        Vec::new()
    };
    let axis = |a: &AxisValues| Axis {
        label: axis_label(&a.name),
        values: a.values.clone(),
        log: is_geometric(&a.values),
    };
    Ok((
        Figure::HeatMap(HeatMap {
            title,
            x: axis(xa),
            y: axis(ya),
            cells,
            value_label: value_label.into(),
            range,
            mark: (value == Value::XAve).then_some(1.0),
            note,
            outlines,
        }),
        value,
    ))
}

#[derive(Args, Debug, Clone)]
pub struct StatesArgs {
    /// Sweep folder run with --save-states (e.g. --grid fig1)
    pub sweep: PathBuf,
    /// Panels per row
    #[arg(long, default_value_t = 2)]
    pub columns: usize,
    /// Output file without extension [default: <sweep>/states]
    #[arg(long, short)]
    pub out: Option<PathBuf>,
    #[arg(long, value_delimiter = ',', default_value = "png,svg")]
    pub format: Vec<Format>,
}

pub fn states_command(a: &StatesArgs) -> Result<(), Failure> {
    if a.columns == 0 {
        return Err(Failure::Usage("--columns must be at least 1".into()));
    }
    let fig = states_figure(&a.sweep, a.columns)?;
    let base = a.out.clone().unwrap_or_else(|| a.sweep.join("states"));
    for p in fig.save(&base, &a.format)? {
        println!("{}", p.display());
    }
    Ok(())
}

/// The final states of a sweep's points side by side (Fig. 1 for `--grid fig1`).
pub fn states_figure(dir: &Path, columns: usize) -> Result<Figure, Failure> {
    let m: Manifest = read_json(&dir.join("sweep.json"))?;
    if !m.save_states {
        return Err(Failure::Usage(format!(
            "{} was run without --save-states: it has no final states to draw",
            dir.display()
        )));
    }
    let fig1 = m.grid.starts_with("fig1");
    let names = [
        "(a) no stripes",
        "(b) perpendicular stripes",
        "(c) parallel stripes",
        "(d) crossed stripes",
    ];
    let spec = spec_of(&m);
    let mut panels = Vec::new();
    for (i, pt) in spec.points.iter().enumerate() {
        let (key, setup) = point_setup(&spec, &m.base, pt)?;
        let path = dir.join("states").join(format!("{key}.csv"));
        if !path.exists() {
            continue;
        }
        let particles = crate::run::read_snapshot_csv(&path)?;
        let values: Vec<String> = pt.iter().map(|v| crate::plot::fmt_num(*v)).collect();
        let title = if fig1 {
            format!(
                "{} ({})",
                names.get(i).copied().unwrap_or(""),
                values.join(", ")
            )
        } else {
            key.replace('_', " ")
                .replace(" l=", "_l=")
                .replace(" s=", "_s=")
        };
        panels.push(crate::run::snapshot_of(&setup, &particles, title));
    }
    if panels.is_empty() {
        return Err(Failure::Usage(format!(
            "{} has no finished states yet",
            dir.display()
        )));
    }
    let axes = if fig1 { "(ρ_L, ρ_S) " } else { "" };
    Ok(Figure::Panels {
        title: format!(
            "Final states {axes}at t = {} s, W = {} cm",
            m.base.t_end, m.base.w
        ),
        panels,
        columns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_regions_cover_the_fig2_points_the_paper_names() {
        let mut base = Setup::paper(2);
        let spec = preset(Preset::Fig2, &mut base);
        let axis = |name: &str, k: usize| {
            let mut values: Vec<f64> = spec.points.iter().map(|p| p[k]).collect();
            values.sort_by(f64::total_cmp);
            values.dedup();
            AxisValues {
                name: name.into(),
                values,
            }
        };
        let (xa, ya) = (axis("rho_l", 0), axis("rho_s", 1));
        let outlines = paper_outlines(&xa, &ya, &spec.points, (0, 1)).unwrap();
        // Counted from MODEL.md section 7's inequalities over the 136 points.
        let counts: Vec<usize> = outlines.iter().map(|o| o.cells.len()).collect();
        assert_eq!(counts, [58, 21, 20, 35]);
        // The paper's (c) and (d) share the diagonal rho_L + rho_S = 0.55, where its default
        // case (0.30, 0.25) lies; inside, each point is in one region.
        let cell = |l: f64, s: f64| {
            let i = xa.values.iter().position(|v| (v - l).abs() < 1e-9).unwrap();
            let j = ya.values.iter().position(|v| (v - s).abs() < 1e-9).unwrap();
            (i, j)
        };
        let holding = |c| -> Vec<&str> {
            outlines
                .iter()
                .filter(|o| o.cells.contains(&c))
                .map(|o| o.label.as_str())
                .collect()
        };
        assert_eq!(holding(cell(0.30, 0.25)), ["(c)", "(d)"]);
        assert_eq!(holding(cell(0.25, 0.25)), ["(c)"]);
        assert_eq!(holding(cell(0.40, 0.40)), ["(d)"]);
        assert_eq!(holding(cell(0.30, 0.55)), ["(b)"]);
        assert_eq!(holding(cell(0.10, 0.65)), ["(a)"]);
        // On any other map the outlines are refused, not drawn in the wrong place.
        assert!(paper_outlines(&ya, &xa, &spec.points, (1, 0)).is_err());
    }

    #[test]
    fn axis_values_parse_to_clean_numbers() {
        let v = parse_values("0.05:0.8:0.05").unwrap();
        assert_eq!(v.len(), 16);
        assert_eq!(v[2], 0.15);
        assert_eq!(v[15], 0.8);
        let v = parse_values("log:0.01:10:13").unwrap();
        assert_eq!((v.len(), v[0], v[4], v[12]), (13, 0.01, 0.1, 10.0));
        assert_eq!(parse_values("1,2.5,4").unwrap(), vec![1.0, 2.5, 4.0]);
        assert!(parse_values("1:0:1").is_err());
        assert!(parse_values("log:0:1:3").is_err());
    }

    #[test]
    fn the_paper_grids_have_their_sizes() {
        let mut base = Setup::paper(2);
        assert_eq!(preset(Preset::Fig2, &mut base).points.len(), 136);
        assert_eq!(preset(Preset::Fig3, &mut base).points.len(), 169);
        assert_eq!((base.rho_l, base.rho_s), (Some(0.25), Some(0.30)));
        let mut base = Setup::paper(1);
        assert_eq!(preset(Preset::Fig6, &mut base).points.len(), 19 * 17);
        assert_eq!(preset(Preset::Fig1, &mut base).points.len(), 4);
    }

    #[test]
    fn derived_seeds_are_fixed_functions_of_the_point() {
        // Changing this changes every sweep's results: only with a new seed-format tag.
        assert_eq!(
            derived_seed(1, "rho_l=0.1_rho_s=0.1"),
            1_210_545_809_048_691_599
        );
        assert_ne!(
            derived_seed(2, "rho_l=0.1_rho_s=0.1"),
            derived_seed(1, "rho_l=0.1_rho_s=0.1")
        );
        assert_eq!(
            point_key(&["rho_l".into(), "rho_s".into()], &[0.25, 0.3]),
            "rho_l=0.25_rho_s=0.3"
        );
    }
}
