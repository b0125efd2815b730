//! The velocity floor (MODEL.md section 6, `shaketray_kernel::VELOCITY_FLOOR`): the step
//! never stores, and so never computes on, a subnormal velocity or force, on any target and
//! without FPU modes; and the rule is void for anything observable.

mod common;
use common::Small2D;
use proptest::prelude::*;
use shaketray_kernel::{ExplicitState, Params, Species, System, VELOCITY_FLOOR};

type One = System<2, 8, 16, 64>;

/// Panics naming the first velocity, force or drift product (v dt) that is subnormal, and
/// any velocity stored as -0 (the floor stores +0).
fn assert_normal<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
    when: &str,
) {
    let dt = sys.params().dt;
    for (i, (v, f)) in sys.velocities().iter().zip(sys.forces()).enumerate() {
        for a in 0..D {
            assert!(!v[a].is_subnormal(), "{when}: v[{i}][{a}] = {:e}", v[a]);
            assert!(
                !(v[a] == 0.0 && v[a].is_sign_negative()),
                "{when}: v[{i}][{a}] = -0"
            );
            assert!(!f[a].is_subnormal(), "{when}: F[{i}][{a}] = {:e}", f[a]);
            let drift = v[a] * dt;
            assert!(!drift.is_subnormal(), "{when}: v[{i}][{a}] dt = {drift:e}");
        }
    }
}

/// A 2D layout of 12 particles on W = 40: six L-S pairs, each in contact, far apart.
fn layout() -> (Params, Vec<Species>, Vec<[f64; 2]>) {
    let params = Params::paper_2d();
    let species = [Species::Large, Species::Small]
        .iter()
        .cycle()
        .take(12)
        .copied()
        .collect();
    let positions = (0..12)
        .map(|i| {
            // 0.74 cm apart: an L-S pair touches below 0.75.
            let pair = (i / 2) as f64;
            [3.0 + 6.0 * pair + 0.74 * (i % 2) as f64, 5.0 + 5.0 * pair]
        })
        .collect();
    (params, species, positions)
}

fn load(velocities: &[[f64; 2]; 12]) -> Box<Small2D> {
    let (params, species, positions) = layout();
    let mut sys = Small2D::new_boxed();
    sys.init_explicit(
        &params,
        &ExplicitState {
            species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
            positions: &positions,
            velocities,
            step: 0,
        },
    )
    .unwrap();
    sys
}

/// `v` with every component below the floor replaced by +0.
fn floored(v: &[[f64; 2]; 12]) -> [[f64; 2]; 12] {
    let mut out = *v;
    for c in out.iter_mut().flatten() {
        if c.abs() < VELOCITY_FLOOR {
            *c = 0.0;
        }
    }
    out
}

#[test]
fn tiny_velocities_leave_no_subnormal_value_in_the_step() {
    let tiny = f64::from_bits(1); // the smallest subnormal, 4.9e-324
    let velocities = [
        [1e-300, -1e-300],
        [tiny, -tiny],
        [-0.0, 0.0],
        [f64::MIN_POSITIVE / 3.0, -2.0e-310],
        [1e-101, -1e-150],
        [1e-99, -1e-99],
        [1.0, 1e-300],
        [-3.0, tiny],
        [0.5, -0.0],
        [1e-200, 2.0],
        [-1e-100, 1e-100],
        [tiny, 0.25],
    ];
    let mut sys = load(&velocities);
    assert_normal(&*sys, "loaded");
    // Above the floor: kept bit for bit; at the floor (1e-100 is not below it): kept.
    assert_eq!(sys.velocity(5).unwrap(), [1e-99, -1e-99]);
    assert_eq!(sys.velocity(10).unwrap(), [-1e-100, 1e-100]);
    assert_eq!(sys.velocity(2).unwrap()[0].to_bits(), 0.0f64.to_bits());
    for n in 1..=400 {
        sys.step(1).unwrap();
        assert_normal(&*sys, &format!("after step {n}"));
    }
}

#[test]
fn the_floor_changes_nothing_observable() {
    // The same state with its tiny components written as zeros gives the same bits,
    // loaded and 2,000 steps (two contact times of L-S pairs, 0.2 s) on.
    let velocities = [
        [1e-300, -3.0],
        [f64::from_bits(7), 1.0],
        [-0.0, 2.0],
        [-1e-120, -1.0],
        [1e-101, 0.5],
        [1e-99, -0.5],
        [1.0, 1e-300],
        [-3.0, -1e-250],
        [0.5, -0.0],
        [1e-200, 2.0],
        [-1e-100, 1e-100],
        [f64::MIN_POSITIVE, 0.25],
    ];
    let mut raw = load(&velocities);
    let mut zeroed = load(&floored(&velocities));
    assert_eq!(raw.state_hash(), zeroed.state_hash(), "loaded");
    raw.step(2_000).unwrap();
    zeroed.step(2_000).unwrap();
    assert_eq!(raw.state_hash(), zeroed.state_hash(), "after 2,000 steps");
}

#[test]
fn a_free_particle_comes_to_rest_exactly_instead_of_decaying_into_subnormals() {
    // One S particle alone with v_y = 1 cm/s: v_y decays as exp(-mu t / m) = exp(-40 t), so
    // it would be subnormal after about 18 s. With the floor it reaches exactly 0 before
    // 6 s (1e-100 = exp(-230)) and stays there, never subnormal on the way.
    let params = Params::paper_2d();
    let mut sys = One::new_boxed();
    sys.init_explicit(
        &params,
        &ExplicitState {
            species: &[Species::Small.code()],
            positions: &[[20.0, 20.0]],
            velocities: &[[0.0, 1.0]],
            step: 0,
        },
    )
    .unwrap();
    let mut rest_from = None;
    for n in 1..=200_000u64 {
        sys.step(1).unwrap();
        let vy = sys.velocity(0).unwrap()[1];
        assert!(!vy.is_subnormal(), "step {n}: v_y = {vy:e}");
        assert!(!sys.forces()[0][1].is_subnormal(), "step {n}");
        if vy == 0.0 {
            rest_from.get_or_insert(n);
        } else {
            assert!(rest_from.is_none(), "step {n}: v_y = {vy:e} after rest");
            assert!(vy.abs() >= VELOCITY_FLOOR, "step {n}: v_y = {vy:e}");
        }
    }
    let t = rest_from.expect("v_y reached 0 within 20 s") as f64 * params.dt;
    assert!((5.0..6.0).contains(&t), "at rest from t = {t} s");
}

/// A value from one of the ranges that matter: subnormal, tiny normal below the floor,
/// just above it, signed zeros, or an ordinary velocity.
fn any_velocity() -> impl Strategy<Value = f64> {
    prop_oneof![
        (1u64..(1u64 << 52)).prop_map(f64::from_bits),
        (-1022i32..-333).prop_map(pow2),
        (-332i32..-300).prop_map(pow2),
        Just(0.0),
        Just(-0.0),
        -5.0f64..5.0,
    ]
    .prop_flat_map(|v| prop_oneof![Just(v), Just(-v)])
}

/// 2^e, exactly, for a normal exponent e.
fn pow2(e: i32) -> f64 {
    f64::from_bits(((e + 1023) as u64) << 52)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    #[test]
    fn random_tiny_values_never_leave_a_subnormal(
        raw in proptest::collection::vec((any_velocity(), any_velocity()), 12)
    ) {
        let mut velocities = [[0.0; 2]; 12];
        for (v, (x, y)) in velocities.iter_mut().zip(raw) {
            *v = [x, y];
        }
        let mut sys = load(&velocities);
        let mut zeroed = load(&floored(&velocities));
        prop_assert_eq!(sys.state_hash(), zeroed.state_hash());
        for n in 1..=60 {
            sys.step(1).unwrap();
            assert_normal(&*sys, &format!("after step {n}"));
        }
        zeroed.step(60).unwrap();
        prop_assert_eq!(sys.state_hash(), zeroed.state_hash());
    }
}
