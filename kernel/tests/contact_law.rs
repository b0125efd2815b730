//! Eq. 1 against hand-computed values, and binary collisions that give back the
//! restitution coefficients.

mod common;
use common::Line;
use shaketray_kernel::{ExplicitState, Params, Species};

#[test]
#[allow(clippy::excessive_precision)] // the hand values are quoted to 20 digits
fn damping_matches_hand_computed_values() {
    // Hand computation (40-digit decimal arithmetic) of
    // gamma = -2 ln e sqrt(k m_ij) / sqrt(pi^2 + ln^2 e), k = 1e4:
    // LL: e = 0.2, m_ij = 0.5      -> 64.481040615114444106
    // LS: e = 0.5, m_ij = 1/41     -> 6.7296449038642069192
    // SS: e = 0.9, m_ij = 0.0125   -> 0.74949530700659399321
    let g = Params::paper_2d().damping_matrix();
    let expect = [
        [64.481040615114444106, 6.7296449038642069192],
        [6.7296449038642069192, 0.74949530700659399321],
    ];
    for a in 0..2 {
        for b in 0..2 {
            assert!(
                (g[a][b] - expect[a][b]).abs() <= 1e-13 * expect[a][b],
                "gamma[{a}][{b}] = {}",
                g[a][b]
            );
        }
    }
    let mut p = Params::paper_2d();
    p.restitution = [[1.0, 1.0], [1.0, 1.0]];
    assert_eq!(p.damping_matrix(), [[0.0; 2]; 2]);
}

/// Restitution measured from a head-on collision of species a and b on the 1D line, with
/// no tray friction: -(relative velocity after) / (relative velocity before).
fn measured_restitution(a: Species, b: Species, dt: f64) -> f64 {
    let mut params = Params::paper_1d();
    params.dt = dt;
    for s in params.species.iter_mut() {
        s.tray_friction = 0.0;
    }
    let (da, db) = (
        params.species[a.index()].diameter,
        params.species[b.index()].diameter,
    );
    let v0 = 10.0; // cm/s, relative approach speed
    let gap = 0.05;
    let state = ExplicitState {
        species: &[a.code(), b.code()],
        positions: &[[5.0], [5.0 + 0.5 * (da + db) + gap]],
        velocities: &[[v0 * 0.5], [-v0 * 0.5]],
        step: 0,
    };
    let mut sys = Line::new_boxed();
    sys.init_explicit(&params, &state).unwrap();
    // Long enough to approach, collide (a few ms) and separate.
    let steps = ((gap / v0 + 0.05) / dt) as u64;
    sys.step(steps).unwrap();
    assert_eq!(sys.counters().contacts, 0, "still in contact after the run");
    let rel = sys.velocity(0).unwrap()[0] - sys.velocity(1).unwrap()[0];
    -rel / v0
}

#[test]
fn head_on_collisions_give_back_the_restitution() {
    let p = Params::paper_1d();
    for (a, b) in [
        (Species::Large, Species::Large),
        (Species::Large, Species::Small),
        (Species::Small, Species::Small),
    ] {
        let e = p.restitution[a.index()][b.index()];
        let fine = measured_restitution(a, b, 1e-6);
        assert!(
            (fine - e).abs() < 1e-3,
            "{a:?}-{b:?} at dt = 1e-6: e = {fine}, expected {e}"
        );
        // At the default dt = 1e-4 (35 steps per S-S contact) the measured values are
        // LL 0.196127, LS 0.496252, SS 0.900583: deviations 3.9e-3, 3.7e-3, 5.8e-4 (the
        // contact's start and end fall between steps). 5e-3 bounds them.
        let coarse = measured_restitution(a, b, 1e-4);
        eprintln!("{a:?}-{b:?}: e = {e}, dt=1e-6 -> {fine:.6}, dt=1e-4 -> {coarse:.6}");
        assert!(
            (coarse - e).abs() < 5e-3,
            "{a:?}-{b:?} at dt = 1e-4: e = {coarse}, expected {e}"
        );
    }
}
