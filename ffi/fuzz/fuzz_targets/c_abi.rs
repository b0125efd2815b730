#![no_main]

use libfuzzer_sys::fuzz_target;

#[allow(dead_code, clippy::needless_range_loop)]
mod c_abi {
    include!("../c_abi.rs");
}

fuzz_target!(|data: &[u8]| c_abi::c_abi(data));
