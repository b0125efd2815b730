//! Inputs the fuzz targets of `kernel/fuzz/` found (or that cover a finding), replayed
//! through the same invariant code as the targets, so they run without cargo-fuzz.
//!
//! Each file under `kernel/tests/fuzz_regressions/<target>/` is one input for that target; see
//! `kernel/fuzz/README.md` for the targets, the invariants and the findings.

#[allow(dead_code, clippy::needless_range_loop)]
mod invariants {
    include!("../fuzz/invariants.rs");
}

#[test]
fn snapshot_decode() {
    fuzz_bytes::replay(
        env!("CARGO_MANIFEST_DIR"),
        "snapshot_decode",
        invariants::snapshot_decode,
    );
}

#[test]
fn params_validate() {
    fuzz_bytes::replay(
        env!("CARGO_MANIFEST_DIR"),
        "params_validate",
        invariants::params_validate,
    );
}

#[test]
fn explicit_state() {
    fuzz_bytes::replay(
        env!("CARGO_MANIFEST_DIR"),
        "explicit_state",
        invariants::explicit_state,
    );
}

#[test]
fn step_small() {
    fuzz_bytes::replay(
        env!("CARGO_MANIFEST_DIR"),
        "step_small",
        invariants::step_small,
    );
}
