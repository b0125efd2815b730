// The invariants the fuzz targets check, shared by the targets in `fuzz_targets/` and by
// the regression tests in `kernel/tests/fuzz_regressions.rs` (both `include!` this file inside a
// module). Each `pub fn` takes the raw fuzzer input and panics when an invariant breaks.
// See README.md next to this file for what each target checks.

use fuzz_bytes::{nudge, Bytes};
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::snapshot::snapshot_size;
use shaketray_kernel::{Counts, Error, ExplicitState, Params, PlacementOptions, Species, System};

/// The small systems every target uses.
pub type Sys2 = System<2, 64, 64, 384>;
pub type Sys1 = System<1, 64, 64, 384>;
/// A tiny 2D system whose pair storage is easily overflowed.
pub type Tiny2 = System<2, 8, 8, 8>;

// ---------------------------------------------------------------------------------------
// Input decoding

// The decoder is `fuzz_bytes::Bytes` (shared with the C ABI's target, `ffi/fuzz/`), over
// this table of special values.

/// The special values `Bytes::f64_near` picks from.
pub const SPECIALS: [f64; 26] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
    10.0,
    0.2,
    0.9,
    1e-300,
    5e-324,
    f64::MIN_POSITIVE,
    f64::EPSILON,
    1e-12,
    1e12,
    1e300,
    f64::MAX,
    -f64::MAX,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::NAN,
    -f64::NAN,
    0.999_999_999_999_999_9,
    1.000_000_000_000_000_2,
    1e154,
    -1e-300,
];

// ---------------------------------------------------------------------------------------
// Shared checks

/// Whether `e` is an error a step may legitimately end with.
fn is_step_error(e: &Error) -> bool {
    matches!(
        e,
        Error::NonFinite { .. }
            | Error::DeepOverlap { .. }
            | Error::RunawayStep { .. }
            | Error::Crowded { .. }
            | Error::NotReady
    )
}

/// A ready system holds a sane state: finite velocities and forces, positions in [0, W),
/// valid species codes.
pub fn check_ready_state<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) {
    assert!(sys.is_ready());
    let w = sys.params().box_size;
    for i in 0..sys.len() {
        let x = sys.position(i).unwrap();
        for a in 0..D {
            assert!(
                x[a] >= 0.0 && x[a] < w,
                "particle {i} axis {a}: position {} outside [0, {w})",
                x[a]
            );
            let v = sys.velocity(i).unwrap()[a];
            assert!(v.is_finite(), "particle {i}: velocity {v} while ready");
            let f = sys.forces()[i][a];
            assert!(f.is_finite(), "particle {i}: force {f} while ready");
        }
        assert!(sys.species_codes()[i] <= 1);
    }
}

/// Step and check: Ok advances the count by `steps` and leaves a sane state; an Err is a
/// step error and stops the system. Returns whether the step succeeded.
pub fn step_checked<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    steps: u64,
) -> bool {
    let was_ready = sys.is_ready();
    let before = sys.step_count();
    if was_ready && before.checked_add(steps).is_none() {
        // Refused before any step (t = n dt must not wrap), and nothing changes.
        let hash = sys.state_hash();
        let e = sys.step(steps).unwrap_err();
        assert_eq!(
            e,
            Error::StepCountOverflow {
                step: before,
                steps
            }
        );
        assert!(sys.is_ready() && sys.state_hash() == hash && sys.step_count() == before);
        return false;
    }
    match sys.step(steps) {
        Ok(()) => {
            assert!(was_ready, "step succeeded on a system that was not ready");
            assert_eq!(sys.step_count(), before.wrapping_add(steps));
            check_ready_state(sys);
            true
        }
        Err(e) => {
            assert!(is_step_error(&e), "unexpected step error {e:?}");
            if !was_ready {
                assert_eq!(e, Error::NotReady);
            }
            assert!(!sys.is_ready(), "ready after {e:?}");
            assert_eq!(sys.step(1), Err(Error::NotReady));
            false
        }
    }
}

/// Everything a refused restore must leave alone.
#[derive(Debug, PartialEq)]
struct Observed {
    hash: u64,
    ready: bool,
    len: usize,
    step: u64,
    skin: u64,
    overlap_limit: u64,
}

fn observe<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) -> Observed {
    Observed {
        hash: sys.state_hash(),
        ready: sys.is_ready(),
        len: sys.len(),
        step: sys.step_count(),
        skin: sys.neighbour_skin().to_bits(),
        overlap_limit: sys.overlap_limit().to_bits(),
    }
}

pub fn snapshot_of<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) -> Vec<u8> {
    let mut buf = vec![0; sys.snapshot_size()];
    assert_eq!(sys.write_snapshot(&mut buf), Ok(buf.len()));
    buf
}

/// Rewrite the trailing checksum of a snapshot-shaped buffer.
pub fn fix_checksum(buf: &mut [u8]) {
    if buf.len() < 16 {
        return;
    }
    let n = buf.len() - 8;
    let mut h = Fnv1a::new();
    h.bytes(&buf[..n]);
    buf[n..].copy_from_slice(&h.finish().to_le_bytes());
}

/// Restore `buf` into `sys` and check the restore invariants:
/// - on Err nothing observable changed;
/// - on Ok the system is ready and sane, and writing it back gives `buf` again (up to the
///   informational capacity field and a skin clamped to the box, with the checksum
///   recomputed); a second system restored from the same bytes continues bit-identically;
///   stepping on succeeds or fails cleanly.
pub fn restore_checked<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    buf: &[u8],
    steps: u64,
) -> Result<(), Error> {
    let before = observe(sys);
    let result = sys.restore_snapshot(buf);
    match result {
        Err(Error::Crowded { .. }) => {
            // Documented: the contacts overflow P, seen only once loaded; left empty.
            assert!(!sys.is_ready());
            assert_eq!(sys.len(), 0);
            assert_eq!(sys.step(1), Err(Error::NotReady));
        }
        Err(e) => {
            assert!(
                matches!(e, Error::Snapshot(_)),
                "restore failed with a non-snapshot error {e:?}"
            );
            assert_eq!(
                observe(sys),
                before,
                "refused restore ({e:?}) changed the system"
            );
        }
        Ok(()) => {
            assert!(sys.is_ready());
            assert_eq!(buf.len(), snapshot_size(D, sys.len()));
            check_ready_state(sys);
            let skin_in = f64::from_bits(u64::from_le_bytes(buf[152..160].try_into().unwrap()));
            assert!(sys.neighbour_skin() <= skin_in);
            let mut expected = buf.to_vec();
            expected[16..24].copy_from_slice(&(N as u64).to_le_bytes());
            expected[152..160].copy_from_slice(&sys.neighbour_skin().to_bits().to_le_bytes());
            fix_checksum(&mut expected);
            assert_eq!(snapshot_of(sys), expected, "re-snapshot differs");
            // Bit-identical continuation from a second restore.
            let mut twin: Box<System<D, N, G, P>> = Box::default();
            twin.restore_snapshot(buf).unwrap();
            assert_eq!(twin.state_hash(), sys.state_hash());
            let a = step_checked(sys, steps);
            let b = step_checked(&mut *twin, steps);
            assert_eq!(a, b);
            assert_eq!(twin.state_hash(), sys.state_hash());
        }
    }
    result
}

// ---------------------------------------------------------------------------------------
// Baseline states

/// A small explicit 2D state on a lattice (so it starts without overlaps), `n` <= 64.
pub fn lattice_2d(sys: &mut Sys2, n: usize, spin: f64) {
    let p = Params::paper_2d();
    let mut species = Vec::new();
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for i in 0..n {
        species.push(if i % 3 == 0 {
            Species::Large
        } else {
            Species::Small
        });
        pos.push([(i % 8) as f64 * 4.0 + 1.0, (i / 8) as f64 * 4.0 + 1.0]);
        vel.push([spin * (i as f64 - 3.0), -spin]);
    }
    let state = ExplicitState {
        species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
        positions: &pos,
        velocities: &vel,
        step: 7,
    };
    sys.init_explicit(&p, &state).unwrap();
}

pub fn block_1d(sys: &mut Sys1, large: usize, small: usize) {
    sys.init_block(&Params::paper_1d(), Counts { large, small })
        .unwrap();
}

// ---------------------------------------------------------------------------------------
// Target 1: snapshot_decode

/// First byte picks the mode:
/// - 0: the rest is a snapshot, restored as is;
/// - 1, 2: a valid snapshot of a state the input picks, mutated by the rest of the input,
///   with the checksum left (1) or recomputed (2), so the decoder behind the checksum is
///   reached.
///
/// Every buffer is restored into a ready 2D system, a ready 1D system and a tiny 2D system
/// (capacity 8, 8 pairs).
pub fn snapshot_decode(data: &[u8]) {
    let mut r = Bytes::new(data, &SPECIALS);
    let mode = r.u8() % 3;
    let steps = (r.u8() % 16) as u64;
    let buf = if mode == 0 {
        r.rest().to_vec()
    } else {
        let mut buf = valid_snapshot(&mut r);
        mutate(&mut buf, &mut r);
        if mode == 2 {
            fix_checksum(&mut buf);
        }
        buf
    };
    let mut s2: Box<Sys2> = Box::default();
    lattice_2d(&mut s2, 5, 0.5);
    let _ = restore_checked(&mut *s2, &buf, steps);
    let mut s1: Box<Sys1> = Box::default();
    block_1d(&mut s1, 3, 4);
    let _ = restore_checked(&mut *s1, &buf, steps);
    let mut tiny: Box<Tiny2> = Box::default();
    let _ = restore_checked(&mut *tiny, &buf, steps);
}

/// A valid snapshot of a 2D or 1D state chosen by the input, stepped a little.
fn valid_snapshot(r: &mut Bytes) -> Vec<u8> {
    let kind = r.u8();
    let steps = (r.u8() % 32) as u64;
    match kind % 3 {
        0 => {
            let mut s: Box<Sys2> = Box::default();
            lattice_2d(&mut s, 1 + (r.u8() % 64) as usize, r.unit() * 50.0);
            let _ = s.step(steps);
            if !s.is_ready() {
                lattice_2d(&mut s, 4, 0.0);
            }
            snapshot_of(&*s)
        }
        1 => {
            let mut s: Box<Sys1> = Box::default();
            block_1d(&mut s, (r.u8() % 8) as usize, (r.u8() % 16) as usize);
            let _ = s.step(steps);
            if !s.is_ready() {
                block_1d(&mut s, 2, 2);
            }
            snapshot_of(&*s)
        }
        _ => {
            let mut s: Box<Sys2> = Box::default();
            let counts = Counts {
                large: (r.u8() % 6) as usize,
                small: (r.u8() % 12) as usize,
            };
            let options = PlacementOptions {
                max_iterations: 500,
                ..PlacementOptions::default()
            };
            if s.init_random(&Params::paper_2d(), counts, r.u64(), &options)
                .is_err()
            {
                lattice_2d(&mut s, 3, 1.0);
            }
            let _ = s.step(steps);
            if !s.is_ready() {
                lattice_2d(&mut s, 3, 1.0);
            }
            snapshot_of(&*s)
        }
    }
}

/// Byte flips, 8-byte overwrites with interesting values, typed field overwrites and
/// length changes, driven by the input.
fn mutate(buf: &mut Vec<u8>, r: &mut Bytes) {
    let ops = r.u8() % 8;
    for _ in 0..ops {
        if buf.is_empty() {
            return;
        }
        let len = buf.len();
        match r.u8() % 5 {
            0 => {
                let at = r.u16() as usize % len;
                buf[at] ^= r.u8().max(1);
            }
            1 if len >= 8 => {
                let at = r.u16() as usize % (len - 7);
                let v = r.u64();
                buf[at..at + 8].copy_from_slice(&v.to_le_bytes());
            }
            2 => {
                // A header or state field as f64 (params, skin, overlap, velocities, forces).
                let n = if len > 168 + 8 { len - 168 - 8 } else { 0 };
                let slots = 16 + n / 8;
                let slot = r.u16() as usize % slots;
                let at = if slot < 16 {
                    40 + 8 * slot
                } else {
                    len - 8 - 8 * (slot - 15)
                };
                let v = r.f64_near(1.0);
                if at + 8 <= len {
                    buf[at..at + 8].copy_from_slice(&v.to_bits().to_le_bytes());
                }
            }
            3 => {
                // An integer header field: capacity, count, step; or a coordinate.
                let at = [16, 24, 32][r.u8() as usize % 3];
                let v = match r.u8() % 4 {
                    0 => r.u64(),
                    1 => u64::MAX - (r.u8() as u64),
                    2 => r.u8() as u64,
                    _ => 1 << (r.u8() % 64),
                };
                if at + 8 <= len {
                    buf[at..at + 8].copy_from_slice(&v.to_le_bytes());
                }
            }
            _ => {
                let delta = r.u8() as i8 as isize;
                let new_len = (len as isize + delta).max(0) as usize;
                buf.resize(new_len, r.u8());
            }
        }
    }
}

// ---------------------------------------------------------------------------------------
// Target 2: params_validate

/// The Params fields in the order the input gives them, with their paper defaults.
const FIELD_DEFAULTS: [f64; 15] = [
    40.0, 1e-4, 1e4, 10.0, 2.0, 1.0, 1.0, 1.0, 0.025, 0.5, 1.0, 0.2, 0.5, 0.5, 0.9,
];

fn params_from(w: &[f64; 15]) -> Params {
    let mut p = Params::paper_2d();
    p.box_size = w[0];
    p.dt = w[1];
    p.stiffness = w[2];
    p.amplitude = w[3];
    p.frequency = w[4];
    p.species[0].mass = w[5];
    p.species[0].diameter = w[6];
    p.species[0].tray_friction = w[7];
    p.species[1].mass = w[8];
    p.species[1].diameter = w[9];
    p.species[1].tray_friction = w[10];
    p.restitution = [[w[11], w[12]], [w[13], w[14]]];
    p
}

/// What `validate` should answer, computed independently (std's ln and sqrt, not libm):
/// `Some(accept)`, or `None` when the time step is within round-off of the limit.
pub fn expected_validity(p: &Params) -> Option<bool> {
    let w = [
        p.box_size,
        p.dt,
        p.stiffness,
        p.amplitude,
        p.frequency,
        p.species[0].mass,
        p.species[0].diameter,
        p.species[0].tray_friction,
        p.species[1].mass,
        p.species[1].diameter,
        p.species[1].tray_friction,
        p.restitution[0][0],
        p.restitution[0][1],
        p.restitution[1][0],
        p.restitution[1][1],
    ];
    if w.iter().any(|v| !v.is_finite()) {
        return Some(false);
    }
    let positive = [w[0], w[1], w[2], w[5], w[6], w[8], w[9]];
    let non_negative = [w[3], w[4], w[7], w[10]];
    let restitution = [w[11], w[12], w[13], w[14]];
    if positive.iter().any(|&v| v <= 0.0)
        || non_negative.iter().any(|&v| v < 0.0)
        || restitution.iter().any(|&e| e <= 0.0 || e > 1.0)
        || w[12] != w[13]
    {
        return Some(false);
    }
    let d_max = w[6].max(w[9]);
    if w[0] <= 2.0 * d_max {
        return Some(false);
    }
    let m = [w[5], w[8]];
    let mut t_c = f64::INFINITY;
    for a in 0..2 {
        for b in 0..2 {
            let m_ab = m[a] * m[b] / (m[a] + m[b]);
            let ln_e = p.restitution[a][b].ln();
            let t = (std::f64::consts::PI.powi(2) + ln_e * ln_e).sqrt() * (m_ab / w[2]).sqrt();
            t_c = t_c.min(t);
        }
    }
    let steps = t_c / w[1];
    if (steps / 10.0 - 1.0).abs() < 1e-9 {
        return None;
    }
    Some(steps >= 10.0)
}

/// 15 fields decoded near their defaults (or the time step at its limit), then:
/// `validate` never panics, agrees with [`expected_validity`], and an accepted set has
/// every field finite, m, D, k, dt, W > 0, mu, A, nu >= 0, e in (0, 1] and symmetric,
/// W > 2 D_max and at least 10 steps per contact. An accepted set then configures tiny 2D
/// and 1D systems (empty and one particle), which step; area fractions give counts, and a
/// skin and an overlap limit are set, all without panicking.
pub fn params_validate(data: &[u8]) {
    let mut r = Bytes::new(data, &SPECIALS);
    let mut w = [0.0; 15];
    for (v, &d) in w.iter_mut().zip(FIELD_DEFAULTS.iter()) {
        *v = r.f64_near(d);
    }
    let flags = r.u8();
    if flags & 1 != 0 {
        // e_SL = e_LS, as every real caller has it.
        w[13] = w[12];
    }
    let mut p = params_from(&w);
    if flags & 2 != 0 {
        // dt at the limit, moved by a few ulps.
        p.dt = nudge(p.shortest_contact_time() / 10.0, r.u8() as i8 as i64);
    }
    let result = p.validate();
    if let Some(expected) = expected_validity(&p) {
        assert_eq!(
            result.is_ok(),
            expected,
            "validate() = {result:?} for {p:?}"
        );
    }
    if result.is_err() {
        return;
    }
    let all = [
        p.box_size,
        p.dt,
        p.stiffness,
        p.amplitude,
        p.frequency,
        p.species[0].mass,
        p.species[0].diameter,
        p.species[0].tray_friction,
        p.species[1].mass,
        p.species[1].diameter,
        p.species[1].tray_friction,
    ];
    assert!(all.iter().all(|v| v.is_finite()));
    assert!(p.restitution.iter().flatten().all(|e| e.is_finite()));
    for s in p.species {
        assert!(s.mass > 0.0 && s.diameter > 0.0 && s.tray_friction >= 0.0);
    }
    assert!(p.stiffness > 0.0 && p.dt > 0.0 && p.box_size > 0.0);
    assert!(p.amplitude >= 0.0 && p.frequency >= 0.0);
    for e in p.restitution.iter().flatten() {
        assert!(*e > 0.0 && *e <= 1.0);
    }
    assert_eq!(p.restitution[0][1], p.restitution[1][0]);
    assert!(p.box_size > 2.0 * p.species[0].diameter.max(p.species[1].diameter));
    assert!(p.shortest_contact_time() / p.dt >= 10.0);

    // Accepted parameters configure systems without panicking.
    let empty = ExplicitState::<2> {
        species: &[],
        positions: &[],
        velocities: &[],
        step: 0,
    };
    let mut tiny: Box<Tiny2> = Box::default();
    assert_eq!(tiny.init_explicit(&p, &empty), Ok(()));
    step_checked(&mut *tiny, 3);
    let one = ExplicitState::<2> {
        species: &[Species::Small.code()],
        positions: &[[0.5 * p.box_size, 0.25 * p.box_size]],
        velocities: &[[1.0, -1.0]],
        step: 0,
    };
    if tiny.init_explicit(&p, &one).is_ok() {
        check_ready_state(&*tiny);
        step_checked(&mut *tiny, 3);
    }
    let mut line: Box<System<1, 8, 8, 8>> = Box::default();
    let _ = line.init_block(
        &p,
        Counts {
            large: (flags >> 2 & 3) as usize,
            small: (flags >> 4 & 3) as usize,
        },
    );
    step_checked(&mut *line, 3);

    // A skin is set as given or refused (never cut): 0 is automatic, and the box bounds
    // it. A refusal changes nothing.
    let skin = r.f64_near(0.25);
    let before = tiny.neighbour_skin();
    let skin_result = tiny.set_neighbour_skin(skin);
    let max = tiny.params().max_neighbour_skin();
    assert_eq!(
        skin_result.is_ok(),
        skin.is_finite() && skin >= 0.0 && skin <= max,
        "skin {skin}, max {max}: {skin_result:?}"
    );
    if skin_result.is_ok() {
        if skin > 0.0 {
            assert_eq!(tiny.neighbour_skin(), skin);
        }
        assert!(tiny.neighbour_skin() < 0.5 * p.box_size);
    } else {
        assert_eq!(tiny.neighbour_skin().to_bits(), before.to_bits());
    }
    let limit = r.f64_near(0.9);
    let limit_result = tiny.set_overlap_limit(limit);
    assert_eq!(limit_result.is_ok(), limit > 0.0 && limit < 1.0);

    let (rho_l, rho_s) = (r.f64_near(0.3), r.f64_near(0.25));
    if let Ok(counts) = p.counts_for_area_fractions(rho_l, rho_s) {
        let options = PlacementOptions {
            max_iterations: 50,
            ..PlacementOptions::default()
        };
        let mut small: Box<Tiny2> = Box::default();
        match small.init_random(&p, counts, 1, &options) {
            Ok(_) => {
                assert!(counts.large + counts.small <= 8);
                check_ready_state(&*small);
            }
            Err(Error::CapacityExceeded { .. }) => assert!(counts.total() > 8),
            Err(_) => {}
        }
    }
}

// ---------------------------------------------------------------------------------------
// Target 3: explicit_state

/// Up to 66 particles with any species, positions and velocities (NaN, infinities and huge
/// values included) and any step count, on a small 2D or 1D system: `init_explicit` never
/// panics, refuses any non-finite value, and an accepted state is exactly the input
/// (species, velocities, step count; positions wrapped into [0, W)) and steps 50 steps
/// without panicking, ending Ok with a sane state or with a step error and not ready.
pub fn explicit_state(data: &[u8]) {
    let mut r = Bytes::new(data, &SPECIALS);
    let flags = r.u8();
    if flags & 1 == 0 {
        explicit_in::<2, 64, 64, 384>(&mut r, flags, Params::paper_2d());
    } else {
        explicit_in::<1, 64, 64, 384>(&mut r, flags, Params::paper_1d());
    }
}

fn explicit_in<const D: usize, const N: usize, const G: usize, const P: usize>(
    r: &mut Bytes,
    flags: u8,
    mut params: Params,
) {
    if flags & 2 != 0 {
        // A smaller box and a coarser step (still valid).
        params.box_size = params.max_diameter() * (2.0 + 20.0 * r.unit()) + 1e-9;
        params.dt = params.shortest_contact_time() / (10.0 + 100.0 * r.unit());
        params.validate().unwrap();
    }
    let w = params.box_size;
    let n = (r.u8() % 67) as usize;
    let step = match r.u8() % 4 {
        0 => r.u64(),
        1 => u64::MAX - (r.u8() % 64) as u64,
        _ => r.u8() as u64,
    };
    let mut species = Vec::with_capacity(n);
    let mut pos = Vec::with_capacity(n);
    let mut vel = Vec::with_capacity(n);
    for i in 0..n {
        let code = r.u8();
        species.push(if code & 1 == 0 {
            Species::Large
        } else {
            Species::Small
        });
        let mut x = [0.0; D];
        let mut v = [0.0; D];
        for a in 0..D {
            x[a] = match r.u8() % 4 {
                // On a coarse lattice (mostly apart) ...
                0 | 1 => ((i * 7 + a * 3) % 23) as f64 * w / 23.0 + r.unit() * 0.1,
                // ... anywhere in the box ...
                2 => r.unit() * w,
                // ... or anything at all.
                _ => r.f64_near(w),
            };
            v[a] = match r.u8() % 3 {
                0 => 0.0,
                1 => (r.unit() - 0.5) * 200.0,
                _ => r.f64_near(10.0),
            };
        }
        pos.push(x);
        vel.push(v);
    }
    if flags & 4 != 0 && !vel.is_empty() {
        vel.pop();
    }
    let state = ExplicitState {
        species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
        positions: &pos,
        velocities: &vel,
        step,
    };
    let mut sys: Box<System<D, N, G, P>> = Box::default();
    let result = sys.init_explicit(&params, &state);
    let non_finite = pos
        .iter()
        .chain(vel.iter())
        .flatten()
        .any(|v| !v.is_finite());
    match result {
        Ok(()) => {
            assert!(!non_finite, "a non-finite value was accepted");
            assert_eq!(pos.len(), vel.len());
            assert!(n <= N);
            assert_eq!(sys.len(), n);
            assert_eq!(sys.step_count(), step);
            check_ready_state(&*sys);
            let torus = *sys.torus();
            for i in 0..n {
                assert_eq!(sys.species(i).unwrap(), species[i]);
                for a in 0..D {
                    assert_eq!(sys.velocity(i).unwrap()[a].to_bits(), vel[i][a].to_bits());
                    let want = pos[i][a].rem_euclid(w);
                    let got = sys.position(i).unwrap()[a];
                    let d = (got - want).abs();
                    let d = d.min(w - d);
                    assert!(
                        d <= 4.0 * w * f64::EPSILON,
                        "position {got} for {}",
                        pos[i][a]
                    );
                    assert_eq!(torus.coordinate(pos[i][a]), sys.coordinates()[i][a]);
                }
            }
            step_checked(&mut *sys, 50);
        }
        Err(e) => {
            assert!(!sys.is_ready());
            match e {
                Error::LengthMismatch { .. } => assert_ne!(pos.len(), vel.len()),
                Error::CapacityExceeded { .. } => assert!(n > N),
                Error::StateNotFinite { .. } => assert!(non_finite),
                // A finite state that cannot start: coincident or crowded particles, or
                // forces that overflow (huge velocities times the damping).
                Error::DeepOverlap { .. } | Error::Crowded { .. } | Error::NonFinite { .. } => {
                    assert!(!non_finite)
                }
                other => panic!("unexpected init_explicit error {other:?}"),
            }
            assert_eq!(sys.step(1), Err(Error::NotReady));
        }
    }
}

// ---------------------------------------------------------------------------------------
// Target 4: step_small

/// Parameters drawn across and to the edges of the valid region (masses 1e-6..1e6 g with
/// ratios up to 1e4, diameters 1e-3..1e2 cm, k 1e-2..1e9, e down to 1e-15 or exactly 1,
/// boxes just over 2 D_max, dt at the 10-steps-per-contact limit), a random or 1D block
/// state of up to 8 L and 24 S, an optional skin and overlap limit, then up to four calls
/// of up to 510 steps each, with a snapshot restored into a twin half way. Never panics;
/// after Ok every velocity is finite and every position in [0, W); after an Err the
/// system answers NotReady; the twin continues bit-identically.
pub fn step_small(data: &[u8]) {
    let mut r = Bytes::new(data, &SPECIALS);
    let flags = r.u8();
    let p = match small_params(&mut r) {
        Some(p) => p,
        None => return,
    };
    if flags & 1 == 0 {
        step_in::<2, 64, 64, 384>(&mut r, flags, &p);
    } else {
        step_in::<1, 64, 64, 384>(&mut r, flags, &p);
    }
}

fn small_params(r: &mut Bytes) -> Option<Params> {
    let mut p = Params::paper_2d();
    let d_l = r.log_range(1e-3, 1e2);
    let d_s = match r.u8() % 4 {
        0 => d_l,
        _ => d_l * r.log_range(0.05, 20.0),
    };
    let m_l = r.log_range(1e-6, 1e6);
    let m_s = match r.u8() % 4 {
        0 => m_l,
        _ => m_l * r.log_range(1e-4, 1e4),
    };
    p.species[0].mass = m_l;
    p.species[1].mass = m_s;
    p.species[0].diameter = d_l;
    p.species[1].diameter = d_s;
    p.stiffness = r.log_range(1e-2, 1e9);
    let mut e = [0.0; 3];
    for v in e.iter_mut() {
        *v = match r.u8() % 4 {
            0 => 1.0,
            1 => r.log_range(1e-15, 1e-3),
            _ => r.unit().max(1e-6),
        };
    }
    p.restitution = [[e[0], e[1]], [e[1], e[2]]];
    p.amplitude = match r.u8() % 3 {
        0 => 0.0,
        _ => r.log_range(1e-3, 1e3),
    };
    p.frequency = match r.u8() % 3 {
        0 => 0.0,
        _ => r.log_range(1e-2, 1e3),
    };
    for s in 0..2 {
        p.species[s].tray_friction = match r.u8() % 3 {
            0 => 0.0,
            _ => r.log_range(1e-3, 1e4),
        };
    }
    let d_max = p.max_diameter();
    p.box_size = match r.u8() % 3 {
        0 => 2.0 * d_max * (1.0 + (-((1 + r.u8() % 50) as f64)).exp2()),
        _ => d_max * r.log_range(2.001, 60.0),
    };
    let t_c = p.shortest_contact_time();
    p.dt = match r.u8() % 4 {
        0 => t_c / 10.0,
        1 => nudge(t_c / 10.0, -((r.u8() % 4) as i64)),
        _ => t_c / r.log_range(10.0, 2000.0),
    };
    p.validate().ok().map(|()| p)
}

fn step_in<const D: usize, const N: usize, const G: usize, const P: usize>(
    r: &mut Bytes,
    flags: u8,
    p: &Params,
) {
    let mut sys: Box<System<D, N, G, P>> = Box::default();
    let large = (r.u8() % 9) as usize;
    let small = (r.u8() % 25) as usize;
    let counts = Counts { large, small };
    let seed = r.u64();
    let options = PlacementOptions {
        tolerance_fraction: [0.01, 0.1, 0.5, 1e-4][r.u8() as usize % 4],
        max_iterations: 100 + (r.u16() % 3000) as u32,
    };
    let init = if D == 1 && flags & 2 != 0 {
        sys.init_block(p, counts).map(|_| ())
    } else {
        sys.init_random(p, counts, seed, &options).map(|_| ())
    };
    if let Err(e) = init {
        assert!(!sys.is_ready(), "not ready after {e:?}");
        assert_eq!(sys.step(1), Err(Error::NotReady));
        return;
    }
    check_ready_state(&*sys);
    assert_eq!(sys.len(), counts.large + counts.small);
    if flags & 4 != 0 {
        let limit = r.unit().clamp(1e-3, 0.999);
        sys.set_overlap_limit(limit).unwrap();
    }
    if flags & 8 != 0 {
        let skin = p.max_diameter() * r.log_range(1e-6, 10.0);
        match sys.set_neighbour_skin(skin) {
            Ok(()) => assert_eq!(sys.neighbour_skin(), skin),
            Err(e) => assert_eq!(
                e,
                Error::SkinTooLarge {
                    skin,
                    max: p.max_neighbour_skin()
                }
            ),
        }
    }
    let calls = 1 + r.u8() % 4;
    let mut twin: Option<Box<System<D, N, G, P>>> = None;
    for call in 0..calls {
        let steps = 2 * r.u8() as u64;
        let ok = step_checked(&mut *sys, steps);
        if let Some(t) = twin.as_mut() {
            assert_eq!(step_checked(&mut **t, steps), ok);
            if ok {
                assert_eq!(t.state_hash(), sys.state_hash());
            }
        }
        if !ok {
            return;
        }
        if call == 0 && flags & 16 != 0 {
            let mut t: Box<System<D, N, G, P>> = Box::default();
            t.restore_snapshot(&snapshot_of(&*sys)).unwrap();
            assert_eq!(t.state_hash(), sys.state_hash());
            twin = Some(t);
        }
    }
}
