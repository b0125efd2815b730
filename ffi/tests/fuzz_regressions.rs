//! Inputs the C ABI fuzz target (`ffi/fuzz/fuzz_targets/c_abi.rs`) found, or that cover a
//! finding, replayed through the same program and checks (`ffi/fuzz/c_abi.rs`), so they run
//! in `cargo test` without cargo-fuzz.
//!
//! Each file under `ffi/tests/fuzz_regressions/c_abi/` is one input; see
//! `ffi/fuzz/README.md` for the target, its invariants and the findings.

#[allow(dead_code, clippy::needless_range_loop)]
mod c_abi {
    include!("../fuzz/c_abi.rs");
}

#[test]
fn c_abi() {
    fuzz_bytes::replay(env!("CARGO_MANIFEST_DIR"), "c_abi", c_abi::c_abi);
}
