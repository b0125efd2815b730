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

include!("../../kernel/fuzz/replay.rs");

#[test]
fn c_abi() {
    replay("c_abi", c_abi::c_abi);
}
