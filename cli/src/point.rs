//! One point of a sweep: run from its checkpoint in `checkpoints/<key>/` if it has one,
//! its events consumed by [`PointWriter`] (Phi every second, the final state, the
//! checkpoints with the Phi series they cover), and its result, `points/<key>.json`.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::{Deserialize, Serialize};
use serde_json::Value as Json;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::Error as KernelError;

use crate::checkpoint::{self, Checkpoint, SeriesMark};
use crate::events::{Event, Outcome, Particle, Plan, Sample, Saved, Schedule};
use crate::failure::Failure;
use crate::files::{read_json, write_atomic};
use crate::grid::GridSpec;
use crate::setup::Setup;
use crate::simulate::{self, Events};
use crate::snapshots::snapshot_csv;
use crate::style::fmt_t;
use crate::summary::{CountsJson, Results};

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

pub fn point_path(dir: &Path, key: &str) -> PathBuf {
    dir.join("points").join(format!("{key}.json"))
}

/// The status of a finished point (`ok`, `does_not_fit`, `error`); None if it has not
/// finished (no readable point file).
pub fn finished_status(dir: &Path, key: &str) -> Option<String> {
    read_json::<PointResult>(&point_path(dir, key))
        .ok()
        .map(|p| p.status)
}

/// The folder of a running point's checkpoint.
pub fn checkpoint_dir(dir: &Path, key: &str) -> PathBuf {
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
pub fn run_point(
    spec: &GridSpec,
    dir: &Path,
    key: &str,
    values: &[f64],
    setup: &Setup,
    checkpoints: Schedule,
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
        checkpoints,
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

/// Remove a finished point's checkpoint folder (one a killed sweep left behind after
/// writing the point file, or the point's own).
pub fn remove_checkpoint(dir: &Path, key: &str) -> Result<(), Failure> {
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
