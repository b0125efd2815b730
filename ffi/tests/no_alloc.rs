//! A system in caller memory never allocates: creating it, setting every kind of state,
//! stepping, reading, snapshots, and the error paths (whose messages live in fixed
//! storage). The allocator of this test binary counts this thread's allocations.

use core::ffi::c_char;
use core::ptr::{null, null_mut};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::mem::MaybeUninit;

use shaketray::*;

struct Counting;

thread_local! {
    static ALLOCATIONS: Cell<u64> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|n| n.set(n.get() + 1));
        System.alloc(layout)
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        System.dealloc(ptr, layout)
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> u64 {
    ALLOCATIONS.with(|n| n.get())
}

type St = shaketray_status;

#[test]
fn the_in_place_form_never_allocates() {
    // Everything the calls below need is made first.
    let mut p = MaybeUninit::<shaketray_params>::zeroed();
    let mut line_p = MaybeUninit::<shaketray_params>::zeroed();
    let (mut size, mut align, mut line_size) = (0, 0, 0);
    let (mut info, mut profile) = (shaketray_info::default(), shaketray_profile::default());
    unsafe {
        (*p.as_mut_ptr()).size = size_of::<shaketray_params>() as u32;
        (*line_p.as_mut_ptr()).size = size_of::<shaketray_params>() as u32;
        assert_eq!(shaketray_params_default(2, p.as_mut_ptr()), St::Ok);
        assert_eq!(shaketray_params_default(1, line_p.as_mut_ptr()), St::Ok);
        assert_eq!(shaketray_system_size(2, 600, &mut size, &mut align), St::Ok);
        assert_eq!(
            shaketray_system_size(1, 24, &mut line_size, &mut align),
            St::Ok
        );
    }
    let (p, mut line_p) = unsafe { (p.assume_init(), line_p.assume_init()) };
    line_p.meter_start = 0.001;
    line_p.meter_end = 0.002;
    let mut memory = vec![0u64; size / 8 + 1];
    let mut line_memory = vec![0u64; line_size / 8 + 1];
    let mut positions = vec![0.0f64; 2 * 600];
    let mut codes = vec![0u8; 600];
    let mut snapshot = vec![0u8; 176 + 49 * 600];
    let mut text = [0 as c_char; 512];
    let species = [0u8, 1, 1];
    let xs = [1.0, 1.0, 5.0, 5.0, 9.0, 9.0];
    let vs = [0.0; 6];

    let before = allocations();
    unsafe {
        let mut sys = null_mut();
        let base = memory.as_mut_ptr() as *mut core::ffi::c_void;
        assert_eq!(shaketray_init_in(base, size, &p, 600, &mut sys), St::Ok);
        assert_eq!(shaketray_step(sys, 1), St::NotReady);
        assert_eq!(shaketray_set_area_fractions(sys, 0.05, 0.05, 7), St::Ok);
        assert_eq!(shaketray_step(sys, 20), St::Ok);
        let (mut phi, mut hash, mut needed, mut written) = (0.0, 0, 0, 0);
        assert_eq!(shaketray_order_parameter(sys, 40, &mut phi), St::Ok);
        assert_eq!(shaketray_state_hash(sys, &mut hash), St::Ok);
        // The reads of structs and the timing clock allocate nothing either.
        assert_eq!(shaketray_get_info(sys, &mut info), St::Ok);
        assert_eq!(shaketray_get_profile(sys, &mut profile), St::Ok);
        assert_eq!((info.step, profile.steps), (20, 20));
        let status = shaketray_copy_positions(sys, positions.as_mut_ptr(), 1, &mut needed);
        assert_eq!(status, St::BufferTooSmall);
        let status =
            shaketray_copy_positions(sys, positions.as_mut_ptr(), positions.len(), null_mut());
        assert_eq!(status, St::Ok);
        let status = shaketray_copy_species(sys, codes.as_mut_ptr(), codes.len(), null_mut());
        assert_eq!(status, St::Ok);
        let status =
            shaketray_snapshot_write(sys, snapshot.as_mut_ptr(), snapshot.len(), &mut written);
        assert_eq!(status, St::Ok);
        assert_eq!(
            shaketray_snapshot_restore(sys, snapshot.as_ptr(), written),
            St::Ok
        );
        assert_eq!(
            shaketray_snapshot_restore(sys, snapshot.as_ptr(), 9),
            St::SnapshotTruncated
        );
        assert_eq!(
            shaketray_mean_large_spacing(sys, &mut phi),
            St::WrongDimension
        );
        assert_eq!(shaketray_set_random(sys, 9000, 0, 1), St::CapacityExceeded);
        let status = shaketray_set_explicit(sys, 3, species.as_ptr(), xs.as_ptr(), vs.as_ptr(), 0);
        assert_eq!(status, St::Ok);
        let status = shaketray_last_error(sys, text.as_mut_ptr(), text.len(), null_mut());
        assert_eq!(status, St::Ok);
        assert_eq!(shaketray_free(sys), St::Ok);
        assert_eq!(shaketray_step(sys, 1), St::BadHandle);
        assert_eq!(shaketray_step(null_mut(), 1), St::NullPointer);
        assert_eq!(
            shaketray_last_error(null(), text.as_mut_ptr(), 4, null_mut()),
            St::BufferTooSmall
        );

        // 1D, with the meter sampling every step.
        let mut line = null_mut();
        let base = line_memory.as_mut_ptr() as *mut core::ffi::c_void;
        assert_eq!(
            shaketray_init_in(base, line_size, &line_p, 24, &mut line),
            St::Ok
        );
        assert_eq!(shaketray_set_block(line, 8, 16), St::Ok);
        assert_eq!(shaketray_step(line, 30), St::Ok);
        let (mut mean, mut msd) = (0.0, 0.0);
        assert_eq!(shaketray_mean_large_spacing(line, &mut mean), St::Ok);
        assert_eq!(shaketray_msd(line, &mut msd), St::Ok);
        assert_eq!(shaketray_free(line), St::Ok);
    }
    assert_eq!(allocations() - before, 0, "the in-place form allocated");

    // The counter sees the library's allocations: shaketray_new makes one.
    let mut sys = null_mut();
    assert_eq!(unsafe { shaketray_new(&p, 10, &mut sys) }, St::Ok);
    assert_eq!(allocations() - before, 1);
    assert_eq!(unsafe { shaketray_free(sys) }, St::Ok);
}
