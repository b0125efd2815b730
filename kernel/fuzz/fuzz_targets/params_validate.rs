#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code, clippy::needless_range_loop)]
mod invariants {
    include!("../invariants.rs");
}

fuzz_target!(|data: &[u8]| invariants::params_validate(data));
