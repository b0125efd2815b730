//! `System::new()` is all zero bytes, which `new_boxed` relies on.

use super::System;
use core::mem::{offset_of, size_of, size_of_val};

fn nonzero_fields<const D: usize, const N: usize, const G: usize, const P: usize>(
) -> heapless::Vec<&'static str, 32> {
    extern crate std;
    let sys = std::boxed::Box::new(System::<D, N, G, P>::new());
    let base = (&*sys as *const System<D, N, G, P>).cast::<u8>();
    let mut nonzero = heapless::Vec::new();
    let mut covered = 0;
    macro_rules! check {
        ($($field:ident),* $(,)?) => {$(
            let (at, len) = (offset_of!(System<D, N, G, P>, $field), size_of_val(&sys.$field));
            // SAFETY: `at..at + len` are the bytes of the initialised field `$field` of
            // the live value behind `base`; the nested types (`Params`, `Torus`,
            // `PairLaw`, `Neighbours` and `Counters` of even capacities) hold only
            // 8-byte values and arrays of u32 in pairs, so no padding within them.
            let bytes = unsafe { core::slice::from_raw_parts(base.add(at), len) };
            covered += len;
            if bytes.iter().any(|&b| b != 0) {
                nonzero.push(stringify!($field)).unwrap();
            }
        )*};
    }
    check!(
        params,
        torus,
        laws,
        max_reach,
        half_dt_over_mass,
        skin,
        skin_setting,
        overlap_limit,
        max_move,
        drift_shift,
        dt_per_quantum,
        quantum_cm,
        len,
        step,
        ready,
        species,
        pos,
        vel,
        force,
        nbr,
        counters,
    );
    // Every field is listed: they leave less than a word of padding after each of the
    // three small ones (`drift_shift`, `ready`, `species`), so a field left off shows.
    let size = size_of::<System<D, N, G, P>>();
    assert!(
        size - covered < 24,
        "{} of {size} bytes in no listed field",
        size - covered
    );
    nonzero
}

#[test]
fn every_field_of_the_empty_system_is_zero_bytes() {
    assert_eq!(nonzero_fields::<2, 64, 64, 384>(), [] as [&str; 0]);
    assert_eq!(nonzero_fields::<1, 64, 64, 384>(), [] as [&str; 0]);
    assert_eq!(nonzero_fields::<2, 8, 8, 8>(), [] as [&str; 0]);
}
