//! Inputs the C ABI fuzz target (`kernel/fuzz/fuzz_targets/c_abi.rs`) found, or that
//! cover a finding, replayed through the same program and checks (`kernel/fuzz/c_abi.rs`),
//! so they run in `cargo test` without cargo-fuzz.
//!
//! Each file under `ffi/tests/fuzz_regressions/c_abi/` is one input; see
//! `kernel/fuzz/README.md` for the target, its invariants and the findings.

#[allow(dead_code, clippy::needless_range_loop)]
mod c_abi {
    include!("../../kernel/fuzz/c_abi.rs");
}

use std::path::PathBuf;

#[test]
fn c_abi() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fuzz_regressions/c_abi");
    let mut inputs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .map(|entry| entry.unwrap().path())
        .filter(|path| {
            path.is_file() && !path.file_name().unwrap().to_string_lossy().starts_with('.')
        })
        .collect();
    inputs.sort();
    // Trivial inputs first: the target must take them.
    for trivial in [&[][..], &[0; 64][..], &[0xff; 64][..]] {
        c_abi::c_abi(trivial);
    }
    for path in inputs {
        let data = std::fs::read(&path).unwrap();
        eprintln!("c_abi: {}", path.display());
        c_abi::c_abi(&data);
    }
}
