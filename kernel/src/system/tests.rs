//! Unit tests of the system container: the drift quantum and the documented memory size.

use super::System;
use crate::torus::DRIFT_LIMIT;

#[test]
fn drift_quantum_keeps_the_largest_move_exact() {
    let mut params = crate::Params::paper_2d();
    for w in [4.0, 10.0, 40.0, 240.0, 4000.0] {
        params.box_size = w;
        let mut sys = System::<2, 64, 64, 384>::new();
        let state = crate::ExplicitState {
            species: &[crate::Species::Small.code()],
            positions: &[[0.5 * w, 0.5 * w]],
            velocities: &[[0.0, 0.0]],
            step: 0,
        };
        sys.init_explicit(&params, &state).unwrap();
        // The largest move in quanta fits the rounding's exact range, and no coarser
        // quantum is used than needed.
        assert!(sys.max_move < DRIFT_LIMIT, "W = {w}");
        if sys.drift_shift > 0 {
            assert!(2.0 * sys.max_move >= DRIFT_LIMIT - 2.0, "W = {w}");
        }
    }
}

#[test]
fn memory_per_particle_is_as_documented() {
    fn check<const D: usize, const N: usize, const G: usize, const P: usize>() {
        let size = core::mem::size_of::<System<D, N, G, P>>();
        let arrays = (32 * D + 9) * N + 4 * G + 8 * P;
        assert!(
            size >= arrays && size <= arrays + 512,
            "D = {D}: {size} vs {arrays}"
        );
    }
    check::<2, 1024, 1024, 8192>();
    check::<2, 4096, 2048, 32768>();
    check::<1, 256, 256, 2048>();
}
