//! Independent-engine cross-check of the kernel against LAMMPS.
//!
//! `tests/fixtures/lammps_crosscheck.csv` holds the trajectory of a dense
//! periodic 2D binary mixture (W = 10 cm, 38 L + 255 S, area fraction 0.80,
//! random initial velocities, ~480 simultaneous contacts) integrated by LAMMPS
//! (29 Sep 2021 - Update 2, `pair_style granular` hooke / `damping velocity` /
//! `tangential linear_nohistory 1 1e30`, `fix viscous`, `fix addforce` with the
//! tray velocity at t_{n+1}, `fix nve`, `fix enforce2d`; see
//! `tests/lammps/README.md`) for 3000 steps of dt = 1e-4 s with the tray
//! running (A = 10 cm, nu = 2 Hz). This test needs no LAMMPS: it loads the
//! step-0 state, steps the kernel and compares positions (minimum image) and
//! velocities with LAMMPS at every fixture step.
//!
//! # Tolerances
//!
//! Both engines integrate exactly the same discrete map (velocity Verlet of
//! the same forces), so they may only differ by floating-point round-off,
//! which the chaotic dense dynamics amplifies roughly tenfold every
//! 500-1000 steps. The amplification was measured with
//! `tests/lammps/reference.py`, an independent O(N^2) numpy integrator of the
//! model, against the LAMMPS fixture (max over all particles and components):
//!
//! | step | LAMMPS vs reference: max abs dx (cm), dv (cm/s) | round-off envelope dx, dv | tolerance dx, dv |
//! |-----:|--------------------------|-----------------------|------------------|
//! |  500 | 1.9e-14, 5.0e-12         | 9.4e-14, 1.9e-11      | 2e-10, 2e-8      |
//! | 1000 | 7.6e-14, 1.3e-11         | 1.2e-12, 2.4e-10      | 2e-9,  3e-7      |
//! | 2000 | 3.6e-12, 8.5e-10         | 2.8e-11, 4.7e-9       | 3e-8,  5e-6      |
//! | 3000 | 1.3e-10, 7.0e-8          | 4.1e-10, 9.9e-8       | 5e-7,  2e-4      |
//!
//! The "round-off envelope" is the worst of: LAMMPS vs reference, LAMMPS vs
//! LAMMPS with a different neighbour skin (other summation order and wrap
//! times), and the reference started from a state perturbed by 1 ulp (two
//! seeds) vs LAMMPS. The tolerance is 1000x that envelope (rounded up), to
//! cover other, equally legitimate round-off choices in the kernel (libm
//! `ln`/`sqrt`/`sin` last-bit differences, force summation order, cell-list
//! order, mu*(v - v_tray) vs mu*v - mu*v_tray, ...). It still sits 10^5 to
//! 10^7 below the signal of a genuine model difference: evaluating the drive
//! at t_n instead of t_{n+1} gives 3.9e-3 cm / 1.1 cm/s at step 500, damping
//! only the normal relative velocity 0.39 cm / 28 cm/s, clipping attractive
//! normal forces 1.2e-2 cm / 2.4 cm/s. Step 0 must reproduce the loaded state
//! (1e-12). A throwaway O(N^2) Rust implementation of this API (outside the
//! repo) passed with 4.5e-14 / 6.9e-12 at step 500 and 7.1e-11 / 2.9e-8 at
//! step 3000, and failed every step > 0 with the drive at t_n.
//!
//! The one discontinuity of the model (damping switches on when d <= R)
//! could turn a round-off difference into a finite one if a contact onset
//! fell within round-off of a step boundary; at the differences above that
//! chance is ~1e-8 per contact onset, negligible.
//!
//! Regenerate the fixture with `tests/lammps/make_fixture.sh` (needs `lmp`:
//! `apt-get install lammps`); if its steps change, update `TOLERANCES`.

use std::collections::BTreeMap;

use shaketray_kernel::{ExplicitState, Params, Species, System};

const FIXTURE: &str = include_str!("../../tests/fixtures/lammps_crosscheck.csv");

/// (step, max |dx| in cm, max |dv| in cm/s), see the module docs.
const TOLERANCES: &[(u64, f64, f64)] = &[
    (0, 1e-12, 1e-12),
    (500, 2e-10, 2e-8),
    (1000, 2e-9, 3e-7),
    (2000, 3e-8, 5e-6),
    (3000, 5e-7, 2e-4),
];

struct Row {
    id: usize,
    species: u8,
    pos: [f64; 2],
    vel: [f64; 2],
}

struct Fixture {
    box_size: f64,
    dt: f64,
    frames: BTreeMap<u64, Vec<Row>>,
}

/// Value following `key` in the comment header, up to the next space or comma.
fn header_value(key: &str) -> f64 {
    for line in FIXTURE.lines().filter(|l| l.starts_with('#')) {
        if let Some(at) = line.find(key) {
            let rest = &line[at + key.len()..];
            let end = rest.find([' ', ',']).unwrap_or(rest.len());
            return rest[..end].parse().unwrap_or_else(|e| panic!("{key}: {e}"));
        }
    }
    panic!("fixture header has no `{key}`");
}

fn parse() -> Fixture {
    let mut frames: BTreeMap<u64, Vec<Row>> = BTreeMap::new();
    let mut lines = FIXTURE
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty());
    assert_eq!(
        lines.next(),
        Some("step,id,species,x,y,vx,vy"),
        "fixture CSV header"
    );
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 7, "bad fixture line {line:?}");
        let num = |i: usize| -> f64 { f[i].parse().unwrap_or_else(|e| panic!("{line:?}: {e}")) };
        let row = Row {
            id: f[1].parse().unwrap(),
            species: f[2].parse().unwrap(),
            pos: [num(3), num(4)],
            vel: [num(5), num(6)],
        };
        frames.entry(f[0].parse().unwrap()).or_default().push(row);
    }
    for rows in frames.values() {
        for (i, r) in rows.iter().enumerate() {
            assert_eq!(
                r.id, i,
                "fixture ids must be 0..N in order within each step"
            );
        }
    }
    Fixture {
        box_size: header_value("box_size W = "),
        dt: header_value("dt = "),
        frames,
    }
}

fn min_image(d: f64, w: f64) -> f64 {
    d - w * (d / w).round()
}

#[test]
fn kernel_matches_lammps() {
    let fx = parse();
    let w = fx.box_size;
    assert_eq!(w, 10.0);
    assert_eq!(fx.dt, 1.0e-4);

    // The model of the fixture, set explicitly (Table 1 values).
    let mut params = Params::paper_2d();
    params.box_size = w;
    params.dt = fx.dt;
    params.stiffness = 1.0e4;
    params.amplitude = 10.0;
    params.frequency = 2.0;
    params.species[0].mass = 1.0;
    params.species[0].diameter = 1.0;
    params.species[0].tray_friction = 1.0;
    params.species[1].mass = 0.025;
    params.species[1].diameter = 0.5;
    params.species[1].tray_friction = 1.0;
    params.restitution = [[0.2, 0.5], [0.5, 0.9]];

    let initial = fx.frames.get(&0).expect("fixture has no step 0");
    let species: Vec<Species> = initial
        .iter()
        .map(|r| match r.species {
            0 => Species::Large,
            1 => Species::Small,
            s => panic!("unknown species {s}"),
        })
        .collect();
    let pos: Vec<[f64; 2]> = initial.iter().map(|r| r.pos).collect();
    let vel: Vec<[f64; 2]> = initial.iter().map(|r| r.vel).collect();
    let state = ExplicitState {
        species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
        positions: &pos,
        velocities: &vel,
        step: 0,
    };

    let mut sys: Box<System<2, 1024, 4096, 6144>> = Box::new(System::new());
    sys.init_explicit(&params, &state).expect("init_explicit");
    assert_eq!(sys.len(), initial.len());

    let mut failures = Vec::new();
    for (&step, rows) in &fx.frames {
        let &(_, tol_x, tol_v) = TOLERANCES
            .iter()
            .find(|t| t.0 == step)
            .unwrap_or_else(|| panic!("no tolerance for fixture step {step}; update TOLERANCES"));
        let now = sys.step_count();
        assert!(step >= now);
        if step > now {
            sys.step(step - now).expect("step");
        }
        assert_eq!(sys.step_count(), step);
        assert_eq!(rows.len(), sys.len());

        let (mut dx, mut dv, mut ix, mut iv) = (0.0f64, 0.0f64, 0, 0);
        for r in rows {
            let p = sys.position(r.id).unwrap();
            let v = sys.velocity(r.id).unwrap();
            for k in 0..2 {
                let ex = min_image(p[k] - r.pos[k], w).abs();
                let ev = (v[k] - r.vel[k]).abs();
                // a NaN, once seen, sticks in dx/dv and fails the step
                if ex > dx || ex.is_nan() {
                    dx = ex;
                    ix = r.id;
                }
                if ev > dv || ev.is_nan() {
                    dv = ev;
                    iv = r.id;
                }
            }
        }
        eprintln!(
            "step {step:5}: max|dx| = {dx:.3e} cm (id {ix}, tol {tol_x:.0e}), \
             max|dv| = {dv:.3e} cm/s (id {iv}, tol {tol_v:.0e})"
        );
        let bad = |e: f64, tol: f64| e.is_nan() || e > tol;
        if bad(dx, tol_x) || bad(dv, tol_v) {
            failures.push(format!(
                "step {step}: max|dx| {dx:.3e} (id {ix}) tol {tol_x:.0e}, \
                 max|dv| {dv:.3e} (id {iv}) tol {tol_v:.0e}"
            ));
        }
    }
    assert!(
        failures.is_empty(),
        "kernel differs from LAMMPS:\n{}",
        failures.join("\n")
    );
}
