//! The C ABI called from Rust (through the rlib): results agree bit for bit with the
//! kernel, bad input gives a status and a message, never a crash.

use core::ffi::{c_char, CStr};
use core::ptr::{null, null_mut};
use std::mem::MaybeUninit;

use shaketray::*;
use shaketray_kernel::{AgglutinationMeter, Counts, Params, PlacementOptions, System};

type St = shaketray_status;

fn golden(key: &str) -> String {
    let text = include_str!("../../tests/golden/values.txt");
    text.lines()
        .filter(|l| !l.trim_start().starts_with('#'))
        .filter_map(|l| l.split_once('='))
        .find(|(k, _)| k.trim() == key)
        .map(|(_, v)| v.trim().to_string())
        .unwrap_or_else(|| panic!("{key} missing from tests/golden/values.txt"))
}

fn golden_hex(key: &str) -> u64 {
    u64::from_str_radix(golden(key).trim_start_matches("0x"), 16).unwrap()
}

fn defaults(dimension: u32) -> shaketray_params {
    let mut p = MaybeUninit::<shaketray_params>::zeroed();
    unsafe {
        (*p.as_mut_ptr()).size = size_of::<shaketray_params>() as u32;
        assert_eq!(shaketray_params_default(dimension, p.as_mut_ptr()), St::Ok);
        p.assume_init()
    }
}

fn message(sys: *const shaketray_system) -> String {
    let mut buf = [0 as c_char; 600];
    let mut needed = 0;
    let status = unsafe { shaketray_last_error(sys, buf.as_mut_ptr(), buf.len(), &mut needed) };
    assert_eq!(status, St::Ok);
    let text = unsafe { CStr::from_ptr(buf.as_ptr()) }
        .to_str()
        .unwrap()
        .to_string();
    assert_eq!(text.len(), needed);
    text
}

/// An owned handle that frees itself.
struct Sys(*mut shaketray_system);

impl Drop for Sys {
    fn drop(&mut self) {
        assert_eq!(unsafe { shaketray_free(self.0) }, St::Ok);
    }
}

impl Sys {
    /// `shaketray_new`, then `set` on the new handle; a failure is freed.
    fn create(
        p: &shaketray_params,
        capacity: usize,
        set: impl FnOnce(*mut shaketray_system) -> St,
    ) -> Result<Sys, St> {
        let mut sys = null_mut();
        let status = unsafe { shaketray_new(p, capacity, &mut sys) };
        if status != St::Ok {
            assert!(sys.is_null());
            return Err(status);
        }
        let sys = Sys(sys);
        match set(sys.0) {
            St::Ok => Ok(sys),
            status => Err(status),
        }
    }
    fn new(p: &shaketray_params, capacity: usize) -> Sys {
        Sys::create(p, capacity, |_| St::Ok).unwrap_or_else(|s| panic!("{s:?}"))
    }
    fn area_fractions(p: &shaketray_params, rho_l: f64, rho_s: f64, seed: u64) -> Sys {
        let (mut nl, mut ns) = (0, 0);
        let status =
            unsafe { shaketray_counts_for_area_fractions(p, rho_l, rho_s, &mut nl, &mut ns) };
        assert_eq!(status, St::Ok, "{}", message(null()));
        let set = |sys| unsafe { shaketray_set_area_fractions(sys, rho_l, rho_s, seed) };
        Sys::create(p, nl + ns, set).unwrap_or_else(|s| panic!("{s:?}"))
    }
    fn block(p: &shaketray_params, n_l: usize, n_s: usize) -> Sys {
        let set = |sys| unsafe { shaketray_set_block(sys, n_l, n_s) };
        Sys::create(p, n_l + n_s, set).unwrap_or_else(|s| panic!("{s:?}"))
    }
    fn explicit(
        p: &shaketray_params,
        species: &[u8],
        x: &[f64],
        v: &[f64],
        step: u64,
    ) -> Result<Sys, St> {
        let n = species.len();
        Sys::create(p, n, |sys| unsafe {
            shaketray_set_explicit(sys, n, species.as_ptr(), x.as_ptr(), v.as_ptr(), step)
        })
    }
    fn info(&self) -> shaketray_info {
        let mut info = shaketray_info::default();
        assert_eq!(unsafe { shaketray_get_info(self.0, &mut info) }, St::Ok);
        info
    }
    fn step(&self, n: u64) {
        let status = unsafe { shaketray_step(self.0, n) };
        assert_eq!(status, St::Ok, "{}", message(self.0));
    }
    fn hash(&self) -> u64 {
        let mut h = 0;
        assert_eq!(unsafe { shaketray_state_hash(self.0, &mut h) }, St::Ok);
        h
    }
    fn len(&self) -> usize {
        self.info().particles as usize
    }
    fn positions(&self) -> Vec<f64> {
        let mut needed = 0;
        let s = unsafe { shaketray_copy_positions(self.0, null_mut(), 0, &mut needed) };
        assert_eq!(s, St::Ok);
        let mut v = vec![0.0; needed];
        let s = unsafe { shaketray_copy_positions(self.0, v.as_mut_ptr(), v.len(), null_mut()) };
        assert_eq!(s, St::Ok);
        v
    }
    fn velocities(&self) -> Vec<f64> {
        let mut v = vec![0.0; self.positions().len()];
        let s = unsafe { shaketray_copy_velocities(self.0, v.as_mut_ptr(), v.len(), null_mut()) };
        assert_eq!(s, St::Ok);
        v
    }
    fn species(&self) -> Vec<u8> {
        let mut v = vec![0; self.len()];
        let s = unsafe { shaketray_copy_species(self.0, v.as_mut_ptr(), v.len(), null_mut()) };
        assert_eq!(s, St::Ok);
        v
    }
    fn snapshot(&self) -> Vec<u8> {
        let mut size = 0;
        let s = unsafe { shaketray_snapshot_write(self.0, null_mut(), 0, &mut size) };
        assert_eq!(s, St::Ok);
        let mut buf = vec![0xa5; size];
        let s = unsafe { shaketray_snapshot_write(self.0, buf.as_mut_ptr(), size, null_mut()) };
        assert_eq!(s, St::Ok, "{}", message(self.0));
        buf
    }
    fn restore(&self, buf: &[u8]) -> St {
        unsafe { shaketray_snapshot_restore(self.0, buf.as_ptr(), buf.len()) }
    }
    fn meter_state(&self) -> Vec<u8> {
        let mut size = 0;
        let s = unsafe { shaketray_meter_write(self.0, null_mut(), 0, &mut size) };
        assert_eq!(s, St::Ok, "{}", message(self.0));
        let mut buf = vec![0xa5; size];
        let s = unsafe { shaketray_meter_write(self.0, buf.as_mut_ptr(), size, null_mut()) };
        assert_eq!(s, St::Ok, "{}", message(self.0));
        buf
    }
    fn restore_meter(&self, buf: &[u8]) -> St {
        unsafe { shaketray_meter_restore(self.0, buf.as_ptr(), buf.len()) }
    }
    fn counters(&self) -> shaketray_counters {
        let mut c = shaketray_counters::default();
        assert_eq!(unsafe { shaketray_get_counters(self.0, &mut c) }, St::Ok);
        c
    }
    /// (samples, x_ave^L bits, MSD bits) of the 1D meter.
    fn meter_bits(&self) -> (u64, u64, u64) {
        let (n, mut mean, mut msd) = (self.info().meter_samples, 0.0, 0.0);
        unsafe {
            assert_eq!(shaketray_mean_large_spacing(self.0, &mut mean), St::Ok);
            assert_eq!(shaketray_msd(self.0, &mut msd), St::Ok);
        }
        (n, mean.to_bits(), msd.to_bits())
    }
}

type Paper2D = System<2, 8192, 8192, 65536>;
type Line = System<1, 256, 256, 2048>;

fn zeroed<T>() -> Box<T> {
    // SAFETY: an all-zero kernel System is a valid empty system (documented on System).
    unsafe {
        let layout = std::alloc::Layout::new::<T>();
        Box::from_raw(std::alloc::alloc_zeroed(layout) as *mut T)
    }
}

#[test]
fn default_case_after_1000_steps_matches_the_golden_hash() {
    let sys = Sys::area_fractions(&defaults(2), 0.30, 0.25, 1);
    assert_eq!(sys.len(), 611 + 2037);
    let placed = sys.hash();
    sys.step(1000);
    let hash = sys.hash();
    println!("hash = {hash:#018x}");

    // Hash, Phi, positions and velocities are the kernel's...
    let params = Params::paper_2d();
    let mut kernel = zeroed::<Paper2D>();
    let counts = params.counts_for_area_fractions(0.30, 0.25).unwrap();
    kernel
        .init_random(&params, counts, 1, &PlacementOptions::default())
        .unwrap();
    kernel.step(1000).unwrap();
    let mut phi = 0.0;
    assert_eq!(
        unsafe { shaketray_order_parameter(sys.0, 40, &mut phi) },
        St::Ok
    );
    assert_eq!(
        phi.to_bits(),
        kernel
            .order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
            .unwrap()
            .to_bits()
    );
    let pos = sys.positions();
    let vel = sys.velocities();
    for i in [0, 1, 610, 611, 2647] {
        assert_eq!(pos[2 * i..2 * i + 2], kernel.position(i).unwrap());
        assert_eq!(vel[2 * i..2 * i + 2], kernel.velocities()[i]);
    }
    assert_eq!(sys.species(), kernel.species_codes());
    let info = sys.info();
    assert_eq!((info.time, info.step), (kernel.time(), 1000));
    let c = sys.counters();
    assert_eq!(c.contacts, kernel.counters().contacts);
    assert_eq!(c.neighbour_builds, kernel.counters().neighbour_builds);
    assert!(c.placement_iterations > 0);
    assert_eq!(hash, kernel.state_hash());

    // ... and the golden values.
    assert_eq!(placed, golden_hex("paper_2d.placed.hash"), "placement");
    assert_eq!(
        hash,
        golden_hex("paper_2d.steps_1000.hash"),
        "after 1000 steps"
    );
}

#[test]
fn version_statuses_and_struct_sizes() {
    let v = unsafe { CStr::from_ptr(shaketray_version()) };
    assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    for code in 0..=17 {
        let name = unsafe { CStr::from_ptr(shaketray_status_name(code)) };
        assert!(name.to_str().unwrap().starts_with("SHAKETRAY_STATUS_"));
        let text = unsafe { CStr::from_ptr(shaketray_status_message(code)) };
        assert!(!text.to_bytes().is_empty());
    }
    let unknown = unsafe { CStr::from_ptr(shaketray_status_message(-3)) };
    assert_eq!(unknown.to_str().unwrap(), "unknown status code");
}

#[test]
fn invalid_params_are_refused_with_the_kernels_message() {
    let mut p = defaults(2);
    p.species[1].mass = -2.0;
    let mut sys = null_mut();
    let status = unsafe { shaketray_new(&p, 3000, &mut sys) };
    assert_eq!(status, St::InvalidParams);
    assert!(sys.is_null());
    assert_eq!(message(null()), "mass m_S = -2 must be positive (> 0)");
    assert_eq!(unsafe { shaketray_params_validate(&p) }, St::InvalidParams);

    let mut p = defaults(2);
    p.restitution[0][1] = 0.4;
    assert_eq!(unsafe { shaketray_params_validate(&p) }, St::InvalidParams);
    assert!(
        message(null()).contains("not symmetric"),
        "{}",
        message(null())
    );

    let mut p = defaults(2);
    p.size = 0;
    assert_eq!(
        unsafe { shaketray_params_validate(&p) },
        St::UnknownStructSize
    );
    assert!(message(null()).contains("sizeof(shaketray_params)"));

    for bad in [
        |p: &mut shaketray_params| p.meter_end = 50.0,
        |p: &mut shaketray_params| p.neighbour_skin = f64::NAN,
        |p: &mut shaketray_params| p.overlap_limit = 1.0,
        |p: &mut shaketray_params| p.placement_tolerance = 0.0,
        |p: &mut shaketray_params| p.dimension = 3,
        |p: &mut shaketray_params| p.dt = 1.0,
    ] {
        let mut p = defaults(2);
        bad(&mut p);
        assert_eq!(unsafe { shaketray_params_validate(&p) }, St::InvalidParams);
    }
    let mut out = defaults(2);
    assert_eq!(
        unsafe { shaketray_params_default(3, &mut out) },
        St::InvalidArgument
    );
}

#[test]
fn null_pointers_and_bad_handles_give_statuses() {
    let p = defaults(2);
    let mut sys = null_mut();
    let mut x = 0.0;
    let mut h = 0u64;
    unsafe {
        assert_eq!(shaketray_new(null(), 10, &mut sys), St::NullPointer);
        assert_eq!(shaketray_new(&p, 10, null_mut()), St::NullPointer);
        assert_eq!(shaketray_step(null_mut(), 1), St::NullPointer);
        assert_eq!(message(null()), "sys is NULL");
        let mut info = shaketray_info::default();
        assert_eq!(shaketray_get_info(null(), &mut info), St::NullPointer);
        assert_eq!(
            shaketray_order_parameter(null(), 40, &mut x),
            St::NullPointer
        );
        assert_eq!(shaketray_free(null_mut()), St::Ok);
        assert_eq!(shaketray_params_default(2, null_mut()), St::NullPointer);

        // Memory that is no handle.
        let mut junk = vec![0u64; 64];
        let fake = junk.as_mut_ptr() as *mut shaketray_system;
        assert_eq!(shaketray_state_hash(fake, &mut h), St::BadHandle);
        assert_eq!(shaketray_free(fake), St::BadHandle);
        let odd = (junk.as_mut_ptr() as *mut u8).add(1) as *mut shaketray_system;
        assert_eq!(shaketray_step(odd, 1), St::BadHandle);

        let sys = Sys::area_fractions(&p, 0.05, 0.05, 3);
        assert_eq!(shaketray_state_hash(sys.0, null_mut()), St::NullPointer);
        assert_eq!(message(sys.0), "out is NULL");
        assert_eq!(
            shaketray_order_parameter(sys.0, 40, null_mut()),
            St::NullPointer
        );
        // A NULL `out` is reported before the read's own objection (M = 0; a 1D
        // observable of a 2D system).
        assert_eq!(
            shaketray_order_parameter(sys.0, 0, null_mut()),
            St::NullPointer
        );
        assert_eq!(shaketray_large_spacing(sys.0, null_mut()), St::NullPointer);
        assert_eq!(shaketray_msd(sys.0, null_mut()), St::NullPointer);
        let mut v = 0.0;
        assert_eq!(shaketray_msd(sys.0, &mut v), St::WrongDimension);
        assert_eq!(
            shaketray_copy_positions(sys.0, null_mut(), 5, null_mut()),
            St::NullPointer
        );
        assert_eq!(
            shaketray_snapshot_restore(sys.0, null(), 10),
            St::NullPointer
        );
        let mut n = 0;
        assert_eq!(
            shaketray_counts_for_area_fractions(&p, 0.3, 0.25, &mut n, null_mut()),
            St::NullPointer
        );
    }
}

#[test]
fn buffers_too_small_are_refused_and_the_size_is_told() {
    let sys = Sys::area_fractions(&defaults(2), 0.05, 0.05, 3);
    let n = sys.len();
    let mut small = vec![7.0; 2 * n - 1];
    let mut needed = 0;
    let s =
        unsafe { shaketray_copy_positions(sys.0, small.as_mut_ptr(), small.len(), &mut needed) };
    assert_eq!(s, St::BufferTooSmall);
    assert_eq!(needed, 2 * n);
    assert!(small.iter().all(|&v| v == 7.0), "nothing is written");
    assert!(message(sys.0).contains("needed"), "{}", message(sys.0));
    let mut codes = vec![9u8; n - 1];
    let s = unsafe { shaketray_copy_species(sys.0, codes.as_mut_ptr(), codes.len(), &mut needed) };
    assert_eq!((s, needed), (St::BufferTooSmall, n));
    let mut size = 0;
    let mut buf = vec![0u8; 10];
    let s = unsafe { shaketray_snapshot_write(sys.0, buf.as_mut_ptr(), buf.len(), &mut size) };
    assert_eq!(s, St::BufferTooSmall);
    assert_eq!(size, 176 + 49 * n);

    // The message buffer itself: cut, NUL-terminated, full length told.
    let mut tiny = [1 as c_char; 8];
    let mut full = 0;
    let s = unsafe { shaketray_last_error(sys.0, tiny.as_mut_ptr(), tiny.len(), &mut full) };
    assert_eq!(s, St::BufferTooSmall);
    assert_eq!(tiny[7], 0);
    assert!(full > 7);
    let s = unsafe { shaketray_last_error(sys.0, null_mut(), 0, &mut full) };
    assert_eq!(s, St::Ok);
}

#[test]
fn capacity_dimension_and_readiness_are_checked() {
    let p2 = defaults(2);
    let p1 = defaults(1);
    let mut sys = null_mut();
    let mut x = 0.0;
    unsafe {
        assert_eq!(
            shaketray_new(&p2, SHAKETRAY_MAX_PARTICLES + 1, &mut sys),
            St::CapacityExceeded
        );
        assert!(message(null()).contains("262144"), "{}", message(null()));
        let (mut size, mut align) = (0, 0);
        assert_eq!(
            shaketray_system_size(2, usize::MAX, &mut size, &mut align),
            St::CapacityExceeded
        );
        let (mut nl, mut ns) = (0, 0);
        assert_eq!(
            shaketray_counts_for_area_fractions(&p1, 0.3, 0.25, &mut nl, &mut ns),
            St::WrongDimension
        );

        let empty = {
            assert_eq!(shaketray_new(&p2, 100, &mut sys), St::Ok);
            Sys(sys)
        };
        assert_eq!(empty.info().capacity, 8192);
        assert_eq!(shaketray_step(empty.0, 1), St::NotReady);
        assert_eq!(
            shaketray_snapshot_write(empty.0, null_mut(), 0, null_mut()),
            St::Ok
        );
        let mut buf = vec![0u8; 176];
        assert_eq!(
            shaketray_snapshot_write(empty.0, buf.as_mut_ptr(), buf.len(), null_mut()),
            St::NotReady
        );
        assert_eq!(
            shaketray_set_random(empty.0, 5000, 5000, 1),
            St::CapacityExceeded
        );
        assert_eq!(shaketray_set_block(empty.0, 2, 2), St::WrongDimension);
        assert_eq!(shaketray_large_spacing(empty.0, &mut x), St::WrongDimension);
        assert_eq!(shaketray_msd(empty.0, &mut x), St::WrongDimension);
        assert_eq!(
            shaketray_set_area_fractions(empty.0, 0.3, 0.95, 1),
            St::InvalidArgument
        );
        assert_eq!(shaketray_set_area_fractions(empty.0, 0.02, 0.02, 1), St::Ok);
        assert_eq!(
            shaketray_order_parameter(empty.0, 0, &mut x),
            St::InvalidArgument
        );
        assert_eq!(
            shaketray_order_parameter(empty.0, 65, &mut x),
            St::CapacityExceeded
        );
        assert_eq!(shaketray_order_parameter(empty.0, 64, &mut x), St::Ok);

        let line = Sys::block(&p1, 8, 16);
        assert_eq!(
            shaketray_order_parameter(line.0, 40, &mut x),
            St::WrongDimension
        );
        assert_eq!(
            shaketray_set_block(line.0, 30, 0),
            St::PlacementFailed,
            "30 cm of L on a 20 cm line"
        );
        // Refused before anything was overwritten: the block state is still there.
        assert_eq!(shaketray_step(line.0, 1), St::Ok);
        // A placement that fails while relaxing leaves the system empty; a handle beside
        // it steps on.
        let beside = Sys::area_fractions(&p2, 0.02, 0.02, 1);
        let mut tight = p2;
        tight.box_size = 6.0;
        let mut small = null_mut();
        assert_eq!(shaketray_new(&tight, 400, &mut small), St::Ok);
        let small = Sys(small);
        assert_eq!(shaketray_set_area_fractions(small.0, 0.02, 0.02, 1), St::Ok);
        assert_eq!(
            shaketray_set_area_fractions(small.0, 0.44, 0.45, 1),
            St::PlacementFailed,
            "{}",
            message(small.0)
        );
        assert_eq!(shaketray_step(small.0, 1), St::NotReady);
        assert_eq!(shaketray_step(beside.0, 1), St::Ok);
    }
}

#[test]
fn a_refused_state_changes_nothing() {
    // Each refusal below comes before the old state is touched: the state, its step
    // count and the 1D meter's samples stay, and stepping on gives what a twin that never
    // saw the refusals gives.
    let mut p = defaults(1);
    p.meter_start = 0.0;
    p.meter_end = 1.0;
    p.neighbour_skin = 0.3; // a skin of the handle's own, which it applies at each set
    let line = Sys::block(&p, 8, 16);
    let twin = Sys::block(&p, 8, 16);
    line.step(50);
    twin.step(50);
    // The state and the whole meter reading.
    let observe = |s: &Sys| (s.hash(), s.meter_bits());
    let before = observe(&line);
    assert!(before.1 .0 > 0, "the meter is sampling");
    let species = [0u8, 1];
    let positions = [1.0, f64::NAN];
    let velocities = [0.0, 0.0];
    type Set<'a> = &'a dyn Fn(&Sys) -> St;
    let refusals: [(Set, St); 4] = [
        (
            &|s| unsafe { shaketray_set_block(s.0, 30, 0) },
            St::PlacementFailed,
        ),
        (
            &|s| unsafe { shaketray_set_block(s.0, 9000, 0) },
            St::CapacityExceeded,
        ),
        (
            &|s| unsafe { shaketray_set_random(s.0, 30, 0, 1) },
            St::PlacementFailed,
        ),
        (
            &|s| unsafe {
                shaketray_set_explicit(
                    s.0,
                    2,
                    species.as_ptr(),
                    positions.as_ptr(),
                    velocities.as_ptr(),
                    7,
                )
            },
            St::InvalidArgument,
        ),
    ];
    for (k, (set, want)) in refusals.into_iter().enumerate() {
        assert_eq!(set(&line), want, "refusal {k}: {}", message(line.0));
        assert_eq!(
            observe(&line),
            before,
            "refusal {k} changed the state or its meter"
        );
    }
    line.step(100);
    twin.step(100);
    assert_eq!(observe(&line), observe(&twin));
    // Not even the neighbour list was dropped: the same builds as the twin's.
    let lists = |s: &Sys| {
        let c = s.counters();
        (c.neighbour_builds, c.listed_pairs, c.placement_iterations)
    };
    assert_eq!(lists(&line), lists(&twin));

    // 2D: counts past the capacity and past the densest packing.
    let p2 = defaults(2);
    let sys = Sys::area_fractions(&p2, 0.05, 0.05, 3);
    sys.step(20);
    let hash = sys.hash();
    unsafe {
        assert_eq!(
            shaketray_set_random(sys.0, 9000, 9000, 1),
            St::CapacityExceeded
        );
        assert_eq!(
            shaketray_set_random(sys.0, 3000, 3000, 1),
            St::PlacementFailed
        );
        assert_eq!(
            shaketray_set_area_fractions(sys.0, 0.3, 0.95, 1),
            St::InvalidArgument
        );
    }
    assert_eq!(sys.hash(), hash);
    sys.step(1);
}

#[test]
fn explicit_states_are_validated_and_round_trip() {
    let p = defaults(2);
    let species = [0u8, 1, 1];
    let pos = [1.0, 1.0, 5.0, 5.0, -3.0, 41.5];
    let vel = [0.5, 0.0, 0.0, -0.5, 1.0, 1.0];
    unsafe {
        let sys = Sys::explicit(&p, &species, &pos, &vel, 42).unwrap();
        assert_eq!(sys.info().step, 42);
        let x = sys.positions();
        assert_eq!(&x[..4], &pos[..4]);
        assert!(
            (x[4] - 37.0).abs() < 1e-12 && (x[5] - 1.5).abs() < 1e-12,
            "wrapped: {x:?}"
        );
        assert_eq!(sys.velocities(), vel);
        assert_eq!(sys.species(), species);

        let bad_species = [0u8, 2, 1];
        let s = shaketray_set_explicit(
            sys.0,
            3,
            bad_species.as_ptr(),
            pos.as_ptr(),
            vel.as_ptr(),
            0,
        );
        assert_eq!(s, St::InvalidArgument);
        assert!(
            message(sys.0).contains("species[1] = 2"),
            "{}",
            message(sys.0)
        );
        assert_eq!(
            sys.len(),
            3,
            "an argument refused before loading changes nothing"
        );
        let nan = [1.0, 1.0, f64::NAN, 5.0, 3.0, 3.0];
        let s = shaketray_set_explicit(sys.0, 3, species.as_ptr(), nan.as_ptr(), vel.as_ptr(), 0);
        assert_eq!(s, St::InvalidArgument);
        let s = shaketray_set_explicit(sys.0, 3, species.as_ptr(), null(), vel.as_ptr(), 0);
        assert_eq!(s, St::NullPointer);
        let s =
            shaketray_set_explicit(sys.0, 9000, species.as_ptr(), pos.as_ptr(), vel.as_ptr(), 0);
        assert_eq!(s, St::CapacityExceeded);
        let s = shaketray_set_explicit(sys.0, 0, null(), null(), null(), 0);
        assert_eq!(s, St::Ok);
        sys.step(3);
    }
}

#[test]
fn snapshots_continue_bit_identically_and_bad_ones_change_nothing() {
    let p = defaults(2);
    let straight = Sys::area_fractions(&p, 0.05, 0.05, 5);
    let split = Sys::area_fractions(&p, 0.05, 0.05, 5);
    split.step(150);
    let snap = split.snapshot();
    let restored = Sys::area_fractions(&p, 0.05, 0.05, 6);
    let before = restored.hash();

    let mut flipped = snap.clone();
    flipped[200] ^= 1;
    let mut wrong_magic = snap.clone();
    wrong_magic[0] = b'X';
    let mut wrong_version = snap.clone();
    wrong_version[8] = 9;
    assert_eq!(
        restored.restore(&snap[..snap.len() - 1]),
        St::SnapshotTruncated
    );
    assert_eq!(restored.restore(&snap[..4]), St::SnapshotTruncated);
    assert_eq!(restored.restore(&[]), St::SnapshotTruncated);
    assert_eq!(restored.restore(&flipped), St::SnapshotCorrupt);
    assert!(message(restored.0).contains("checksum"));
    assert_eq!(restored.restore(&wrong_magic), St::SnapshotCorrupt);
    assert_eq!(restored.restore(&wrong_version), St::SnapshotIncompatible);
    let line = Sys::block(&defaults(1), 8, 16);
    assert_eq!(restored.restore(&line.snapshot()), St::SnapshotIncompatible);
    assert_eq!(line.restore(&snap), St::SnapshotIncompatible);
    assert_eq!(restored.hash(), before, "refused snapshots change nothing");

    assert_eq!(restored.restore(&snap), St::Ok);
    assert_eq!(restored.hash(), split.hash());
    restored.step(150);
    straight.step(300);
    assert_eq!(restored.hash(), straight.hash());

    // The kernel reads the ABI's snapshots.
    let mut kernel = zeroed::<Paper2D>();
    kernel.restore_snapshot(&snap).unwrap();
    assert_eq!(kernel.state_hash(), split.hash());
}

#[test]
fn the_1d_meter_matches_the_kernels_and_restarts_on_restore() {
    let mut p = defaults(1);
    p.meter_start = 0.02;
    p.meter_end = 0.05;
    let sys = Sys::block(&p, 8, 16);
    let mut x = 0.0;
    unsafe {
        assert_eq!(shaketray_mean_large_spacing(sys.0, &mut x), St::NoValue);
        assert!(
            message(sys.0).contains("has not started"),
            "{}",
            message(sys.0)
        );
        sys.step(600);
        assert_eq!(sys.info().meter_samples, 301, "steps 200..=500");
    }

    let params = Params::paper_1d();
    let mut kernel = zeroed::<Line>();
    kernel
        .init_block(
            &params,
            Counts {
                large: 8,
                small: 16,
            },
        )
        .unwrap();
    let mut meter = AgglutinationMeter::<16>::new(0.02, 0.05, params.dt).unwrap();
    for _ in 0..600 {
        kernel.step(1).unwrap();
        meter.sample(&kernel).unwrap();
    }
    assert_eq!(sys.hash(), kernel.state_hash());
    let (mut mean, mut msd) = (0.0, 0.0);
    unsafe {
        assert_eq!(shaketray_mean_large_spacing(sys.0, &mut mean), St::Ok);
        assert_eq!(shaketray_msd(sys.0, &mut msd), St::Ok);
        assert_eq!(shaketray_large_spacing(sys.0, &mut x), St::Ok);
    }
    assert_eq!(mean.to_bits(), meter.mean_spacing().unwrap().to_bits());
    assert_eq!(msd.to_bits(), meter.msd().unwrap().to_bits());
    assert_eq!(x.to_bits(), kernel.large_spacing().unwrap().to_bits());

    // A snapshot taken before tau restores the meter exactly (it is still empty then).
    let early = Sys::block(&p, 8, 16);
    early.step(150);
    let snap = early.snapshot();
    let resumed = Sys::block(&p, 8, 16);
    assert_eq!(resumed.restore(&snap), St::Ok);
    resumed.step(450);
    let (mut mean2, mut msd2) = (0.0, 0.0);
    unsafe {
        shaketray_mean_large_spacing(resumed.0, &mut mean2);
        shaketray_msd(resumed.0, &mut msd2);
    }
    let samples = resumed.info().meter_samples;
    assert_eq!(
        (mean2.to_bits(), msd2.to_bits(), samples),
        (mean.to_bits(), msd.to_bits(), 301)
    );

    // Too few L particles: the meter cannot run, stepping still works.
    let lone = Sys::block(&p, 1, 16);
    lone.step(300);
    unsafe {
        assert_eq!(shaketray_mean_large_spacing(lone.0, &mut x), St::NoValue);
        assert_eq!(shaketray_large_spacing(lone.0, &mut x), St::NoValue);
    }
}

#[test]
fn a_1d_run_stopped_inside_the_window_continues_bit_exactly_with_its_meter() {
    // Window [0.02, 0.05] s: steps 200..=500. Stop at step 350, save the snapshot and the
    // meter, restore both into a fresh handle and go on to step 600.
    let mut p = defaults(1);
    p.meter_start = 0.02;
    p.meter_end = 0.05;
    let whole = Sys::block(&p, 8, 16);
    whole.step(600);
    let first = Sys::block(&p, 8, 16);
    first.step(350);
    let (snap, meter) = (first.snapshot(), first.meter_state());
    assert_eq!(
        meter.len(),
        68 + 8 * 8,
        "68 bytes and one offset per L particle"
    );
    let at_351 = {
        first.step(1);
        first.meter_state()
    };
    let second = Sys::block(&p, 8, 16);
    assert_eq!(second.restore(&snap), St::Ok);
    assert_eq!(
        second.meter_bits().0,
        1,
        "the snapshot alone restarts the meter"
    );
    let restarted = second.meter_bits();

    // Refused, and the meter left as it was: saved at another step, damaged, cut short.
    let mut flipped = meter.clone();
    flipped[40] ^= 1;
    let refusals = [
        (
            &at_351[..],
            St::SnapshotIncompatible,
            "saved at another step",
        ),
        (&flipped[..], St::SnapshotCorrupt, "checksum"),
        (
            &meter[..meter.len() - 1],
            St::SnapshotTruncated,
            "truncated",
        ),
    ];
    for (bytes, want, says) in refusals {
        assert_eq!(second.restore_meter(bytes), want, "{says}");
        assert!(message(second.0).contains(says), "{}", message(second.0));
        assert_eq!(second.meter_bits(), restarted, "{says}: the meter changed");
    }

    assert_eq!(
        second.restore_meter(&meter),
        St::Ok,
        "{}",
        message(second.0)
    );
    second.step(250);
    assert_eq!(second.hash(), whole.hash());
    assert_eq!(second.meter_bits(), whole.meter_bits());
    assert_eq!(second.meter_bits().0, 301);

    // Another window, a 2D system, a system with no state, too few L particles.
    let mut q = p;
    q.meter_start = 0.01;
    let other = Sys::block(&q, 8, 16);
    other.step(350);
    assert_eq!(other.restore(&snap), St::Ok);
    assert_eq!(other.restore_meter(&meter), St::SnapshotIncompatible);
    assert!(message(other.0).contains("window"), "{}", message(other.0));
    let flat = Sys::area_fractions(&defaults(2), 0.05, 0.05, 1);
    assert_eq!(flat.restore_meter(&meter), St::WrongDimension);
    let mut size = 0;
    unsafe {
        assert_eq!(
            shaketray_meter_write(flat.0, null_mut(), 0, &mut size),
            St::WrongDimension
        );
        let mut empty = null_mut();
        assert_eq!(shaketray_new(&p, 10, &mut empty), St::Ok);
        let empty = Sys(empty);
        assert_eq!(empty.restore_meter(&meter), St::NotReady);
    }
    let lone = Sys::block(&p, 1, 16);
    assert_eq!(lone.restore_meter(&meter), St::NoValue);
}

#[test]
fn distinct_handles_step_on_different_threads_at_once() {
    let p = defaults(2);
    let run = move |seed: u64| {
        let sys = Sys::area_fractions(&p, 0.05, 0.05, seed);
        sys.step(200);
        sys.hash()
    };
    let alone: Vec<u64> = (1..=4).map(run).collect();
    let threads: Vec<_> = (1..=4)
        .map(|s| std::thread::spawn(move || run(s)))
        .collect();
    let together: Vec<u64> = threads.into_iter().map(|t| t.join().unwrap()).collect();
    assert_eq!(alone, together);
}

#[test]
fn a_system_in_caller_memory() {
    let p = defaults(2);
    let (mut size, mut align) = (0, 0);
    let mut sys = null_mut();
    unsafe {
        assert_eq!(
            shaketray_system_size(2, 1000, &mut size, &mut align),
            St::Ok
        );
        assert!(size > 800_000 && size < 2_000_000, "{size}");
        assert!(align <= 8);
        let mut memory = vec![0xffu64; size / 8 + 2];
        let base = memory.as_mut_ptr() as *mut core::ffi::c_void;
        assert_eq!(
            shaketray_init_in(base, size - 1, &p, 1000, &mut sys),
            St::BufferTooSmall
        );
        let odd = (base as *mut u8).add(4) as *mut core::ffi::c_void;
        assert_eq!(
            shaketray_init_in(odd, size, &p, 1000, &mut sys),
            St::InvalidArgument
        );
        assert!(sys.is_null());
        assert_eq!(shaketray_init_in(base, size, &p, 1000, &mut sys), St::Ok);
        assert_eq!(sys as *mut core::ffi::c_void, base);
        assert_eq!(shaketray_set_area_fractions(sys, 0.05, 0.05, 5), St::Ok);
        assert_eq!(shaketray_step(sys, 50), St::Ok);
        let reference = Sys::area_fractions(&p, 0.05, 0.05, 5);
        reference.step(50);
        let mut h = 0;
        assert_eq!(shaketray_state_hash(sys, &mut h), St::Ok);
        assert_eq!(h, reference.hash());
        assert_eq!(shaketray_free(sys), St::Ok);
        // The freed handle is still in the caller's memory: it is recognised.
        assert_eq!(shaketray_step(sys, 1), St::BadHandle);
        assert!(
            message(null()).contains("shaketray_free"),
            "{}",
            message(null())
        );
        assert_eq!(shaketray_free(sys), St::BadHandle);
    }
}

#[test]
fn systems_of_262144_particles() {
    // A 512 x 512 lattice of S particles, 1.2 cm apart, in both dimensions' large tier.
    let side = 512usize;
    let n = side * side;
    let spacing = 1.2;
    let mut p = defaults(2);
    p.box_size = side as f64 * spacing;
    let species = vec![1u8; n];
    let mut pos = Vec::with_capacity(2 * n);
    for i in 0..side {
        for j in 0..side {
            pos.push((i as f64 + 0.5) * spacing);
            pos.push((j as f64 + 0.5) * spacing);
        }
    }
    let vel: Vec<f64> = (0..2 * n)
        .map(|k| if k % 2 == 0 { 1.0 } else { 0.0 })
        .collect();
    unsafe {
        let sys = Sys::explicit(&p, &species, &pos, &vel, 0).unwrap();
        assert_eq!(sys.len(), n);
        sys.step(2);
        assert_eq!(sys.info().capacity, SHAKETRAY_MAX_PARTICLES as u64);
        let s = shaketray_set_explicit(
            sys.0,
            n + 1,
            species.as_ptr(),
            pos.as_ptr(),
            vel.as_ptr(),
            0,
        );
        assert_eq!(s, St::CapacityExceeded);
    }

    let mut p = defaults(1);
    p.box_size = n as f64 * spacing;
    let line: Vec<f64> = (0..n).map(|i| (i as f64 + 0.5) * spacing).collect();
    let still = vec![0.0; n];
    unsafe {
        let sys = Sys::explicit(&p, &species, &line, &still, 0).unwrap();
        sys.step(2);
        let mut x = 0.0;
        assert_eq!(shaketray_mean_large_spacing(sys.0, &mut x), St::NoValue);
    }
}

/// What the C ABI fuzz target found (ffi/fuzz/README.md, C1-C7), as plain tests.
#[test]
fn fuzz_findings_stay_fixed() {
    let (p1, p2) = (defaults(1), defaults(2));
    let explicit = |p: &shaketray_params, species: &[u8], x: &[f64], v: &[f64]| {
        Sys::explicit(p, species, x, v, 0).unwrap_or_else(|s| panic!("{s:?}: {}", message(null())))
    };

    // C1: counts that cannot fit are a placement that cannot succeed, refused at once
    // (30 L of 1 cm on a 20 cm line; 3000 L discs in a 40 cm box), not an invalid argument.
    for (p, n) in [(&p1, 30), (&p2, 3000)] {
        let mut last = String::new();
        let s = Sys::create(p, n, |sys| {
            let s = unsafe { shaketray_set_random(sys, n, 0, 1) };
            last = message(sys);
            s
        });
        assert_eq!(s.err(), Some(St::PlacementFailed), "{last}");
        assert!(last.contains("cannot be placed"), "{last}");
        if p.dimension == 2 {
            let small = Sys::area_fractions(p, 0.01, 0.01, 1);
            let s = unsafe { shaketray_set_random(small.0, n, 0, 1) };
            assert_eq!(s, St::PlacementFailed, "{}", message(small.0));
        }
    }

    // C2: writing a snapshot of a system without a state leaves the buffer alone.
    let mut sys = null_mut();
    assert_eq!(unsafe { shaketray_new(&p2, 10, &mut sys) }, St::Ok);
    let empty = Sys(sys);
    let mut size = 0;
    let s = unsafe { shaketray_snapshot_write(empty.0, null_mut(), 0, &mut size) };
    assert_eq!(s, St::Ok);
    let mut buf = vec![0xa5u8; size];
    let s = unsafe { shaketray_snapshot_write(empty.0, buf.as_mut_ptr(), size, null_mut()) };
    assert_eq!(s, St::NotReady);
    assert!(buf.iter().all(|&b| b == 0xa5), "the buffer was written");

    // C3 (1D and 2D): a stopped system answers NOT_READY to stepping, zero steps included.
    for (p, x, v) in [
        (&p1, &[0.0, 5.0][..], &[1e6, 0.0][..]),
        (&p2, &[0.0, 0.0, 5.0, 5.0][..], &[1e6, 0.0, 0.0, 0.0][..]),
    ] {
        let sys = explicit(p, &[0, 0], x, v);
        assert_eq!(unsafe { shaketray_step(sys.0, 1) }, St::SimulationFailed);
        assert_eq!(unsafe { shaketray_step(sys.0, 0) }, St::NotReady);
        assert_eq!(unsafe { shaketray_step(sys.0, 1) }, St::NotReady);
    }

    // C7: a refused snapshot leaves a stopped 1D system's meter as it was.
    let mut window = defaults(1);
    window.meter_start = 0.0;
    let stopped = explicit(&window, &[0, 0], &[0.0, 5.0], &[1e6, 0.0]);
    assert_eq!(
        unsafe { shaketray_step(stopped.0, 1) },
        St::SimulationFailed
    );
    let samples = |sys: &Sys| sys.info().meter_samples;
    let before = samples(&stopped);
    assert!(before > 0);
    assert_eq!(stopped.restore(b"SHAKETRY"), St::SnapshotTruncated);
    assert_eq!(
        samples(&stopped),
        before,
        "a refused snapshot reset the meter"
    );

    // C5: a snapshot of 400 particles piled on one point overflows the pair storage only
    // once loaded: SIMULATION_FAILED, and the system is left empty (documented).
    let n = 400;
    let x: Vec<f64> = (0..n)
        .flat_map(|i| [(i % 20) as f64 * 2.0, (i / 20) as f64 * 2.0])
        .collect();
    let lattice = explicit(&p2, &vec![0; n], &x, &vec![0.0; 2 * n]);
    let mut snap = lattice.snapshot();
    let coords = 168 + n;
    let first: [u8; 8] = snap[coords..coords + 8].try_into().unwrap();
    for k in 0..2 * n {
        snap[coords + 8 * k..coords + 8 * k + 8].copy_from_slice(&first);
    }
    let end = snap.len() - 8;
    let mut h = shaketray_kernel::hash::Fnv1a::new();
    h.bytes(&snap[..end]);
    snap[end..].copy_from_slice(&h.finish().to_le_bytes());
    let target = Sys::area_fractions(&p2, 0.05, 0.05, 1);
    assert_eq!(target.restore(&snap), St::SimulationFailed);
    assert!(
        message(target.0).contains("overflow"),
        "{}",
        message(target.0)
    );
    assert!(!target.info().ready && target.len() == 0);
}

/// The params struct of an older header: everything up to `overlap_limit`, without the
/// two placement fields that follow it in this version.
#[repr(C)]
#[derive(Clone, Copy)]
struct OldParams {
    size: u32,
    dimension: u32,
    box_size: f64,
    dt: f64,
    stiffness: f64,
    amplitude: f64,
    frequency: f64,
    species: [shaketray_species_params; 2],
    restitution: [[f64; 2]; 2],
    meter_start: f64,
    meter_end: f64,
    neighbour_skin: f64,
    overlap_limit: f64,
}

/// An old struct followed by bytes the library must never touch.
#[repr(C)]
struct Guarded<T> {
    value: T,
    guard: [u64; 8],
}

const GUARD: u64 = 0xa5a5_a5a5_a5a5_a5a5;

#[test]
fn an_older_smaller_struct_is_read_and_written_only_for_its_bytes() {
    assert_eq!(size_of::<OldParams>() + 16, size_of::<shaketray_params>());
    let mut old = Guarded {
        value: unsafe { MaybeUninit::<OldParams>::zeroed().assume_init() },
        guard: [GUARD; 8],
    };
    old.value.size = size_of::<OldParams>() as u32;
    let old_ptr = &mut old.value as *mut OldParams as *mut shaketray_params;
    unsafe {
        // The defaults fill what the old struct has, and nothing past it.
        assert_eq!(shaketray_params_default(2, old_ptr), St::Ok);
        assert_eq!(old.guard, [GUARD; 8], "written past the old struct");
        assert_eq!(old.value.size as usize, size_of::<OldParams>(), "size kept");
        assert_eq!((old.value.box_size, old.value.overlap_limit), (40.0, 0.9));
        // A system made from it has the caller's fields and the defaults for the rest.
        old.value.box_size = 30.0;
        let mut sys = null_mut();
        assert_eq!(
            shaketray_new(old_ptr, 100, &mut sys),
            St::Ok,
            "{}",
            message(null())
        );
        let sys = Sys(sys);
        let mut now = defaults(1);
        assert_eq!(shaketray_get_params(sys.0, &mut now), St::Ok);
        assert_eq!(now.size as usize, size_of::<shaketray_params>());
        assert_eq!((now.dimension, now.box_size), (2, 30.0));
        assert_eq!(
            (now.placement_tolerance, now.placement_max_iterations),
            (0.01, 100_000),
            "defaults for the fields the old struct lacks"
        );
        // Reading back into the old struct writes only its bytes.
        old.value.box_size = 0.0;
        assert_eq!(shaketray_get_params(sys.0, old_ptr), St::Ok);
        assert_eq!((old.value.box_size, old.guard), (30.0, [GUARD; 8]));

        // The same for an output struct: counters of an old size, here two fields.
        assert_eq!(shaketray_set_area_fractions(sys.0, 0.1, 0.1, 1), St::Ok);
        sys.step(10);
        #[repr(C)]
        struct OldCounters {
            size: u32,
            contacts: u64,
        }
        let mut c = Guarded {
            value: OldCounters {
                size: size_of::<OldCounters>() as u32,
                contacts: u64::MAX,
            },
            guard: [GUARD; 8],
        };
        let c_ptr = &mut c.value as *mut OldCounters as *mut shaketray_counters;
        assert_eq!(shaketray_get_counters(sys.0, c_ptr), St::Ok);
        assert_eq!(c.value.contacts, sys.counters().contacts);
        assert_eq!((c.value.size, c.guard), (16, [GUARD; 8]));
    }
}

#[test]
fn an_unknown_struct_size_is_refused_and_nothing_is_touched() {
    let p = defaults(2);
    let sys = Sys::area_fractions(&p, 0.05, 0.05, 1);
    let current = size_of::<shaketray_params>() as u32;
    // A newer, larger struct; no size at all; sizes that no version has.
    for size in [current + 8, 0, 4, 12, u32::MAX] {
        let mut bigger = Guarded {
            value: defaults(2),
            guard: [GUARD; 8],
        };
        bigger.value.size = size;
        bigger.value.box_size = -1.0;
        let before = bigger.value;
        let mut out = null_mut();
        unsafe {
            assert_eq!(
                shaketray_new(&bigger.value, 10, &mut out),
                St::UnknownStructSize
            );
            assert!(out.is_null());
            let text = message(null());
            assert!(text.contains(&format!("params->size = {size}")), "{text}");
            assert_eq!(
                shaketray_params_default(2, &mut bigger.value),
                St::UnknownStructSize
            );
            assert_eq!(
                shaketray_get_params(sys.0, &mut bigger.value),
                St::UnknownStructSize
            );
            assert!(message(sys.0).contains("out->size"), "{}", message(sys.0));
        }
        assert_eq!(bigger.value, before, "size {size}: the struct was written");
        assert_eq!(bigger.guard, [GUARD; 8]);
        let mut info = shaketray_info {
            size,
            ..shaketray_info::default()
        };
        assert_eq!(
            unsafe { shaketray_get_info(sys.0, &mut info) },
            St::UnknownStructSize
        );
        assert_eq!(info.particles, 0, "size {size}: info written");
    }
    assert!(
        message(sys.0).contains("newer shaketray.h"),
        "{}",
        message(sys.0)
    );
}

#[test]
fn the_profile_says_where_the_time_went() {
    let p = defaults(2);
    let sys = Sys::area_fractions(&p, 0.3, 0.25, 1);
    let profile = |sys: &Sys| {
        let mut out = shaketray_profile::default();
        assert_eq!(unsafe { shaketray_get_profile(sys.0, &mut out) }, St::Ok);
        out
    };
    let placed = profile(&sys);
    assert_eq!((placed.steps, placed.step_seconds), (0, 0.0));
    assert!(placed.placement_seconds > 0.0, "{placed:?}");
    sys.step(200);
    let mut phi = 0.0;
    for _ in 0..3 {
        assert_eq!(
            unsafe { shaketray_order_parameter(sys.0, 40, &mut phi) },
            St::Ok
        );
    }
    let t = profile(&sys);
    assert_eq!((t.steps, t.order_parameter_calls), (200, 3));
    let phases = t.neighbour_seconds + t.force_seconds + t.integration_seconds;
    assert!(t.neighbour_seconds > 0.0 && t.force_seconds > 0.0 && t.integration_seconds > 0.0);
    assert!(
        phases <= t.step_seconds && t.order_parameter_seconds > 0.0,
        "{t:?}"
    );
    assert_eq!(
        (t.meter_seconds, t.placement_seconds),
        (0.0, placed.placement_seconds)
    );
    // A new state starts a new profile; the timed steps gave the untimed kernel's bits.
    let mut kernel = zeroed::<Paper2D>();
    let params = Params::paper_2d();
    let counts = params.counts_for_area_fractions(0.3, 0.25).unwrap();
    kernel
        .init_random(&params, counts, 1, &PlacementOptions::default())
        .unwrap();
    kernel.step(200).unwrap();
    assert_eq!(sys.hash(), kernel.state_hash());
    assert_eq!(
        unsafe { shaketray_set_area_fractions(sys.0, 0.1, 0.1, 2) },
        St::Ok
    );
    assert_eq!(profile(&sys).steps, 0);
    // 1D: the meter's sampling is timed too.
    let mut p1 = defaults(1);
    p1.meter_start = 0.0;
    let line = Sys::block(&p1, 8, 16);
    line.step(100);
    let t = profile(&line);
    assert_eq!(t.steps, 100);
    assert!(
        t.meter_seconds > 0.0 && t.meter_seconds < t.step_seconds,
        "{t:?}"
    );
}

#[test]
fn a_step_past_the_largest_step_count_is_refused() {
    let p = defaults(2);
    let sys = Sys::explicit(&p, &[0], &[1.0, 1.0], &[0.0, 0.0], u64::MAX - 1).unwrap();
    let hash = sys.hash();
    assert_eq!(unsafe { shaketray_step(sys.0, 2) }, St::InvalidArgument);
    assert!(
        message(sys.0).contains("largest step count"),
        "{}",
        message(sys.0)
    );
    assert_eq!(
        (sys.hash(), sys.info().step, sys.info().ready),
        (hash, u64::MAX - 1, true)
    );
    sys.step(1);
    assert_eq!(sys.info().step, u64::MAX);
    assert_eq!(unsafe { shaketray_step(sys.0, 1) }, St::InvalidArgument);
    // The same for a 1D system, which samples its meter step by step.
    let p1 = defaults(1);
    let line = Sys::explicit(&p1, &[0, 0], &[1.0, 5.0], &[0.0, 0.0], u64::MAX - 1).unwrap();
    assert_eq!(unsafe { shaketray_step(line.0, 2) }, St::InvalidArgument);
    assert_eq!(line.info().step, u64::MAX - 1);
}

#[test]
fn a_1d_state_with_large_particles_out_of_line_order_has_no_x_ave() {
    let mut p = defaults(1);
    p.meter_start = 0.0;
    // L at 1, 9, 5 (index order): 5 comes back past 9, so L_first..L_last is no block.
    let x = [1.0, 9.0, 5.0, 15.0];
    let sys = Sys::explicit(&p, &[0, 0, 0, 1], &x, &[0.0; 4], 0).unwrap();
    sys.step(10);
    let mut v = 0.0;
    unsafe {
        assert_eq!(shaketray_large_spacing(sys.0, &mut v), St::NoValue);
        assert!(message(sys.0).contains("particle 2"), "{}", message(sys.0));
        assert_eq!(shaketray_mean_large_spacing(sys.0, &mut v), St::NoValue);
        assert!(
            message(sys.0).contains("along the line"),
            "{}",
            message(sys.0)
        );
    }
    assert_eq!(sys.info().meter_samples, 0);
    // In line order, starting anywhere on the ring: fine.
    let x = [9.0, 15.0, 1.0, 5.0];
    let sys = Sys::explicit(&p, &[0, 0, 0, 1], &x, &[0.0; 4], 0).unwrap();
    sys.step(10);
    unsafe { assert_eq!(shaketray_mean_large_spacing(sys.0, &mut v), St::Ok) };
    assert_eq!(sys.info().meter_samples, 11);
}

#[test]
fn a_random_1d_state_numbers_its_large_particles_along_the_line() {
    let mut p = defaults(1);
    p.meter_start = 0.0;
    let sys = Sys::create(&p, 14, |s| unsafe { shaketray_set_random(s, 6, 8, 3) }).unwrap();
    let (x, species) = (sys.positions(), sys.species());
    assert_eq!(&species[..6], &[0; 6]);
    assert!(x[..6].windows(2).all(|w| w[0] < w[1]), "L: {:?}", &x[..6]);
    assert!(x[6..].windows(2).all(|w| w[0] < w[1]), "S: {:?}", &x[6..]);
    let mut v = 0.0;
    unsafe { assert_eq!(shaketray_large_spacing(sys.0, &mut v), St::Ok) };
    assert!((v - (x[5] - x[0]) / 5.0).abs() < 1e-12, "{v}");
    assert_eq!(sys.info().meter_samples, 1);
    drop(Sys::new(&p, 10));
}
