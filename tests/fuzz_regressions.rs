//! Inputs the fuzz targets of `kernel/fuzz/` found (or that cover a finding), replayed
//! through the same invariant code as the targets, so they run without cargo-fuzz.
//!
//! Each file under `tests/fuzz_regressions/<target>/` is one input for that target; see
//! `kernel/fuzz/README.md` for the targets, the invariants and the findings.

#[allow(dead_code, clippy::needless_range_loop)]
mod invariants {
    include!("../kernel/fuzz/invariants.rs");
}

use std::path::PathBuf;

fn replay(target: &str, check: fn(&[u8])) {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fuzz_regressions")
        .join(target);
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| {
            path.is_file() && !path.file_name().unwrap().to_string_lossy().starts_with('.')
        })
        .collect();
    inputs.sort();
    // Trivial inputs first: every target must take them.
    for trivial in [&[][..], &[0; 64][..], &[0xff; 64][..]] {
        check(trivial);
    }
    for path in inputs {
        let data = std::fs::read(&path).unwrap();
        eprintln!("{target}: {}", path.display());
        check(&data);
    }
}

#[test]
fn snapshot_decode() {
    replay("snapshot_decode", invariants::snapshot_decode);
}

#[test]
fn params_validate() {
    replay("params_validate", invariants::params_validate);
}

#[test]
fn explicit_state() {
    replay("explicit_state", invariants::explicit_state);
}

#[test]
fn step_small() {
    replay("step_small", invariants::step_small);
}
