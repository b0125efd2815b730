//! `checkpoint.bin`: what `shaketray run` saves into its folder every so often, so that
//! `--resume` continues a killed run bit-exactly.
//!
//! Format version 2, integers little-endian:
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `SHKCHECK` |
//! | 8 | 4 | format version (u32, 2) |
//! | 12 | 8 | a: bytes of the metadata (u64) |
//! | 20 | a | metadata, UTF-8 JSON (below) |
//! | ... | 8 | b: bytes of the kernel snapshot (u64) |
//! | ... | b | the kernel snapshot (`kernel/src/snapshot.rs`) |
//! | ... | 8 | c: bytes of the 1D meter state (u64; 0 in 2D) |
//! | ... | c | the meter state (`kernel/src/meter.rs`) |
//! | ... | 8 | d: bytes of the neighbour reference (u64) |
//! | ... | d | where the neighbour list was built: D u64 per particle (`System::neighbour_reference`) |
//! | end - 8 | 8 | FNV-1a 64 of every byte before it (u64) |
//!
//! The file is a frame of the kernel's (`shaketray_kernel::snapshot`: magic, version,
//! body, checksum), written with its `Writer` and read with its `open_frame`,
//! `check_seal` and `Reader`, as the kernel snapshot and the meter state inside it are.
//!
//! Version 1 is the same without the neighbour reference; it is still read (a run continued
//! from it rebuilds its neighbour list where the particles stand, so its neighbour-list
//! work counters differ from those of a run never stopped; nothing else does).
//!
//! The metadata holds the shaketray version and the run's arguments (setup, snapshot
//! times, image formats: a resume with other ones is refused), the step, the length and
//! FNV-1a hash of the series CSV written so far (a resume checks the file against both,
//! then cuts it to that length), the snapshots already written, and the loop's
//! accumulators. Every float whose bits matter is stored as its bit pattern (`*_bits`, a
//! u64), since JSON decimal text need not read back to the same bits.

use std::fs;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::Value;
use shaketray_kernel::snapshot::{check_seal, open_frame, Writer};
use shaketray_kernel::{PlacementReport, SnapshotError};

use crate::events::Saved;
use crate::failure::Failure;
use crate::files::{remove_if_present, temporary_prefix, write_atomic};
use crate::snapshots::SnapshotEntry;

/// The checkpoint's file name in a run folder.
pub const FILE: &str = "checkpoint.bin";
const MAGIC: &[u8; 8] = b"SHKCHECK";
const VERSION: u32 = 2;
/// The format without the neighbour reference, still read.
const VERSION_1: u32 = 1;
/// The frame's head: the magic and the version.
const HEAD: usize = 12;

/// A run's checkpoint: where the loop stands and what the run folder holds.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint {
    /// The shaketray version that wrote it.
    pub shaketray: String,
    /// The arguments the outputs depend on (see [`arguments`]).
    pub arguments: Value,
    pub saved: Saved,
    /// The series CSV written up to this step.
    pub series: SeriesMark,
    /// The snapshots written up to this step.
    pub snapshots: Vec<SnapshotEntry>,
}

/// How much of the series CSV a checkpoint covers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeriesMark {
    pub bytes: u64,
    pub fnv1a: u64,
}

/// The arguments a checkpoint must share with the run that continues it, as the JSON
/// value a checkpoint stores (the same text parsed back, so that two equal arguments
/// compare equal whatever JSON's float parsing does).
pub fn arguments(setup: &crate::setup::Setup, snapshots: &[f64], formats: &[String]) -> Value {
    let v = serde_json::json!({
        "setup": setup,
        "snapshots": snapshots,
        "format": formats,
    });
    serde_json::from_str(&v.to_string()).expect("JSON text of a JSON value")
}

/// The differences between the arguments a checkpoint was written with and the present
/// ones, as flags: `--t-end 3 (now 4)`.
pub fn differences(saved: &Value, now: &Value) -> Vec<String> {
    let mut out = Vec::new();
    let show = |v: Option<&Value>| match v {
        None | Some(Value::Null) => "unset".to_string(),
        Some(Value::Array(a)) => a
            .iter()
            .map(|x| x.to_string().trim_matches('"').to_string())
            .collect::<Vec<_>>()
            .join(","),
        Some(v) => v.to_string(),
    };
    let mut compare = |name: &str, a: Option<&Value>, b: Option<&Value>| {
        if a != b {
            let flag = match name {
                "dimension" => "dim".to_string(),
                n => n.replace('_', "-"),
            };
            out.push(format!("--{flag} {} (now {})", show(a), show(b)));
        }
    };
    let empty = serde_json::Map::new();
    let setup = |v: &'_ Value| v.get("setup").and_then(Value::as_object).cloned();
    let (sa, sb) = (
        setup(saved).unwrap_or_else(|| empty.clone()),
        setup(now).unwrap_or(empty),
    );
    let mut keys: Vec<&String> = sa.keys().chain(sb.keys()).collect();
    keys.sort();
    keys.dedup();
    for k in keys {
        compare(k, sa.get(k), sb.get(k));
    }
    for k in ["snapshots", "format"] {
        compare(k, saved.get(k), now.get(k));
    }
    out
}

/// The metadata section; floats whose bits matter as bit patterns.
#[derive(Serialize, Deserialize)]
struct Meta {
    shaketray: String,
    arguments: Value,
    step: u64,
    /// For people reading the file; not read back.
    t_s: f64,
    series: SeriesMark,
    snapshots_written: Vec<WrittenSnapshot>,
    next_snapshot: usize,
    phi_sum_bits: u64,
    phi_count: u64,
    phi_last_bits: Option<u64>,
    placement: Option<PlacementBits>,
    neighbour_builds: u64,
    neighbour_fallbacks: u64,
    deepest_overlap_seen_bits: u64,
    wall_time_s: f64,
}

#[derive(Serialize, Deserialize)]
struct WrittenSnapshot {
    t_bits: u64,
    csv: String,
    images: Vec<String>,
}

#[derive(Serialize, Deserialize)]
struct PlacementBits {
    fire_iterations: u32,
    max_overlap_bits: u64,
    max_overlap_fraction_bits: u64,
}

/// The file's bytes.
pub fn encode(c: &Checkpoint, dt: f64) -> Vec<u8> {
    let s = &c.saved;
    let meta = Meta {
        shaketray: c.shaketray.clone(),
        arguments: c.arguments.clone(),
        step: s.step,
        t_s: s.step as f64 * dt,
        series: c.series,
        snapshots_written: c
            .snapshots
            .iter()
            .map(|e| WrittenSnapshot {
                t_bits: e.t.to_bits(),
                csv: e.csv.clone(),
                images: e.images.clone(),
            })
            .collect(),
        next_snapshot: s.next_snapshot,
        phi_sum_bits: s.phi_sum.to_bits(),
        phi_count: s.phi_count,
        phi_last_bits: s.phi_last.map(f64::to_bits),
        placement: s.placement.map(|p| PlacementBits {
            fire_iterations: p.iterations,
            max_overlap_bits: p.max_overlap.to_bits(),
            max_overlap_fraction_bits: p.max_overlap_fraction.to_bits(),
        }),
        neighbour_builds: s.neighbour_builds,
        neighbour_fallbacks: s.neighbour_fallbacks,
        deepest_overlap_seen_bits: s.deepest_overlap_seen.to_bits(),
        wall_time_s: s.wall_time_s,
    };
    let meta = serde_json::to_vec(&meta).expect("serialisable");
    let sections = [&meta[..], &s.system[..], &s.meter[..], &s.neighbours[..]];
    let size = HEAD + sections.iter().map(|b| 8 + b.len()).sum::<usize>() + 8;
    let mut out = vec![0; size];
    let mut w = Writer::new(&mut out);
    w.begin(MAGIC, VERSION);
    for section in sections {
        w.put_u64(section.len() as u64);
        w.put(section);
    }
    let written = w
        .seal()
        .expect("the checkpoint's size is the sum of its parts");
    debug_assert_eq!(written, size);
    out
}

/// Read the file's bytes back; the error says what is wrong with them.
pub fn decode(buf: &[u8]) -> Result<Checkpoint, String> {
    let why = |e: SnapshotError| match e {
        SnapshotError::Truncated => "truncated".to_string(),
        SnapshotError::BadMagic => "not a shaketray checkpoint (bad magic)".into(),
        SnapshotError::Version { found, .. } => format!(
            "checkpoint format version {found}, this build reads versions {VERSION_1} and \
             {VERSION}"
        ),
        SnapshotError::Checksum => "checksum mismatch (truncated or corrupted)".into(),
        other => other.to_string(),
    };
    // At least the length words of the sections of version 1.
    let header = HEAD + 3 * 8;
    let opened = match open_frame(buf, MAGIC, VERSION, header) {
        Err(SnapshotError::Version {
            found: VERSION_1, ..
        }) => open_frame(buf, MAGIC, VERSION_1, header).map(|r| (r, VERSION_1)),
        r => r.map(|r| (r, VERSION)),
    };
    let (mut r, version) = opened.map_err(why)?;
    check_seal(buf, buf.len()).map_err(why)?;
    // The sections end where the checksum begins.
    let body = buf.len() - 8;
    let mut section = || -> Result<&[u8], String> {
        let len = r.u64().map_err(|_| "truncated")?;
        let fits = usize::try_from(len)
            .ok()
            .filter(|&l| l <= body.saturating_sub(r.position()));
        let len = fits.ok_or("a section runs past the end")?;
        r.bytes(len).map_err(why)
    };
    let meta = section()?;
    let system = section()?.to_vec();
    let meter = section()?.to_vec();
    let neighbours = if version == VERSION_1 {
        Vec::new()
    } else {
        section()?.to_vec()
    };
    if r.position() != body {
        return Err("bytes after the last section".into());
    }
    let m: Meta =
        serde_json::from_slice(meta).map_err(|e| format!("metadata is not valid: {e}"))?;
    Ok(Checkpoint {
        shaketray: m.shaketray,
        arguments: m.arguments,
        saved: Saved {
            step: m.step,
            system,
            meter,
            neighbours,
            next_snapshot: m.next_snapshot,
            phi_sum: f64::from_bits(m.phi_sum_bits),
            phi_count: m.phi_count,
            phi_last: m.phi_last_bits.map(f64::from_bits),
            placement: m.placement.map(|p| PlacementReport {
                iterations: p.fire_iterations,
                max_overlap: f64::from_bits(p.max_overlap_bits),
                max_overlap_fraction: f64::from_bits(p.max_overlap_fraction_bits),
            }),
            neighbour_builds: m.neighbour_builds,
            neighbour_fallbacks: m.neighbour_fallbacks,
            deepest_overlap_seen: f64::from_bits(m.deepest_overlap_seen_bits),
            wall_time_s: m.wall_time_s,
        },
        series: m.series,
        snapshots: m
            .snapshots_written
            .into_iter()
            .map(|w| SnapshotEntry {
                t: f64::from_bits(w.t_bits),
                csv: w.csv,
                images: w.images,
            })
            .collect(),
    })
}

pub fn path(dir: &Path) -> PathBuf {
    dir.join(FILE)
}

/// Write the checkpoint atomically (a temporary file beside it, fsync, rename) and make
/// the rename durable (fsync of the folder).
pub fn write(dir: &Path, c: &Checkpoint, dt: f64) -> Result<(), Failure> {
    write_atomic(&path(dir), &encode(c, dt))?;
    // The rename itself reaches the disk with the folder (best effort where a folder
    // cannot be opened as a file).
    if let Ok(d) = fs::File::open(dir) {
        let _ = d.sync_all();
    }
    Ok(())
}

/// The folder's checkpoint: None when there is none; an error naming the file when it
/// cannot be read or decoded.
pub fn read(dir: &Path) -> Result<Option<Checkpoint>, Failure> {
    let p = path(dir);
    match fs::read(&p) {
        Ok(bytes) => decode(&bytes)
            .map(Some)
            .map_err(|why| Failure::Io(format!("{}: {why}", p.display()))),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(e) => Err(Failure::Io(format!("cannot read {}: {e}", p.display()))),
    }
}

/// Remove the checkpoint and any temporary file a killed writer left beside it.
pub fn remove(dir: &Path) -> Result<(), Failure> {
    remove_stale_temporaries(dir);
    remove_if_present(&path(dir))
}

/// Temporary checkpoint files of writers that were killed before their rename.
pub fn remove_stale_temporaries(dir: &Path) {
    let prefix = temporary_prefix(FILE);
    if let Ok(entries) = fs::read_dir(dir) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = fs::remove_file(e.path());
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::setup::Setup;
    use shaketray_kernel::hash::Fnv1a;

    fn sample() -> Checkpoint {
        Checkpoint {
            shaketray: "0.1.0".into(),
            arguments: arguments(&Setup::paper(2), &[0.0, 0.1 + 0.2], &["png".into()]),
            saved: Saved {
                step: 1234,
                system: (0..200).map(|i| i as u8).collect(),
                meter: vec![7; 76],
                neighbours: (0..64).map(|i| (3 * i) as u8).collect(),
                next_snapshot: 1,
                phi_sum: 0.1 + 0.2,
                phi_count: 3,
                phi_last: Some(-1.0 / 3.0),
                placement: Some(PlacementReport {
                    iterations: 17,
                    max_overlap: 1.0 / 7.0,
                    max_overlap_fraction: 2e-3 / 3.0,
                }),
                neighbour_builds: 9,
                neighbour_fallbacks: 0,
                deepest_overlap_seen: 1e-3 / 3.0,
                wall_time_s: 1.5,
            },
            series: SeriesMark {
                bytes: 345,
                fnv1a: 0xdead_beef,
            },
            snapshots: vec![SnapshotEntry {
                t: 0.1 + 0.2,
                csv: "snapshots/t0000.3.csv".into(),
                images: vec!["snapshots/t0000.3.png".into()],
            }],
        }
    }

    #[test]
    fn a_checkpoint_reads_back_bit_exactly() {
        let c = sample();
        let bytes = encode(&c, 1e-4);
        let back = decode(&bytes).unwrap();
        assert_eq!(back, c);
        assert_eq!(back.saved.phi_sum.to_bits(), c.saved.phi_sum.to_bits());
        assert_eq!(encode(&back, 1e-4), bytes, "canonical");
    }

    /// The bytes are those of the table in the module docs, assembled here by hand.
    #[test]
    fn the_bytes_are_the_documented_layout() {
        let c = sample();
        let bytes = encode(&c, 1e-4);
        let mut expected = b"SHKCHECK".to_vec();
        expected.extend_from_slice(&2u32.to_le_bytes());
        let meta_len = u64::from_le_bytes(bytes[12..20].try_into().unwrap()) as usize;
        let meta = bytes[20..20 + meta_len].to_vec();
        let s = &c.saved;
        for section in [&meta, &s.system, &s.meter, &s.neighbours] {
            expected.extend_from_slice(&(section.len() as u64).to_le_bytes());
            expected.extend_from_slice(section);
        }
        let mut h = Fnv1a::new();
        h.bytes(&expected);
        expected.extend_from_slice(&h.finish().to_le_bytes());
        assert_eq!(bytes, expected);
        let m: serde_json::Value = serde_json::from_slice(&meta).unwrap();
        assert_eq!(m["step"], 1234);
        assert_eq!(m["phi_sum_bits"], (0.1f64 + 0.2).to_bits());
    }

    /// A checkpoint of format version 1 (no neighbour reference) still reads.
    #[test]
    fn a_version_1_checkpoint_reads_without_the_neighbour_reference() {
        let mut c = sample();
        c.saved.neighbours.clear();
        let v2 = encode(&c, 1e-4);
        // Version 1: the same bytes without the last (empty) section, sealed again.
        let mut v1 = v2[..v2.len() - 16].to_vec();
        v1[8..12].copy_from_slice(&1u32.to_le_bytes());
        let mut h = Fnv1a::new();
        h.bytes(&v1);
        v1.extend_from_slice(&h.finish().to_le_bytes());
        assert_eq!(decode(&v1).unwrap(), c);
        // A version 2 file cut after its meter section is not one of version 1.
        let mut cut = v2[..v2.len() - 16].to_vec();
        let mut h = Fnv1a::new();
        h.bytes(&cut);
        cut.extend_from_slice(&h.finish().to_le_bytes());
        assert!(decode(&cut).is_err());
    }

    #[test]
    fn damaged_checkpoints_are_refused() {
        let bytes = encode(&sample(), 1e-4);
        for cut in [0, 7, 12, 40, bytes.len() - 1] {
            assert!(decode(&bytes[..cut]).is_err(), "cut at {cut}");
        }
        for at in (0..bytes.len()).step_by(7) {
            let mut b = bytes.clone();
            b[at] ^= 0x10;
            assert!(decode(&b).is_err(), "flip at {at}");
        }
        let mut b = bytes.clone();
        b[8] = 3;
        assert!(decode(&b).unwrap_err().contains("version 3"));
        let mut b = bytes.clone();
        b[100] ^= 1;
        assert!(decode(&b).unwrap_err().contains("checksum"));
    }

    #[test]
    fn differences_name_the_flags() {
        let mut other = Setup::paper(2);
        other.t_end = 3.0;
        other.dimension = 1;
        let a = arguments(&Setup::paper(2), &[0.0], &["png".into()]);
        let b = arguments(&other, &[0.0, 1.0], &["png".into()]);
        assert_eq!(
            differences(&a, &b),
            [
                "--dim 2 (now 1)",
                "--t-end 200.0 (now 3.0)",
                "--snapshots 0.0 (now 0.0,1.0)"
            ]
        );
        assert!(differences(&a, &a).is_empty());
    }
}
