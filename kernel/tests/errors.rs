//! Typed errors with readable messages, and no silent carrying on.

mod common;
use common::{Line, Small2D};
use shaketray_kernel::{Counts, Error, ExplicitState, Params, PlacementOptions, Species};

#[test]
fn coarse_time_step_is_refused_with_the_contact_time() {
    let mut p = Params::paper_2d();
    p.dt = 1e-3; // 3.5 steps per S-S contact
    let err = p.validate().unwrap_err();
    assert!(matches!(err, Error::TimeStepTooCoarse { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains("dt = 0.001") && msg.contains("at least 10"),
        "{msg}"
    );
    p.dt = 3.0e-4; // 11.7 steps: accepted
    assert!(p.validate().is_ok());
}

#[test]
fn capacity_is_an_error_not_a_panic() {
    let mut sys = Small2D::new_boxed();
    let err = sys.init_random(
        &Params::paper_2d(),
        Counts {
            large: 400,
            small: 200,
        },
        1,
        &PlacementOptions::default(),
    );
    assert_eq!(
        err.unwrap_err(),
        Error::CapacityExceeded {
            requested: 600,
            capacity: 512
        }
    );
    assert!(sys.step(1).is_err(), "a refused system must not step");
}

#[test]
fn unreachable_density_is_a_clear_error() {
    let p = Params::paper_2d();
    assert!(matches!(
        p.counts_for_area_fractions(0.5, 0.45),
        Err(Error::AreaFractionSum { .. })
    ));
    assert!(matches!(
        p.counts_for_area_fractions(f64::NAN, 0.1),
        Err(Error::NotFinite { .. })
    ));
    // 0.89 is below the hexagonal limit but past what relaxation reaches in a small box.
    let mut small = Params::paper_2d();
    small.box_size = 6.0;
    let counts = small.counts_for_area_fractions(0.44, 0.45).unwrap();
    let mut sys = Small2D::new_boxed();
    let options = PlacementOptions {
        max_iterations: 3000,
        ..PlacementOptions::default()
    };
    let err = sys.init_random(&small, counts, 1, &options).unwrap_err();
    // Every pass spends its whole budget before the placement gives up.
    let spent = PlacementOptions::PASSES * options.max_iterations;
    assert!(
        matches!(err, Error::PlacementFailed { iterations, .. } if iterations == spent),
        "{err:?}"
    );
    assert!(err.to_string().contains("largest overlap"), "{err}");
    assert!(
        !sys.is_ready() && sys.is_empty(),
        "nothing overlapping is left behind"
    );
    // More disc area than hexagonal packing covers is refused at once, without relaxing.
    let crowd = Counts {
        large: 40,
        small: 200,
    };
    let err = sys
        .init_random(&small, crowd, 1, &PlacementOptions::default())
        .unwrap_err();
    assert!(
        matches!(err, Error::TooDense { filled, limit } if filled > limit),
        "{err:?}"
    );
    assert!(!sys.is_ready() && sys.is_empty());
}

#[test]
fn placement_meets_the_tolerance_at_the_densest_grid_points() {
    // rho_L + rho_S = 0.85 at both ends of the grid's diagonal, at W = 20 (a quarter of
    // the paper's box, same density) to keep the debug test short.
    let mut p = Params::paper_2d();
    p.box_size = 20.0;
    for (rl, rs) in [(0.05, 0.80), (0.30, 0.55), (0.80, 0.05)] {
        let counts = p.counts_for_area_fractions(rl, rs).unwrap();
        let mut sys = common::Paper2D::new_boxed();
        let report = sys
            .init_random(&p, counts, 1, &PlacementOptions::default())
            .unwrap();
        assert!(
            report.max_overlap_fraction <= 0.01,
            "({rl}, {rs}): {report:?}"
        );
        let worst = worst_relative_overlap(&sys, &p);
        assert!(
            worst <= 0.01 + 1e-12,
            "({rl}, {rs}): worst relative overlap {worst}"
        );
        assert!(sys.velocities().iter().all(|v| *v == [0.0, 0.0]));
    }
}

#[test]
fn placement_grows_a_jammed_packing_again() {
    // (0.80, 0.05) at W = 10: with this seed the first pass jams at an overlap just above
    // the tolerance (the placement used to fail here); a later pass places it.
    let mut p = Params::paper_2d();
    p.box_size = 10.0;
    let counts = p.counts_for_area_fractions(0.80, 0.05).unwrap();
    let options = PlacementOptions::default();
    let mut sys = common::Paper2D::new_boxed();
    let report = sys
        .init_random(&p, counts, 515792251993765050, &options)
        .unwrap();
    assert!(
        report.iterations > options.max_iterations,
        "placed in the first pass, so this tests nothing: {report:?}"
    );
    assert!(report.max_overlap_fraction <= 0.01, "{report:?}");
    let worst = worst_relative_overlap(&sys, &p);
    assert!(worst <= 0.01 + 1e-12, "worst relative overlap {worst}");
    assert!(sys.is_ready());
}

/// The largest pair overlap relative to the pair's smaller diameter, from every pair
/// directly, not through the kernel's own neighbour list.
fn worst_relative_overlap(sys: &common::Paper2D, p: &Params) -> f64 {
    let w = p.box_size;
    let n = sys.len();
    let mut worst: f64 = 0.0;
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (sys.position(i).unwrap(), sys.position(j).unwrap());
            let mut d2 = 0.0;
            for k in 0..2 {
                let mut d = (a[k] - b[k]).abs();
                d = d.min(w - d);
                d2 += d * d;
            }
            let (di, dj) = (
                p.species[sys.species(i).unwrap().index()].diameter,
                p.species[sys.species(j).unwrap().index()].diameter,
            );
            let reach = 0.5 * (di + dj);
            worst = worst.max((reach - d2.sqrt()) / di.min(dj));
        }
    }
    worst
}

#[test]
fn explicit_state_is_checked() {
    let p = Params::paper_2d();
    let mut sys = Small2D::new_boxed();
    let mismatch = ExplicitState {
        species: &[Species::Large.code()],
        positions: &[],
        velocities: &[],
        step: 0,
    };
    assert!(matches!(
        sys.init_explicit(&p, &mismatch),
        Err(Error::LengthMismatch { .. })
    ));
    let nan = ExplicitState {
        species: &[Species::Large.code()],
        positions: &[[f64::NAN, 0.0]],
        velocities: &[[0.0; 2]],
        step: 0,
    };
    assert!(matches!(
        sys.init_explicit(&p, &nan),
        Err(Error::StateNotFinite { index: 0, .. })
    ));
    // Two L particles 0.05 cm apart overlap by 0.95 of their contact distance, past the
    // default limit of 0.9.
    let deep = ExplicitState {
        species: &[Species::Large.code(), Species::Large.code()],
        positions: &[[1.0, 1.0], [1.05, 1.0]],
        velocities: &[[0.0; 2]; 2],
        step: 0,
    };
    let err = sys.init_explicit(&p, &deep).unwrap_err();
    assert!(
        matches!(err, Error::DeepOverlap { i: 0, j: 1, .. }),
        "{err:?}"
    );
    assert!(!sys.is_ready());
    // 0.4 cm apart (overlap 0.6) passes the default but not a limit of the smaller radius.
    let closer = ExplicitState {
        positions: &[[1.0, 1.0], [1.4, 1.0]],
        ..deep
    };
    sys.init_explicit(&p, &closer).unwrap();
    sys.set_overlap_limit(0.5).unwrap();
    assert!(matches!(
        sys.init_explicit(&p, &closer),
        Err(Error::DeepOverlap { .. })
    ));
    assert!(sys.set_overlap_limit(1.0).is_err() && sys.set_overlap_limit(f64::NAN).is_err());
    sys.set_overlap_limit(shaketray_kernel::system::DEFAULT_OVERLAP_LIMIT)
        .unwrap();
    // Positions outside the box are wrapped, not refused.
    let outside = ExplicitState {
        species: &[Species::Small.code()],
        positions: &[[-1.0, 81.0]],
        velocities: &[[0.0; 2]],
        step: 7,
    };
    sys.init_explicit(&p, &outside).unwrap();
    let x = sys.position(0).unwrap();
    assert!(
        (x[0] - 39.0).abs() < 1e-12 && (x[1] - 1.0).abs() < 1e-12,
        "{x:?}"
    );
    assert_eq!(sys.step_count(), 7);
    assert!((sys.time() - 7e-4).abs() < 1e-18);
}

#[test]
fn a_blow_up_is_reported_and_the_system_stops() {
    // Two S particles flying at each other at 4.5 m/s each (0.045 cm a step, inside the
    // move limit): the spring cannot stop them before they overlap past the limit.
    let p = Params::paper_2d();
    let mut sys = Small2D::new_boxed();
    let pair = ExplicitState {
        species: &[Species::Small.code(), Species::Small.code()],
        positions: &[[5.0, 5.0], [6.0, 5.0]],
        velocities: &[[450.0, 0.0], [-450.0, 0.0]],
        step: 0,
    };
    sys.init_explicit(&p, &pair).unwrap();
    let err = sys.step(100).unwrap_err();
    assert!(
        matches!(err, Error::DeepOverlap { i: 0, j: 1, .. }),
        "{err:?}"
    );
    assert!(err.to_string().contains("overlap"), "{err}");
    assert_eq!(
        sys.step(1),
        Err(Error::NotReady),
        "no carrying on after a failure"
    );
    // Far faster they would tunnel through each other in one step: refused as a move
    // past a tenth of the contact distance.
    let mut line = Line::new_boxed();
    let p = Params::paper_1d();
    let fast = ExplicitState {
        species: &[Species::Small.code(), Species::Small.code()],
        positions: &[[5.0], [6.0]],
        velocities: &[[2e4], [-2e4]],
        step: 0,
    };
    line.init_explicit(&p, &fast).unwrap();
    assert!(matches!(
        line.step(1),
        Err(Error::RunawayStep {
            step: 1,
            particle: 0
        })
    ));
}

#[test]
fn messages_name_the_field_and_value() {
    let mut p = Params::paper_2d();
    p.species[1].mass = -2.0;
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        "mass m_S = -2 must be positive (> 0)"
    );
    let mut p = Params::paper_2d();
    p.restitution[0][1] = 0.4;
    assert!(p
        .validate()
        .unwrap_err()
        .to_string()
        .contains("not symmetric"));
    let mut p = Params::paper_2d();
    p.box_size = 1.5;
    assert!(p.validate().unwrap_err().to_string().contains("too small"));
    let mut p = Params::paper_2d();
    p.species[0].tray_friction = f64::NAN;
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        "tray friction mu_L = NaN is not finite; it must be a finite number"
    );
}

/// A snapshot of `sys` with its overlap limit (offset 160) or skin (152) set to `value`,
/// resealed: a frame that passes every check but the setters' ranges.
fn snapshot_with(sys: &Small2D, offset: usize, value: f64) -> Vec<u8> {
    let mut buf = vec![0; sys.snapshot_size()];
    sys.write_snapshot(&mut buf).unwrap();
    buf[offset..offset + 8].copy_from_slice(&value.to_bits().to_le_bytes());
    let end = buf.len() - 8;
    let mut h = shaketray_kernel::hash::Fnv1a::new();
    h.bytes(&buf[..end]);
    let sum = h.finish().to_le_bytes();
    buf[end..].copy_from_slice(&sum);
    buf
}

#[test]
fn a_snapshot_brings_no_setting_a_setter_would_refuse() {
    let mut p = Params::paper_2d();
    p.box_size = 10.0;
    let mut sys = Small2D::new_boxed();
    let counts = Counts { large: 4, small: 8 };
    sys.init_random(&p, counts, 1, &PlacementOptions::default())
        .unwrap();
    let hash = sys.state_hash();
    let mut other = Small2D::new_boxed();
    // The overlap limit: (0, 1), as set_overlap_limit and the C ABI require.
    for limit in [1.0, 1.5, 0.0, f64::NAN] {
        assert!(sys.set_overlap_limit(limit).is_err(), "{limit}");
        let buf = snapshot_with(&sys, 160, limit);
        let e = other.restore_snapshot(&buf).unwrap_err();
        assert_eq!(
            e,
            Error::Snapshot(shaketray_kernel::SnapshotError::Invalid),
            "{limit}"
        );
        assert!(!other.is_ready());
    }
    // The skin: at most (W/2 - D_max)/2 = 2 cm here, as set_neighbour_skin requires.
    let max = p.max_neighbour_skin();
    assert_eq!(max, 2.0);
    for (skin, ok) in [(max, true), (2.5, false), (0.0, false)] {
        let buf = snapshot_with(&sys, 152, skin);
        assert_eq!(other.restore_snapshot(&buf).is_ok(), ok, "skin {skin}");
        assert_eq!(
            sys.set_neighbour_skin(skin).is_ok(),
            ok || skin == 0.0,
            "skin {skin}"
        );
        if ok {
            assert_eq!((other.state_hash(), other.neighbour_skin()), (hash, skin));
        }
    }
}

#[test]
fn a_skin_too_large_for_the_box_is_an_error_not_a_clamp() {
    let mut p = Params::paper_2d();
    p.box_size = 10.0;
    let counts = Counts { large: 4, small: 8 };
    let options = PlacementOptions::default();
    let mut sys = Small2D::new_boxed();
    sys.init_random(&p, counts, 1, &options).unwrap();
    let before = (sys.neighbour_skin(), sys.state_hash());
    // Used to be cut to 2 cm without a word.
    let e = sys.set_neighbour_skin(30.0).unwrap_err();
    assert_eq!(
        e,
        Error::SkinTooLarge {
            skin: 30.0,
            max: 2.0
        }
    );
    assert!(e.to_string().contains("at most 2 cm"), "{e}");
    assert_eq!((sys.neighbour_skin(), sys.state_hash()), before);
    sys.step(5).unwrap();
    // Set before any params: kept, and refused by the init whose box is too small.
    let mut fresh = Small2D::new_boxed();
    fresh.set_neighbour_skin(3.0).unwrap();
    let e = fresh.init_random(&p, counts, 1, &options).unwrap_err();
    assert_eq!(
        e,
        Error::SkinTooLarge {
            skin: 3.0,
            max: 2.0
        }
    );
    assert!(!fresh.is_ready() && fresh.is_empty());
    p.box_size = 40.0;
    fresh.init_random(&p, counts, 1, &options).unwrap();
    assert_eq!(fresh.neighbour_skin(), 3.0);
}

#[test]
fn a_new_state_derives_the_automatic_skin_from_its_own_diameters() {
    let mut sys = Small2D::new_boxed();
    let options = PlacementOptions::default();
    let counts = Counts { large: 2, small: 2 };
    let p = Params::paper_2d();
    sys.init_random(&p, counts, 1, &options).unwrap();
    assert_eq!(sys.neighbour_skin(), 0.35);
    let mut big = p;
    big.species[0].diameter = 2.0;
    sys.init_random(&big, counts, 1, &options).unwrap();
    // Used to keep 0.35 cm, the skin of the first state's diameters.
    assert_eq!(sys.neighbour_skin(), 0.7);
    let mut twin = Small2D::new_boxed();
    twin.init_random(&big, counts, 1, &options).unwrap();
    assert_eq!(twin.neighbour_skin(), sys.neighbour_skin());
}

#[test]
fn a_step_past_the_largest_step_count_is_refused() {
    let p = Params::paper_2d();
    let mut sys = Small2D::new_boxed();
    let one = ExplicitState {
        species: &[Species::Small.code()],
        positions: &[[1.0, 1.0]],
        velocities: &[[1.0, 0.0]],
        step: u64::MAX - 2,
    };
    sys.init_explicit(&p, &one).unwrap();
    let hash = sys.state_hash();
    // Used to wrap to step 0, t = 0.
    let e = sys.step(3).unwrap_err();
    assert_eq!(
        e,
        Error::StepCountOverflow {
            step: u64::MAX - 2,
            steps: 3
        }
    );
    assert!(
        sys.is_ready() && sys.state_hash() == hash,
        "a refused step changed the state"
    );
    sys.step(2).unwrap();
    assert_eq!(sys.step_count(), u64::MAX);
    assert_eq!(sys.time(), u64::MAX as f64 * p.dt);
    assert!(matches!(sys.step(1), Err(Error::StepCountOverflow { .. })));
    sys.step(0).unwrap();
}

#[test]
fn x_ave_needs_the_large_particles_in_line_order() {
    let p = Params::paper_1d();
    let mut line = Line::new_boxed();
    // A random 1D state: L first, each species numbered along the line from x = 0. It
    // used to keep the placement's random order, so L_first..L_last spanned nothing.
    let counts = Counts {
        large: 6,
        small: 10,
    };
    line.init_random(&p, counts, 3, &PlacementOptions::default())
        .unwrap();
    let x: Vec<f64> = (0..16).map(|i| line.position(i).unwrap()[0]).collect();
    assert!(x[..6].windows(2).all(|w| w[0] < w[1]), "L: {:?}", &x[..6]);
    assert!(x[6..].windows(2).all(|w| w[0] < w[1]), "S: {:?}", &x[6..]);
    let spacing = line.large_spacing().unwrap();
    assert!((spacing - (x[5] - x[0]) / 5.0).abs() < 1e-12, "{spacing}");
    // An explicit state out of line order (by index: 1, 9, 5) has no L spacing.
    let out_of_order = ExplicitState {
        species: &[
            Species::Large.code(),
            Species::Large.code(),
            Species::Large.code(),
        ],
        positions: &[[1.0], [9.0], [5.0]],
        velocities: &[[0.0]; 3],
        step: 0,
    };
    line.init_explicit(&p, &out_of_order).unwrap();
    assert_eq!(line.large_spacing(), Err(Error::LineOrder { index: 2 }));
    // In line order from any of them, round the ring: 9, 15, 1 (the block wraps).
    let wrapped = ExplicitState {
        positions: &[[9.0], [15.0], [1.0]],
        ..out_of_order
    };
    line.init_explicit(&p, &wrapped).unwrap();
    assert!((line.large_spacing().unwrap() - 6.0).abs() < 1e-12);
}

/// What a refused `init_*` must leave alone: the state, its step count and readiness.
fn observed<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &shaketray_kernel::System<D, N, G, P>,
) -> (u64, usize, u64, bool) {
    (
        sys.state_hash(),
        sys.len(),
        sys.step_count(),
        sys.is_ready(),
    )
}

#[test]
fn refused_inits_leave_the_state_as_it_was() {
    // Each call below is refused for its arguments, before the old state is touched, so
    // the running system is left as it was and steps on exactly as a twin that never saw
    // the refusals.
    let mut small = Params::paper_2d();
    small.box_size = 10.0;
    let counts = small.counts_for_area_fractions(0.2, 0.2).unwrap();
    let options = PlacementOptions::default();
    let (mut sys, mut twin) = (Small2D::new_boxed(), Small2D::new_boxed());
    for s in [&mut sys, &mut twin] {
        s.init_random(&small, counts, 4, &options).unwrap();
        s.step(30).unwrap();
    }
    let before = observed(&*sys);
    let mut bad = small;
    bad.dt = f64::NAN;
    type Init = dyn Fn(&mut Small2D) -> Result<(), Error>;
    let refusals: [(&str, Box<Init>); 7] = [
        (
            "NaN dt",
            Box::new(move |s| s.init_random(&bad, counts, 1, &options).map(|_| ())),
        ),
        (
            "past the capacity",
            Box::new(move |s| {
                let many = Counts {
                    large: 600,
                    small: 0,
                };
                s.init_random(&small, many, 1, &options).map(|_| ())
            }),
        ),
        (
            "past the densest packing",
            Box::new(move |s| {
                let crowd = Counts {
                    large: 200,
                    small: 200,
                };
                s.init_random(&small, crowd, 1, &options).map(|_| ())
            }),
        ),
        (
            "negative tolerance",
            Box::new(move |s| {
                let o = PlacementOptions {
                    tolerance_fraction: -1.0,
                    ..options
                };
                s.init_random(&small, counts, 1, &o).map(|_| ())
            }),
        ),
        (
            "lengths differ",
            Box::new(move |s| {
                let state = ExplicitState {
                    species: &[Species::Large.code(), Species::Small.code()],
                    positions: &[[1.0, 1.0]],
                    velocities: &[[0.0; 2]; 2],
                    step: 0,
                };
                s.init_explicit(&small, &state)
            }),
        ),
        (
            "infinite velocity",
            Box::new(move |s| {
                let state = ExplicitState {
                    species: &[Species::Large.code(), Species::Small.code()],
                    positions: &[[1.0, 1.0], [5.0, 5.0]],
                    velocities: &[[0.0, 0.0], [0.0, f64::INFINITY]],
                    step: 0,
                };
                s.init_explicit(&small, &state)
            }),
        ),
        (
            "block in 2D",
            Box::new(move |s| s.init_block(&small, counts)),
        ),
    ];
    for (name, init) in &refusals {
        assert!(init(&mut sys).is_err(), "{name}: accepted");
        assert_eq!(observed(&*sys), before, "{name}: the state changed");
    }
    sys.step(40).unwrap();
    twin.step(40).unwrap();
    assert_eq!(observed(&*sys), observed(&*twin));

    // 1D: a block that does not fit.
    let p1 = Params::paper_1d();
    let mut line = Line::new_boxed();
    line.init_block(
        &p1,
        Counts {
            large: 8,
            small: 16,
        },
    )
    .unwrap();
    line.step(10).unwrap();
    let before = observed(&*line);
    let err = line
        .init_block(
            &p1,
            Counts {
                large: 30,
                small: 0,
            },
        )
        .unwrap_err();
    assert!(matches!(err, Error::BlockDoesNotFit { .. }), "{err}");
    assert_eq!(observed(&*line), before);
    line.step(1).unwrap();
}

#[test]
fn a_bad_species_code_is_refused_and_changes_nothing() {
    let p = Params::paper_2d();
    let mut sys = Small2D::new_boxed();
    let good = ExplicitState {
        species: &[Species::Large.code(), Species::Small.code()],
        positions: &[[1.0, 1.0], [5.0, 5.0]],
        velocities: &[[0.5, 0.0], [0.0, -0.5]],
        step: 3,
    };
    sys.init_explicit(&p, &good).unwrap();
    let before = sys.state_hash();
    // A code past 1 at index 1, with a valid rest of the state.
    for code in [2u8, 255] {
        let bad = ExplicitState {
            species: &[Species::Small.code(), code],
            positions: &[[2.0, 2.0], [7.0, 7.0]],
            velocities: &[[0.0; 2]; 2],
            step: 0,
        };
        let err = sys.init_explicit(&p, &bad).unwrap_err();
        assert_eq!(err, Error::SpeciesCode { index: 1, code });
        assert!(err.to_string().contains(&format!("species[1] = {code}")));
        assert_eq!(
            sys.state_hash(),
            before,
            "a refused state changed the system"
        );
        assert_eq!(sys.step_count(), 3);
    }
    assert_eq!(
        Species::from_code(Species::Large.code()),
        Some(Species::Large)
    );
    assert_eq!(
        Species::from_code(Species::Small.code()),
        Some(Species::Small)
    );
}

#[test]
fn indexed_reads_past_the_end_are_none_not_a_panic() {
    let mut sys = Small2D::new_boxed();
    assert_eq!(
        (sys.species(0), sys.position(0), sys.velocity(0)),
        (None, None, None),
        "an empty system has no particle 0"
    );
    let p = Params::paper_2d();
    let state = ExplicitState {
        species: &[Species::Large.code(), Species::Small.code()],
        positions: &[[1.0, 1.0], [5.0, 5.0]],
        velocities: &[[0.5, 0.0], [0.0, -0.5]],
        step: 0,
    };
    sys.init_explicit(&p, &state).unwrap();
    assert_eq!(sys.species(1), Some(Species::Small));
    assert_eq!(sys.position(1), Some([5.0, 5.0]));
    assert_eq!(sys.velocity(1), Some([0.0, -0.5]));
    for i in [2, 3, usize::MAX] {
        assert_eq!(
            (sys.species(i), sys.position(i), sys.velocity(i)),
            (None, None, None)
        );
    }
    let m = p.reduced_mass(Species::Large, Species::Small);
    assert!((m - 1.0 * 0.025 / 1.025).abs() < 1e-15, "{m}");
}
