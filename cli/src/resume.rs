//! What `run --resume` checks before it changes anything in the folder: a finished run of
//! the same setup, the checkpoint's version and arguments, the snapshot files it lists, and
//! that the series CSV still starts with the bytes it covers.

use std::fs;
use std::io::Read;
use std::path::Path;

use serde_json::Value;
use shaketray_kernel::hash::Fnv1a;

use crate::checkpoint::{self, Checkpoint, SeriesMark};
use crate::failure::Failure;
use crate::files::read_json;
use crate::setup::Setup;
use crate::snapshots::SnapshotEntry;
use crate::summary::{RunSummary, SUMMARY};

/// The part of the series CSV a checkpoint covers, checked: its length, and the hasher
/// that has read it (to go on hashing what follows).
pub struct SeriesPrefix {
    pub bytes: u64,
    pub hash: Fnv1a,
}

/// The summary of a finished run of `setup` in `dir`; refused if it is another run's.
pub fn finished(dir: &Path, setup: &Setup) -> Result<Option<RunSummary>, Failure> {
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
pub fn check_arguments(c: &Checkpoint, now: &Value, path: &Path) -> Result<(), Failure> {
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
pub fn check_snapshot_files(dir: &Path, snapshots: &[SnapshotEntry]) -> Result<(), Failure> {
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
pub fn series_prefix(path: &Path, mark: &SeriesMark) -> Result<SeriesPrefix, Failure> {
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
