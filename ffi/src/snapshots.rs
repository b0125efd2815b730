//! Snapshots of a system and of its 1D meter, into and out of caller buffers.

use super::*;

// ---------------------------------------------------------------------------------------
// Snapshots.

/// Write a snapshot of the whole state into `buf` (`len` bytes): the kernel's snapshot
/// format (`kernel/src/snapshot.rs`; 176 + 49 n bytes in 2D, 176 + 25 n in 1D, with a
/// checksum), readable by the Rust kernel too. `size`, if not NULL, receives the bytes
/// needed (also when `buf` is too small); query it with `buf` NULL and `len` 0. The 1D
/// meter's running sums are not part of a snapshot: save them with
/// `shaketray_meter_write`.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_NOT_READY` (no state to write) or
/// `SHAKETRAY_STATUS_BUFFER_TOO_SMALL`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_snapshot_write(
    sys: *const shaketray_system,
    buf: *mut u8,
    len: usize,
    size: *mut usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract), and the *array* and
    // *output* promises for `buf` (`len` bytes) and `size`, which are `write_sized`'s
    // contract.
    unsafe {
        run_read(sys, |e| {
            let ready = if e.is_ready() {
                Ok(())
            } else {
                Err(Error::NotReady.into())
            };
            write_sized(buf, len, size, e.snapshot_size(), ready, |b| {
                e.write_snapshot(b)
            })
        })
    }
}

/// The `*_write` calls' convention: `size`, if not NULL, receives `needed`; a `buf` that is
/// not NULL must hold `needed` bytes and, unless `ready` refuses, receives what `write`
/// writes. Nothing of the caller's bytes is touched on a refusal.
///
/// # Safety
/// `buf` is NULL or valid for `len` writes, in memory disjoint from the handle's; `size` is
/// NULL or valid for one write.
pub(crate) unsafe fn write_sized(
    buf: *mut u8,
    len: usize,
    size: *mut usize,
    needed: usize,
    ready: Result<(), Failure>,
    write: impl FnOnce(&mut [u8]) -> Result<usize, Error>,
) -> Result<(), Failure> {
    // SAFETY: `size` is NULL or valid for one write, this function's contract and
    // `put_opt`'s.
    unsafe { put_opt(size, "size", needed)? };
    if let Some(buf) = out_buffer(buf, len, needed, "buf")? {
        ready?;
        // The caller's bytes may be uninitialised: zero them before lending them out.
        // SAFETY: `out_buffer` found `buf` non-NULL and `len` >= `needed`, and the caller
        // promises `len` writable bytes at it, its own memory, disjoint from the handle
        // that `write` reads; once zeroed they are initialised, and the slice ends with
        // this call.
        unsafe {
            core::ptr::write_bytes(buf, 0, needed);
            write(core::slice::from_raw_parts_mut(buf, needed))?;
        }
    }
    Ok(())
}

/// Replace the state by the snapshot in `buf` (`len` bytes, exactly a snapshot), written
/// by `shaketray_snapshot_write` or the Rust kernel. Stepping on is bit-identical to never
/// having stopped. The snapshot brings its physical parameters; the handle keeps its
/// meter window and placement options. Everything is checked before anything is changed:
/// a snapshot refused with a `SHAKETRAY_STATUS_SNAPSHOT_*` status leaves the system as it
/// was. The one exception is `SHAKETRAY_STATUS_SIMULATION_FAILED`: the particles in
/// contact overflow this system's pair storage, which shows only once the state is loaded
/// (hundreds of particles piled on one point: no state a run reaches); the system is then
/// left empty (not ready). The 1D meter restarts empty at the
/// restored step, so its averages equal an uninterrupted run's only when the snapshot was
/// taken no later than the window's start tau; for a later snapshot, restore the meter
/// saved with it (`shaketray_meter_restore`) next.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED`,
/// `SHAKETRAY_STATUS_SNAPSHOT_CORRUPT`, `SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE` or
/// `SHAKETRAY_STATUS_SIMULATION_FAILED` (see above).
#[no_mangle]
pub unsafe extern "C" fn shaketray_snapshot_restore(
    sys: *mut shaketray_system,
    buf: *const u8,
    len: usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_on`'s contract) and the *array* promise
    // for `buf` (`len` readable bytes, `input_slice`'s contract); the slice does not
    // outlive the call.
    unsafe {
        run_on(sys, |e| {
            let bytes = input_slice(buf, len, "buf")?;
            Ok(e.restore_snapshot(bytes)?)
        })
    }
}

/// Write the 1D meter's running sums (the saved-state format of the kernel's
/// `AgglutinationMeter`, `kernel/src/meter.rs`: 68 + 8 N_L bytes once the window has
/// started, 68 before, with a checksum) into `buf` (`len` bytes). With a snapshot written
/// at the same step, it lets a run stopped inside the window [tau, T] continue
/// bit-exactly: restore the snapshot, then the meter (`shaketray_meter_restore`). `size`,
/// if not NULL, receives the bytes needed (also when `buf` is too small); query it with
/// `buf` NULL and `len` 0.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION` (a 2D system),
/// `SHAKETRAY_STATUS_NOT_READY` (no state), `SHAKETRAY_STATUS_NO_VALUE` (fewer than 2 L
/// particles: no meter runs), `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (more L particles than
/// the meter holds) or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_meter_write(
    sys: *const shaketray_system,
    buf: *mut u8,
    len: usize,
    size: *mut usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_read`'s contract), and the *array* and
    // *output* promises for `buf` (`len` bytes) and `size`, which are `write_sized`'s
    // contract.
    unsafe {
        run_read(sys, |e| {
            running_meter(e, "the meter's saved state")?;
            write_sized(buf, len, size, e.meter_size(), Ok(()), |b| e.write_meter(b))
        })
    }
}

/// Replace the 1D meter's running sums by the saved state in `buf` (`len` bytes, exactly
/// what `shaketray_meter_write` wrote). It must continue the system as it stands: same
/// window (tau, T and dt), saved at the system's step (the step of the snapshot just
/// restored), and following as many L particles. Everything is checked before anything is
/// changed: a refused state leaves the meter as it was.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_NOT_READY`, `SHAKETRAY_STATUS_NO_VALUE`,
/// `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (as for `shaketray_meter_write`),
/// `SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED`, `SHAKETRAY_STATUS_SNAPSHOT_CORRUPT` (damaged
/// bytes) or `SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE` (another format version, another
/// window, saved at another step, or for another number of L particles).
#[no_mangle]
pub unsafe extern "C" fn shaketray_meter_restore(
    sys: *mut shaketray_system,
    buf: *const u8,
    len: usize,
) -> shaketray_status {
    // SAFETY: the *handle* promise for `sys` (`run_on`'s contract) and the *array* promise
    // for `buf` (`len` readable bytes, `input_slice`'s contract); the slice does not
    // outlive the call.
    unsafe {
        run_on(sys, |e| {
            running_meter(e, "restoring the meter")?;
            let bytes = input_slice(buf, len, "buf")?;
            e.restore_meter(bytes)
        })
    }
}
