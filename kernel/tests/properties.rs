//! Property tests: conservation laws, exact symmetries, determinism, validation.

mod common;
use common::Small2D;
use proptest::prelude::*;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::{Counts, ExplicitState, Params, PlacementOptions, Species, System};

/// A small, dense 2D system in a W = 8 box with random velocities.
fn small_system(
    params: &Params,
    large: usize,
    small: usize,
    seed: u64,
    speed: f64,
) -> Box<Small2D> {
    let mut sys = Small2D::new_boxed();
    sys.init_random(
        params,
        Counts { large, small },
        seed,
        &PlacementOptions::default(),
    )
    .unwrap();
    let mut rng = shaketray_kernel::rng::SplitMix64::new(seed ^ 0x5eed);
    let mut unit = || rng.next_unit() * 2.0 - 1.0;
    let species: Vec<Species> = (0..sys.len()).map(|i| sys.species(i).unwrap()).collect();
    let positions: Vec<[f64; 2]> = (0..sys.len()).map(|i| sys.position(i).unwrap()).collect();
    let velocities: Vec<[f64; 2]> = (0..sys.len())
        .map(|_| [speed * unit(), speed * unit()])
        .collect();
    let mut out = Small2D::new_boxed();
    out.init_explicit(
        params,
        &ExplicitState {
            species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
            positions: &positions,
            velocities: &velocities,
            step: 0,
        },
    )
    .unwrap();
    out
}

fn small_box_params() -> Params {
    let mut p = Params::paper_2d();
    p.box_size = 8.0;
    p
}

/// Rewrite a snapshot's particles with `edit(coordinates, velocity, force)` and re-seal it.
fn edit_snapshot(
    buf: &mut [u8],
    n: usize,
    mut edit: impl FnMut(&mut [u64; 2], &mut [f64; 2], &mut [f64; 2]),
) {
    let base = 168 + n;
    for i in 0..n {
        let word = |k: usize| base + 8 * k;
        let read = |buf: &[u8], at: usize| u64::from_le_bytes(buf[at..at + 8].try_into().unwrap());
        let mut q = [read(buf, word(2 * i)), read(buf, word(2 * i + 1))];
        let mut v = [
            f64::from_bits(read(buf, word(2 * n + 2 * i))),
            f64::from_bits(read(buf, word(2 * n + 2 * i + 1))),
        ];
        let mut f = [
            f64::from_bits(read(buf, word(4 * n + 2 * i))),
            f64::from_bits(read(buf, word(4 * n + 2 * i + 1))),
        ];
        edit(&mut q, &mut v, &mut f);
        for (k, bits) in [
            (2 * i, q[0]),
            (2 * i + 1, q[1]),
            (2 * n + 2 * i, v[0].to_bits()),
            (2 * n + 2 * i + 1, v[1].to_bits()),
            (4 * n + 2 * i, f[0].to_bits()),
            (4 * n + 2 * i + 1, f[1].to_bits()),
        ] {
            buf[word(k)..word(k) + 8].copy_from_slice(&bits.to_le_bytes());
        }
    }
    let end = buf.len() - 8;
    let mut h = Fnv1a::new();
    h.bytes(&buf[..end]);
    let sum = h.finish().to_le_bytes();
    buf[end..].copy_from_slice(&sum);
}

fn snapshot(sys: &Small2D) -> Vec<u8> {
    let mut buf = vec![0; sys.snapshot_size()];
    sys.write_snapshot(&mut buf).unwrap();
    buf
}

/// Every read of a system, as a caller might make them after a step failed: none may
/// panic, and the system answers NotReady to stepping and writing a snapshot.
fn read_everything<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
) {
    assert!(!sys.is_ready());
    let n = sys.len();
    assert_eq!(sys.is_empty(), n == 0);
    let _ = (
        sys.step_count(),
        sys.time(),
        sys.params(),
        sys.torus(),
        sys.counters(),
    );
    for i in 0..n {
        let _ = (
            sys.species(i).unwrap(),
            sys.position(i).unwrap(),
            sys.velocity(i).unwrap(),
        );
    }
    let _ = (
        sys.species_codes(),
        sys.coordinates(),
        sys.velocities(),
        sys.forces(),
    );
    let _ = (
        sys.counts(),
        sys.kinetic_energy(),
        sys.momentum(),
        sys.state_hash(),
    );
    assert!(!sys.elastic_energy().is_nan() || sys.forces().iter().flatten().any(|f| f.is_nan()));
    let _ = (
        sys.neighbour_skin(),
        sys.overlap_limit(),
        sys.snapshot_size(),
    );
    let _ = (
        sys.order_parameter(8, &mut [0; 256]),
        sys.order_parameter(1, &mut [0; 4]),
        sys.large_spacing(),
    );
    let mut buf = vec![0; sys.snapshot_size()];
    assert_eq!(
        sys.write_snapshot(&mut buf),
        Err(shaketray_kernel::Error::NotReady)
    );
    assert_eq!(sys.step(1), Err(shaketray_kernel::Error::NotReady));
}

/// `k` S particles on a ring of radius `r` around (20, 20) in a 40 cm box, all moving
/// at `v` towards its centre: they meet at once, so a tiny pair storage overflows.
/// Also when loading that state failed (then the system is empty).
fn converging_ring<const P: usize>(k: usize, r: f64, v: f64) -> (Box<System<2, 16, 16, P>>, bool) {
    let p = Params::paper_2d();
    let mut sys = <System<2, 16, 16, P>>::new_boxed();
    let species = vec![Species::Small; k];
    let (mut x, mut vel) = (vec![], vec![]);
    for i in 0..k {
        let a = i as f64 * core::f64::consts::TAU / k as f64;
        x.push([20.0 + r * a.cos(), 20.0 + r * a.sin()]);
        vel.push([-v * a.cos(), -v * a.sin()]);
    }
    let state = ExplicitState {
        species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
        positions: &x,
        velocities: &vel,
        step: 0,
    };
    let loaded = sys.init_explicit(&p, &state).is_ok();
    (sys, loaded)
}

#[test]
fn a_step_that_overflows_the_pair_storage_leaves_every_accessor_safe() {
    // Six particles meeting at once: six touching pairs, three slots of pair storage. The
    // failed build used to leave its rows half written, and elastic_energy() sliced a row
    // whose start lay past its end.
    let (mut sys, loaded) = converging_ring::<4>(6, 1.5, 100.0);
    assert!(loaded);
    let err = (0..2000)
        .find_map(|_| sys.step(1).err())
        .expect("no failure");
    assert!(
        matches!(err, shaketray_kernel::Error::Crowded { .. }),
        "{err}"
    );
    read_everything(&mut *sys);
    // The same system takes a new state and steps on.
    let p = Params::paper_2d();
    sys.init_random(
        &p,
        Counts { large: 1, small: 2 },
        1,
        &PlacementOptions::default(),
    )
    .unwrap();
    sys.step(10).unwrap();
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Any failing step (pair storage overflow, deep overlap, runaway, non-finite), then
    /// every accessor: none panics.
    #[test]
    fn a_failing_step_then_every_accessor(k in 2usize..16, r in 0.3f64..3.0, v in 20.0f64..700.0, tiny in any::<bool>()) {
        let fail = |sys: &mut dyn FnMut(u64) -> Option<shaketray_kernel::Error>| {
            (0..3000u64).find_map(sys)
        };
        if tiny {
            let (mut sys, loaded) = converging_ring::<4>(k, r, v);
            if !loaded || fail(&mut |_| sys.step(1).err()).is_some() {
                read_everything(&mut *sys);
            }
        } else {
            let (mut sys, loaded) = converging_ring::<96>(k, r, v);
            if !loaded || fail(&mut |_| sys.step(7).err()).is_some() {
                read_everything(&mut *sys);
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    #[test]
    fn momentum_is_conserved_without_tray_friction(seed in any::<u64>(), large in 2usize..20, small in 10usize..120) {
        let mut p = small_box_params();
        p.species[0].tray_friction = 0.0;
        p.species[1].tray_friction = 0.0;
        let mut sys = small_system(&p, large, small, seed, 20.0);
        let before = sys.momentum();
        sys.step(2000).unwrap();
        let after = sys.momentum();
        // Total |p| ~ 1 g cm/s; the pair forces cancel exactly in pairs, so only the
        // rounding of the per-particle sums remains.
        for a in 0..2 {
            prop_assert!((after[a] - before[a]).abs() < 1e-11, "axis {}: {} -> {}", a, before[a], after[a]);
        }
    }

    #[test]
    fn energy_drifts_less_than_1e_4_when_elastic(seed in any::<u64>(), large in 2usize..20, small in 10usize..120) {
        let mut p = small_box_params();
        p.species[0].tray_friction = 0.0;
        p.species[1].tray_friction = 0.0;
        p.restitution = [[1.0; 2]; 2];
        // Velocity Verlet's energy error scales as dt^2: at the default dt = 1e-4 this
        // system shows relative errors up to ~2e-4 (seed 681971805344679746, 12 L + 70 S:
        // -2.03e-4), so the 1e-4 bound is checked at dt = 2.5e-5 (140 steps per S-S contact).
        p.dt = 2.5e-5;
        // 5 cm/s keeps the undamped contacts well short of the smaller radius.
        let mut sys = small_system(&p, large, small, seed, 5.0);
        let e0 = sys.kinetic_energy() + sys.elastic_energy();
        sys.step(10_000).unwrap();
        let e1 = sys.kinetic_energy() + sys.elastic_energy();
        prop_assert!(((e1 - e0) / e0).abs() < 1e-4, "E {} -> {} ({:e})", e0, e1, (e1 - e0) / e0);
    }

    #[test]
    fn translation_is_bit_exact(seed in any::<u64>(), shift in any::<[u64; 2]>(), large in 2usize..20, small in 10usize..120) {
        let p = small_box_params();
        let mut a = small_system(&p, large, small, seed, 30.0);
        let mut buf = snapshot(&a);
        let n = a.len();
        edit_snapshot(&mut buf, n, |q, _, _| {
            q[0] = q[0].wrapping_add(shift[0]);
            q[1] = q[1].wrapping_add(shift[1]);
        });
        let mut b = Small2D::new_boxed();
        b.restore_snapshot(&buf).unwrap();
        a.step(1500).unwrap();
        b.step(1500).unwrap();
        for i in 0..n {
            let (qa, qb) = (a.coordinates()[i], b.coordinates()[i]);
            prop_assert_eq!([qa[0].wrapping_add(shift[0]), qa[1].wrapping_add(shift[1])], qb);
            prop_assert_eq!(a.velocities()[i].map(f64::to_bits), b.velocities()[i].map(f64::to_bits));
        }
    }

    #[test]
    fn mirroring_y_is_bit_exact(seed in any::<u64>(), large in 2usize..20, small in 10usize..120) {
        let p = small_box_params();
        let mut a = small_system(&p, large, small, seed, 30.0);
        let mut buf = snapshot(&a);
        let n = a.len();
        edit_snapshot(&mut buf, n, |q, v, f| {
            q[1] = q[1].wrapping_neg();
            v[1] = -v[1];
            f[1] = -f[1];
        });
        let mut b = Small2D::new_boxed();
        b.restore_snapshot(&buf).unwrap();
        a.step(1500).unwrap();
        b.step(1500).unwrap();
        for i in 0..n {
            let (qa, qb) = (a.coordinates()[i], b.coordinates()[i]);
            prop_assert_eq!([qa[0], qa[1].wrapping_neg()], qb);
            let (va, vb) = (a.velocities()[i], b.velocities()[i]);
            prop_assert_eq!([va[0].to_bits(), (-va[1]).to_bits()], [vb[0].to_bits(), vb[1].to_bits()]);
        }
    }

    #[test]
    fn neighbour_skin_and_pair_storage_do_not_change_results(seed in any::<u64>(), large in 2usize..20, small in 10usize..120) {
        // The neighbour list and the near list are only supersets of the contacts: a tiny
        // skin (rebuilt nearly every step), a huge one, and pair storage too small for the
        // near list (the whole list serves) or even for the list (exact lists) must all give
        // the bits of the default.
        let p = small_box_params();
        let base = small_system(&p, large, small, seed, 30.0);
        let buf = snapshot(&base);
        let run = |skin: Option<f64>| {
            let mut s = Small2D::new_boxed();
            s.restore_snapshot(&buf).unwrap();
            if let Some(skin) = skin {
                s.set_neighbour_skin(skin).unwrap();
            }
            s.step(600).unwrap();
            s.state_hash()
        };
        let expected = run(None);
        prop_assert_eq!(run(Some(1e-3)), expected);
        // The largest skin the box allows (a larger one is refused: SkinTooLarge).
        prop_assert_eq!(run(Some(p.max_neighbour_skin())), expected);
        let mut tight = <System<2, 512, 1024, 300>>::new_boxed();
        tight.restore_snapshot(&buf).unwrap();
        tight.step(600).unwrap();
        prop_assert_eq!(tight.state_hash(), expected);
    }

    #[test]
    fn the_same_seed_gives_the_same_hash(seed in any::<u64>(), large in 0usize..30, small in 0usize..150) {
        let p = small_box_params();
        let run = |s: u64| {
            let mut sys = Small2D::new_boxed();
            sys.init_random(&p, Counts { large, small }, s, &PlacementOptions::default()).unwrap();
            sys.step(200).unwrap();
            sys.state_hash()
        };
        let h = run(seed);
        prop_assert_eq!(h, run(seed));
        if large + small > 1 {
            prop_assert_ne!(h, run(seed.wrapping_add(1)));
        }
    }

    #[test]
    fn invalid_parameters_are_always_rejected(field in 0usize..14, bad in prop_oneof![
        Just(f64::NAN), Just(f64::INFINITY), Just(f64::NEG_INFINITY), Just(-1.0), Just(0.0), -1e6f64..-1e-12
    ]) {
        let mut p = Params::paper_2d();
        // Amplitude, frequency and the frictions may be 0; they are rejected only when
        // negative or not finite.
        let zero_ok = matches!(field, 3 | 4 | 7 | 10);
        if zero_ok && bad == 0.0 {
            return Ok(());
        }
        {
            let [l, s] = &mut p.species;
            let slot: &mut f64 = match field {
                0 => &mut p.box_size,
                1 => &mut p.dt,
                2 => &mut p.stiffness,
                3 => &mut p.amplitude,
                4 => &mut p.frequency,
                5 => &mut l.mass,
                6 => &mut l.diameter,
                7 => &mut l.tray_friction,
                8 => &mut s.mass,
                9 => &mut s.diameter,
                10 => &mut s.tray_friction,
                11 => &mut p.restitution[0][0],
                12 => &mut p.restitution[1][1],
                _ => &mut p.restitution[0][1],
            };
            *slot = bad;
        }
        prop_assert!(p.validate().is_err(), "field {} = {} accepted", field, bad);
        let mut sys = Small2D::new_boxed();
        let two = Counts { large: 1, small: 1 };
        let refused = sys.init_random(&p, two, 1, &PlacementOptions::default()).is_err();
        prop_assert!(refused);
        prop_assert!(!sys.is_ready());
    }

    #[test]
    fn restitution_above_one_is_rejected(e in 1.0f64..10.0, which in 0usize..3) {
        prop_assume!(e > 1.0);
        let mut p = Params::paper_2d();
        match which {
            0 => p.restitution[0][0] = e,
            1 => p.restitution[1][1] = e,
            _ => { p.restitution[0][1] = e; p.restitution[1][0] = e; }
        }
        prop_assert!(p.validate().is_err());
    }
}
