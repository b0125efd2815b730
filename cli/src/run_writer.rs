//! The folder of a `run`, written from its events: the series CSV as it goes (with its
//! length and running hash, which a checkpoint records), the snapshots and dump frames as
//! they come, the checkpoints handed out; and the progress line.

use std::fs;
use std::io::{BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

use serde_json::Value;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::{Counts, PlacementReport};

use crate::checkpoint::{self, Checkpoint, SeriesMark};
use crate::dump::{DumpFormat, Dumps, Tray};
use crate::events::{Event, Outcome, Particle, Sample, Saved};
use crate::failure::Failure;
use crate::plot::Format;
use crate::progress::{Progress, Style};
use crate::resume::SeriesPrefix;
use crate::setup::Setup;
use crate::simulate::Events;
use crate::snapshots::{self, SnapshotEntry};
use crate::style::fmt_t;

/// The series CSV being written, with its length and running FNV-1a hash (what a
/// checkpoint records of it).
pub struct SeriesFile {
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

/// Writes a run's folder from its events: the series CSV as it goes, the snapshots and the
/// dump frames as they come, the checkpoints handed out; and shows progress.
pub struct RunWriter<'a> {
    pub setup: &'a Setup,
    pub dir: &'a Path,
    pub formats: &'a [Format],
    pub series: SeriesFile,
    /// The snapshots written (those of the checkpoint continued, then this process's).
    pub snapshots: Vec<SnapshotEntry>,
    pub dumps: Option<Dumps>,
    pub progress: Progress,
    /// What the progress line says of the last sample.
    pub note: String,
    pub style: Style,
    /// The arguments a checkpoint records (`checkpoint::arguments`).
    pub arguments: Value,
    /// The step this process started from.
    pub first_step: u64,
}

/// The dump files of a run in `formats` (None: no `--dump`); continuing a checkpoint, at
/// its step and the number of frames up to it: those are checked, the ones after cut off.
pub fn open_dumps(
    dir: &Path,
    setup: &Setup,
    formats: &[DumpFormat],
    continue_at: Option<(u64, usize)>,
) -> Result<Option<Dumps>, Failure> {
    if formats.is_empty() {
        return Ok(None);
    }
    let tray = Tray {
        dimension: setup.dimension,
        w: setup.w,
        d_l: setup.d_l,
        d_s: setup.d_s,
    };
    Dumps::open(dir, tray, formats, setup.dt, continue_at).map(Some)
}

/// The series CSV: a new one with its header, or, continuing a checkpoint, the file cut
/// back to what the checkpoint covers (rows written after it are written again).
pub fn open_series(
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
    /// Write the run's events into the folder, up to its end; its outcome, or why it
    /// stopped. The series CSV is on the disk when it returns.
    pub fn write(&mut self, events: Events) -> Result<Outcome, Failure> {
        for event in events {
            match event? {
                Event::Placed { counts, report } => self.placed(counts, report.as_ref()),
                Event::Sample(sample) => self.sample(&sample)?,
                Event::Snapshot { t, particles } => self.snapshot(t, &particles)?,
                Event::Dump { step, t, particles } => self.dump(step, t, &particles)?,
                Event::Progress { step, end } => self.progress(step, end),
                Event::Checkpoint(saved) => self.checkpoint(*saved)?,
                Event::Stopped { signal, step } => return Err(self.stopped(signal, step)),
                Event::Finished(outcome) => {
                    self.series.sync()?;
                    return Ok(*outcome);
                }
            }
        }
        Err(Failure::Io("the run loop ended early".into()))
    }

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
        let entry = snapshots::write(self.dir, self.setup, self.formats, t, particles)?;
        self.snapshots.push(entry);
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
