//! Shared helpers for the integration tests.
#![allow(dead_code)]

use shaketray_kernel::{Params, PlacementOptions, System};

/// Capacity for the paper's whole grid (up to ~6,600 particles at W = 40).
pub type Paper2D = System<2, 8192, 8192, 49152>;
/// A small 2D system for property tests.
pub type Small2D = System<2, 512, 1024, 3072>;
/// The 1D line.
pub type Line = System<1, 256, 256, 1536>;

/// The paper's default case (rho_L, rho_S) = (0.30, 0.25), W = 40, from `seed`.
pub fn paper_default(seed: u64) -> Box<Paper2D> {
    let params = Params::paper_2d();
    let counts = params.counts_for_area_fractions(0.30, 0.25).unwrap();
    let mut sys = Paper2D::new_boxed();
    sys.init_random(&params, counts, seed, &PlacementOptions::default())
        .unwrap();
    sys
}

/// The one golden file, parsed: `key = value` lines, `#` comments.
pub fn golden(key: &str) -> String {
    let text = include_str!("../../../tests/golden/values.txt");
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('#') || line.is_empty() {
            continue;
        }
        if let Some((k, v)) = line.split_once('=') {
            if k.trim() == key {
                return v.trim().to_string();
            }
        }
    }
    panic!("golden value {key} missing from tests/golden/values.txt");
}
