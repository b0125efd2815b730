//! # shaketray-ffi: the C ABI of shaketray
//!
//! `libshaketray.so` / `libshaketray.a` and the header `include/shaketray.h`, which
//! cbindgen generates from this file (`ffi/cbindgen.toml`; `ffi/tests/header.rs` fails
//! when the committed header is stale, and `SHAKETRAY_BLESS=1 cargo test -p shaketray-ffi
//! --test header` rewrites it). The conventions (statuses, ownership, threads, buffers,
//! versioning of the params struct) are in the header's preamble, in `cbindgen.toml`.
//!
//! Every entry point checks its arguments, runs inside `catch_unwind` and returns a
//! [`shaketray_status`]; the detailed message of a failure is recorded on the handle (or,
//! for calls without one, on the calling thread) for `shaketray_last_error`.
#![allow(non_camel_case_types)]
// Each function's documentation (which becomes the header) states what its pointers must be.
#![allow(clippy::missing_safety_doc)]
// A failure carries its message in fixed storage so that no error path allocates (callers
// of `shaketray_init_in` may have no heap); it is only ever built on failure.
#![allow(clippy::result_large_err)]

mod engine;
mod message;

use core::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use shaketray_kernel::{Counts, Error, Params, PlacementOptions, Settings, Species, SpeciesParams};

use engine::{Config, Engine, Head, Init, Reading};
use message::{fail, panic_failure, record_thread, thread_message, Failure};

/// Major version of the library this header belongs to; `shaketray_version()` gives the
/// version of the library loaded at run time ("MAJOR.MINOR.PATCH"). Within 0.x a new minor
/// version may change the ABI, so the SONAME is libshaketray.so.0.MINOR.
pub const SHAKETRAY_VERSION_MAJOR: u32 = 0;

/// Minor version of the library this header belongs to.
pub const SHAKETRAY_VERSION_MINOR: u32 = 1;

/// Patch version of the library this header belongs to.
pub const SHAKETRAY_VERSION_PATCH: u32 = 0;

// The header's version macros are these literals (cbindgen cannot evaluate env!): a version
// bump in Cargo.toml that forgets them fails to compile here.
const _: () = assert!(
    SHAKETRAY_VERSION_MAJOR == decimal(env!("CARGO_PKG_VERSION_MAJOR"))
        && SHAKETRAY_VERSION_MINOR == decimal(env!("CARGO_PKG_VERSION_MINOR"))
        && SHAKETRAY_VERSION_PATCH == decimal(env!("CARGO_PKG_VERSION_PATCH")),
    "SHAKETRAY_VERSION_* differ from the crate version: update them and regenerate the header"
);

/// The value of a string of decimal digits, at compile time.
const fn decimal(digits: &str) -> u32 {
    let bytes = digits.as_bytes();
    let mut value = 0u32;
    let mut i = 0;
    while i < bytes.len() {
        assert!(
            bytes[i].is_ascii_digit(),
            "a version component is not a number"
        );
        value = value * 10 + (bytes[i] - b'0') as u32;
        i += 1;
    }
    value
}

/// Largest number of particles a system can hold, in 1D and in 2D.
pub const SHAKETRAY_MAX_PARTICLES: usize = 262_144;
const _: () = assert!(SHAKETRAY_MAX_PARTICLES == engine::MAX_PARTICLES);

/// Species code of a large, heavy particle (L) in species arrays and in `species[]`.
pub const SHAKETRAY_SPECIES_LARGE: u8 = 0;

/// Species code of a small, light particle (S).
pub const SHAKETRAY_SPECIES_SMALL: u8 = 1;

/// Status of a call. `SHAKETRAY_STATUS_OK` (0) is success; every other value says what
/// went wrong, `shaketray_status_message` turns it into a sentence and
/// `shaketray_last_error` gives the detailed message of the failure (with the values
/// involved, e.g. "mass m_S = -2 must be positive").
#[repr(i32)]
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum shaketray_status {
    /// Success.
    Ok = 0,
    /// A pointer argument that must not be NULL is NULL.
    NullPointer = 1,
    /// An argument other than the params struct is invalid: a dimension other than 1 or
    /// 2, an area fraction outside [0, 1), a species code other than 0 or 1, a non-finite
    /// position or velocity, a misaligned pointer, M = 0, a step count past the largest
    /// (2^64 - 1), ...
    InvalidArgument = 2,
    /// A field of the params struct is invalid.
    InvalidParams = 3,
    /// The observable exists only in the other dimension (Phi is 2D; x_ave^L, the MSD
    /// and the L spacing are 1D), or a snapshot of a 1D system was given to a 2D one.
    WrongDimension = 4,
    /// More particles than the system (or any system: `SHAKETRAY_MAX_PARTICLES`) holds,
    /// an M x M grid larger than the system's cell capacity, or more L particles than
    /// the 1D meter holds.
    CapacityExceeded = 5,
    /// A caller buffer is smaller than needed (nothing was written to it, except by
    /// `shaketray_last_error`, which writes what fits). The size needed was stored if the
    /// call takes a size pointer.
    BufferTooSmall = 6,
    /// The random placement could not reach the density without overlaps, or the 1D
    /// block state does not fit on the line.
    PlacementFailed = 7,
    /// The system holds no state (none set yet, or setting it failed), or an earlier step
    /// failed and the system stopped.
    NotReady = 8,
    /// A step failed (non-finite velocity, overlap past the limit, runaway move, pair
    /// storage overflow); the system stops (then answers `SHAKETRAY_STATUS_NOT_READY` to
    /// stepping) and its state is that of the failing step, for inspection.
    SimulationFailed = 9,
    /// The value is not defined yet or for this state: x_ave^L or the MSD before the
    /// first step of the window [tau, T], or the L spacing with fewer than two L
    /// particles or with L particles not numbered along the line.
    NoValue = 10,
    /// A snapshot is shorter than its header says.
    SnapshotTruncated = 11,
    /// A snapshot is damaged: bad magic, checksum mismatch, or contents that decode to an
    /// invalid state.
    SnapshotCorrupt = 12,
    /// A snapshot is intact but cannot be loaded here: another format version, the other
    /// dimension, or more particles than this system's capacity.
    SnapshotIncompatible = 13,
    /// `sys` does not point to a live handle (released by `shaketray_free`, never
    /// created, or overwritten). Detection is best effort: using a freed allocated handle
    /// is the caller's error.
    BadHandle = 14,
    /// The library could not allocate the system (`shaketray_new` only).
    OutOfMemory = 15,
    /// A bug: a panic inside the library was caught at the boundary. The handle it
    /// happened on refuses every later call except `shaketray_last_error` and
    /// `shaketray_free`.
    Panic = 16,
    /// A struct's `size` field is not one this library knows: not set (0, or garbage:
    /// set it to `sizeof` the struct before the call), not a multiple of 8, or larger
    /// than this library's struct (a program built against a newer header than the
    /// library it runs with). Nothing was read or written.
    UnknownStructSize = 17,
}

/// Every status code with its name and its sentence, in code order.
const STATUS_TEXT: [(shaketray_status, &CStr, &CStr); 18] = {
    use shaketray_status as S;
    [
        (S::Ok, c"SHAKETRAY_STATUS_OK", c"success"),
        (
            S::NullPointer,
            c"SHAKETRAY_STATUS_NULL_POINTER",
            c"a required pointer argument is NULL",
        ),
        (
            S::InvalidArgument,
            c"SHAKETRAY_STATUS_INVALID_ARGUMENT",
            c"an argument is invalid",
        ),
        (
            S::InvalidParams,
            c"SHAKETRAY_STATUS_INVALID_PARAMS",
            c"a field of the params struct is invalid",
        ),
        (
            S::WrongDimension,
            c"SHAKETRAY_STATUS_WRONG_DIMENSION",
            c"the quantity exists only in the other dimension",
        ),
        (
            S::CapacityExceeded,
            c"SHAKETRAY_STATUS_CAPACITY_EXCEEDED",
            c"more than the system's capacity was requested",
        ),
        (
            S::BufferTooSmall,
            c"SHAKETRAY_STATUS_BUFFER_TOO_SMALL",
            c"the buffer is too small",
        ),
        (
            S::PlacementFailed,
            c"SHAKETRAY_STATUS_PLACEMENT_FAILED",
            c"the initial state could not be built at this density",
        ),
        (
            S::NotReady,
            c"SHAKETRAY_STATUS_NOT_READY",
            c"the system holds no state, or an earlier step failed",
        ),
        (
            S::SimulationFailed,
            c"SHAKETRAY_STATUS_SIMULATION_FAILED",
            c"a step failed and the system stopped",
        ),
        (
            S::NoValue,
            c"SHAKETRAY_STATUS_NO_VALUE",
            c"the value is not defined (yet) for this state",
        ),
        (
            S::SnapshotTruncated,
            c"SHAKETRAY_STATUS_SNAPSHOT_TRUNCATED",
            c"the snapshot is truncated",
        ),
        (
            S::SnapshotCorrupt,
            c"SHAKETRAY_STATUS_SNAPSHOT_CORRUPT",
            c"the snapshot is corrupted",
        ),
        (
            S::SnapshotIncompatible,
            c"SHAKETRAY_STATUS_SNAPSHOT_INCOMPATIBLE",
            c"the snapshot does not fit this system (version, dimension or capacity)",
        ),
        (
            S::BadHandle,
            c"SHAKETRAY_STATUS_BAD_HANDLE",
            c"not a live shaketray handle",
        ),
        (
            S::OutOfMemory,
            c"SHAKETRAY_STATUS_OUT_OF_MEMORY",
            c"out of memory",
        ),
        (
            S::Panic,
            c"SHAKETRAY_STATUS_PANIC",
            c"internal error (a panic was caught); please report it",
        ),
        (
            S::UnknownStructSize,
            c"SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE",
            c"a struct's size field is not set, or is not a size this library knows",
        ),
    ]
};

/// Properties of one species.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct shaketray_species_params {
    /// Mass m, g (> 0).
    pub mass: f64,
    /// Diameter D, cm (> 0).
    pub diameter: f64,
    /// Viscous tray friction mu, g/s (>= 0), Eq. 2 of the paper.
    pub tray_friction: f64,
}

/// Every parameter of a system. Set `size` to `sizeof(shaketray_params)`, fill the rest
/// with `shaketray_params_default` and change the fields you need (see "Structs" above:
/// a library reads only the first `size` bytes, so a program built against an older,
/// shorter struct keeps working, with defaults for the fields it does not know).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct shaketray_params {
    /// `sizeof(shaketray_params)`, set by the caller before any call that takes the struct.
    pub size: u32,
    /// 1 (a ring of length W) or 2 (a W x W torus).
    pub dimension: u32,
    /// Box side W, cm (default 40 in 2D, 20 in 1D).
    pub box_size: f64,
    /// Time step dt, s (default 1e-4); must resolve the shortest contact with >= 10 steps.
    pub dt: f64,
    /// Elastic constant k, dyn/cm (default 1e4).
    pub stiffness: f64,
    /// Tray amplitude A, cm (default 10).
    pub amplitude: f64,
    /// Tray frequency nu, Hz (default 2).
    pub frequency: f64,
    /// `species[0]` is L (default m = 1 g, D = 1 cm, mu = 1 g/s), `species[1]` is S
    /// (default m = 0.025 g, D = 0.5 cm, mu = 1 g/s).
    pub species: [shaketray_species_params; 2],
    /// Coefficients of restitution e, `restitution[i][j]` for species i and j, in (0, 1];
    /// must be symmetric (default e_LL = 0.2, e_LS = e_SL = 0.5, e_SS = 0.9).
    pub restitution: [[f64; 2]; 2],
    /// Start tau of the 1D averaging window of x_ave^L and the MSD, s (default 100).
    pub meter_start: f64,
    /// End T of that window, s (default 200); 0 <= meter_start <= meter_end.
    pub meter_end: f64,
    /// Neighbour-list skin, cm; 0 (the default) means 0.35 of the larger diameter, and
    /// at most (W/2 - D_max)/2. Changes speed only, never results.
    pub neighbour_skin: f64,
    /// Deepest pair overlap a step accepts, as a fraction of the pair's contact distance,
    /// in (0, 1) (default 0.9); a deeper one stops the run with
    /// `SHAKETRAY_STATUS_SIMULATION_FAILED`.
    pub overlap_limit: f64,
    /// Largest overlap the random placement leaves, as a fraction of the pair's smaller
    /// diameter (> 0, default 0.01).
    pub placement_tolerance: f64,
    /// Relaxation iterations the random placement tries before
    /// `SHAKETRAY_STATUS_PLACEMENT_FAILED` (default 100000).
    pub placement_max_iterations: u32,
}

/// Work counters of a system, read with `shaketray_get_counters` (set `size` first).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct shaketray_counters {
    /// `sizeof(shaketray_counters)`, set by the caller.
    pub size: u32,
    /// Pairs in contact at the last force evaluation.
    pub contacts: u64,
    /// Pairs held in the neighbour list.
    pub listed_pairs: u64,
    /// Neighbour-list builds since the state was set.
    pub neighbour_builds: u64,
    /// Builds that overflowed the pair storage and fell back to an exact list.
    pub neighbour_fallbacks: u64,
    /// Largest pair overlap at the last force evaluation, cm.
    pub deepest_overlap: f64,
    /// Largest pair overlap at any force evaluation since the state was set, cm.
    pub deepest_overlap_seen: f64,
    /// Relaxation iterations of the random placement that made the state (0 for other
    /// states).
    pub placement_iterations: u64,
    /// Largest overlap the placement left, as a fraction of the pair's smaller diameter
    /// (0 for other states).
    pub placement_max_overlap: f64,
}

/// What a system is and where it stands, read with `shaketray_get_info` (set `size`
/// first): every read that cannot fail on a live handle, in one struct.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct shaketray_info {
    /// `sizeof(shaketray_info)`, set by the caller.
    pub size: u32,
    /// 1 or 2.
    pub dimension: u32,
    /// Whether the system holds a state it can step (false before a state is set, after
    /// a state failed to load, and after a failed step).
    pub ready: bool,
    /// Particle capacity of the system's tier.
    pub capacity: u64,
    /// Number of particles (0 before a state is set).
    pub particles: u64,
    /// Of them, L particles.
    pub large: u64,
    /// Of them, S particles.
    pub small: u64,
    /// Step count n.
    pub step: u64,
    /// Simulated time t = n dt, s.
    pub time: f64,
    /// States the 1D agglutination meter has sampled (0 in 2D, or when no meter runs).
    pub meter_samples: u64,
}

/// Where the time went, in seconds of wall time, since the state was set (by a
/// `shaketray_set_*` call or `shaketray_snapshot_restore`), as Box2D's `b2Profile` and
/// LAMMPS's end-of-run breakdown. Read with `shaketray_get_profile` (set `size` first).
/// Timing changes no result. On wasm32-unknown-unknown, which has no clock, every time
/// is 0 (the counts are kept).
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct shaketray_profile {
    /// `sizeof(shaketray_profile)`, set by the caller.
    pub size: u32,
    /// Steps taken through `shaketray_step`.
    pub steps: u64,
    /// Wall time inside `shaketray_step`, s: the three phases below, the 1D meter, and
    /// the rest (loop overhead, clock reads).
    pub step_seconds: f64,
    /// The neighbour check, the neighbour-list builds and the near-list filtering, s.
    pub neighbour_seconds: f64,
    /// The contact forces, s.
    pub force_seconds: f64,
    /// The half kicks, the drift and the tray friction, s.
    pub integration_seconds: f64,
    /// The 1D agglutination meter's sampling after each step, s (0 in 2D).
    pub meter_seconds: f64,
    /// Calls of `shaketray_order_parameter`.
    pub order_parameter_calls: u64,
    /// The time spent in them, s.
    pub order_parameter_seconds: f64,
    /// The `shaketray_set_*` or `shaketray_snapshot_restore` call that made the state
    /// (the random placement, for a random state), s.
    pub placement_seconds: f64,
}

/// A simulated system: an opaque handle. Create it with `shaketray_new` (the library
/// allocates) or `shaketray_init_in` (in memory you provide), set its state with a
/// `shaketray_set_*` call or `shaketray_snapshot_restore`, release it with
/// `shaketray_free`. A handle must not be used by two threads at the same time; distinct
/// handles are independent and may be used on different threads at once.
pub struct shaketray_system {
    _private: [u8; 0],
}

type Status = shaketray_status;

// ---------------------------------------------------------------------------------------
// Plumbing: the panic guard, argument checks, outputs.

/// Run a call that has no handle; a failure is recorded for this thread.
fn run_free(f: impl FnOnce() -> Result<(), Failure>) -> Status {
    let failure = match catch_unwind(AssertUnwindSafe(f)) {
        Ok(Ok(())) => return Status::Ok,
        Ok(Err(failure)) => failure,
        Err(payload) => panic_failure(&*payload),
    };
    record_thread(&failure);
    failure.status
}

/// Run a call on the handle `sys`; a failure is recorded on the handle (or for this
/// thread if `sys` is not a live handle).
unsafe fn run_on(
    sys: *mut shaketray_system,
    f: impl FnOnce(&mut dyn Engine) -> Result<(), Failure>,
) -> Status {
    let engine: *mut dyn Engine = match engine::resolve(sys as *mut Head) {
        Ok(e) => e,
        Err(failure) => {
            record_thread(&failure);
            return failure.status;
        }
    };
    if (*engine).head().poisoned {
        let failure = fail!(
            Panic,
            "an earlier call on this handle panicked; it only accepts shaketray_last_error \
             and shaketray_free"
        );
        (*engine).head_mut().error = failure.message;
        return failure.status;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| f(&mut *engine)));
    let failure = match outcome {
        Ok(Ok(())) => return Status::Ok,
        Ok(Err(failure)) => failure,
        Err(payload) => {
            (*engine).head_mut().poisoned = true;
            panic_failure(&*payload)
        }
    };
    (*engine).head_mut().error = failure.message;
    failure.status
}

/// Run a read on the handle `sys`, which `const` promises not to change: it changes no
/// state (it may still record a failure message on the handle, add the time it took to
/// the handle's profile, and lend the handle's scratch storage to Phi).
unsafe fn run_read(
    sys: *const shaketray_system,
    f: impl FnOnce(&mut dyn Engine) -> Result<(), Failure>,
) -> Status {
    run_on(sys as *mut shaketray_system, f)
}

fn misaligned<T>(p: *const T) -> bool {
    (p as usize) % core::mem::align_of::<T>() != 0
}

/// Check an output pointer before any work is done.
fn check_out<T>(p: *mut T, name: &str) -> Result<(), Failure> {
    if p.is_null() {
        Err(fail!(NullPointer, "{name} is NULL"))
    } else if misaligned(p) {
        Err(fail!(InvalidArgument, "{name} = {p:p} is misaligned"))
    } else {
        Ok(())
    }
}

/// Store `value` through an output pointer.
unsafe fn put<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    check_out(p, name)?;
    p.write(value);
    Ok(())
}

/// Store `value` through an optional output pointer (NULL: not wanted).
unsafe fn put_opt<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    if p.is_null() {
        Ok(())
    } else {
        put(p, name, value)
    }
}

/// An input array of `len` elements (may be NULL when `len` is 0).
unsafe fn input_slice<'a, T>(p: *const T, len: usize, name: &str) -> Result<&'a [T], Failure> {
    if len == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(fail!(
            NullPointer,
            "{name} is NULL but {len} elements are expected"
        ));
    }
    if misaligned(p) {
        return Err(fail!(InvalidArgument, "{name} = {p:p} is misaligned"));
    }
    Ok(core::slice::from_raw_parts(p, len))
}

/// An output array of `len` elements that must hold `needed`. `Ok(None)` is a size query
/// (`buf` NULL and `len` 0).
fn out_buffer<T>(
    buf: *mut T,
    len: usize,
    needed: usize,
    name: &str,
) -> Result<Option<*mut T>, Failure> {
    if buf.is_null() {
        if len == 0 {
            return Ok(None);
        }
        return Err(fail!(NullPointer, "{name} is NULL but its length is {len}"));
    }
    if misaligned(buf) {
        return Err(fail!(InvalidArgument, "{name} = {buf:p} is misaligned"));
    }
    if len < needed {
        return Err(fail!(
            BufferTooSmall,
            "{name} holds {len} elements, {needed} are needed"
        ));
    }
    Ok(Some(buf))
}

/// A struct that starts with its caller-set `size` (u32): the versioning rule of the
/// header's "Structs" section.
///
/// # Safety
/// `Self` is `#[repr(C)]`, starts with a `u32` size, and every bit pattern of its first
/// `size` bytes after the size field is a valid value of the fields there (integers,
/// floats; a `bool` only in structs the library writes and never reads).
unsafe trait Sized_: Copy {
    /// The C name, for messages.
    const NAME: &'static str;
}
/// For Rust callers (the tests, the fuzz targets): an output struct of this library's
/// size, the rest zero.
macro_rules! sized_default {
    ($($t:ty),*) => {$(
        impl Default for $t {
            fn default() -> Self {
                // SAFETY: integers, floats and a bool, all valid as zero.
                let mut v: $t = unsafe { core::mem::zeroed() };
                v.size = core::mem::size_of::<$t>() as u32;
                v
            }
        }
    )*};
}
sized_default!(shaketray_counters, shaketray_info, shaketray_profile);

unsafe impl Sized_ for shaketray_params {
    const NAME: &'static str = "shaketray_params";
}
unsafe impl Sized_ for shaketray_counters {
    const NAME: &'static str = "shaketray_counters";
}
unsafe impl Sized_ for shaketray_info {
    const NAME: &'static str = "shaketray_info";
}
unsafe impl Sized_ for shaketray_profile {
    const NAME: &'static str = "shaketray_profile";
}

/// The smallest `size` of any struct: the size field and the 4 bytes after it.
const MIN_STRUCT_SIZE: usize = 8;

/// The checked `size` of the caller's struct at `p` (not NULL, aligned): a multiple of 8
/// from 8 to `sizeof(T)`; the bytes the library reads or writes.
///
/// # Safety
/// `p` points to at least 4 readable bytes.
unsafe fn struct_size<T: Sized_>(p: *const T, name: &str) -> Result<usize, Failure> {
    let size = (p as *const u32).read() as usize;
    let ours = core::mem::size_of::<T>();
    if size > ours {
        return Err(fail!(
            UnknownStructSize,
            "{name}->size = {size} is larger than this library's {} ({ours} bytes): the \
             program was built against a newer shaketray.h than this library ({}), or size \
             was not set (set it to sizeof({}) before the call)",
            T::NAME,
            env!("CARGO_PKG_VERSION"),
            T::NAME
        ));
    }
    if size < MIN_STRUCT_SIZE || size % 8 != 0 {
        return Err(fail!(
            UnknownStructSize,
            "{name}->size = {size} is not the size of any {}: set it to sizeof({}) before \
             the call (every version's size is a multiple of 8, this library's is {ours})",
            T::NAME,
            T::NAME
        ));
    }
    Ok(size)
}

/// Read the caller's struct at `p` over `defaults`: the fields within its `size` bytes are
/// the caller's, the rest keep the defaults; the result's `size` is this library's.
///
/// # Safety
/// `p` is NULL or points to at least `p->size` readable bytes (what the caller promises).
unsafe fn read_struct<T: Sized_>(
    p: *const T,
    name: &str,
    defaults: impl FnOnce(*const T) -> T,
) -> Result<T, Failure> {
    if p.is_null() {
        return Err(fail!(NullPointer, "{name} is NULL"));
    }
    if misaligned(p) {
        return Err(fail!(InvalidArgument, "{name} = {p:p} is misaligned"));
    }
    let size = struct_size(p, name)?;
    let mut value = defaults(p);
    let at = &mut value as *mut T as *mut u8;
    // The caller's bytes after its size field, over the defaults (Sized_: any bytes are
    // valid values of these fields).
    core::ptr::copy_nonoverlapping((p as *const u8).add(4), at.add(4), size - 4);
    (at as *mut u32).write(core::mem::size_of::<T>() as u32);
    Ok(value)
}

/// Check the caller's output struct at `p` before any work: not NULL, aligned, a known
/// `size`.
///
/// # Safety
/// `p` is NULL or points to at least 4 readable bytes.
unsafe fn check_struct_out<T: Sized_>(p: *mut T, name: &str) -> Result<usize, Failure> {
    check_out(p, name)?;
    struct_size(p as *const T, name)
}

/// Write `value` into the caller's struct at `p`: its first `size` bytes, the size field
/// left as the caller set it.
///
/// # Safety
/// `p` is NULL or points to at least `p->size` writable bytes.
unsafe fn write_struct<T: Sized_>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    let size = check_struct_out(p, name)?;
    let from = &value as *const T as *const u8;
    core::ptr::copy_nonoverlapping(from.add(4), (p as *mut u8).add(4), size - 4);
    Ok(())
}

/// The validated kernel form of a params struct (read with [`read_params`]).
fn config_of(p: &shaketray_params) -> Result<Config, Failure> {
    if p.dimension != 1 && p.dimension != 2 {
        return Err(fail!(
            InvalidParams,
            "dimension = {}: shaketray simulates 1D and 2D systems",
            p.dimension
        ));
    }
    let species = |s: &shaketray_species_params| SpeciesParams {
        mass: s.mass,
        diameter: s.diameter,
        tray_friction: s.tray_friction,
    };
    let params = Params {
        box_size: p.box_size,
        dt: p.dt,
        stiffness: p.stiffness,
        amplitude: p.amplitude,
        frequency: p.frequency,
        species: [species(&p.species[0]), species(&p.species[1])],
        restitution: p.restitution,
    };
    params.validate()?;
    let settings = Settings {
        neighbour_skin: p.neighbour_skin,
        overlap_limit: p.overlap_limit,
        placement: PlacementOptions {
            tolerance_fraction: p.placement_tolerance,
            max_iterations: p.placement_max_iterations,
        },
        meter_start: p.meter_start,
        meter_end: p.meter_end,
    };
    // The kernel's one check of the settings, as every other route takes it.
    settings.validate(&params)?;
    Ok(Config {
        dimension: p.dimension,
        params,
        settings,
    })
}

/// The C form of a configuration.
fn params_of(c: &Config) -> shaketray_params {
    let species = |s: &SpeciesParams| shaketray_species_params {
        mass: s.mass,
        diameter: s.diameter,
        tray_friction: s.tray_friction,
    };
    let p = &c.params;
    shaketray_params {
        size: core::mem::size_of::<shaketray_params>() as u32,
        dimension: c.dimension,
        box_size: p.box_size,
        dt: p.dt,
        stiffness: p.stiffness,
        amplitude: p.amplitude,
        frequency: p.frequency,
        species: [species(&p.species[0]), species(&p.species[1])],
        restitution: p.restitution,
        meter_start: c.settings.meter_start,
        meter_end: c.settings.meter_end,
        neighbour_skin: c.settings.neighbour_skin,
        overlap_limit: c.settings.overlap_limit,
        placement_tolerance: c.settings.placement.tolerance_fraction,
        placement_max_iterations: c.settings.placement.max_iterations,
    }
}

/// The defaults of `shaketray_params_default` for `dimension` (those of 2D for any other
/// than 1; `config_of` refuses a dimension other than 1 or 2).
fn default_config(dimension: u32) -> Config {
    let params = if dimension == 1 {
        Params::paper_1d()
    } else {
        Params::paper_2d()
    };
    Config {
        dimension,
        params,
        settings: Settings::default(),
    }
}

/// The caller's params, its fields past `params->size` filled with the defaults of its
/// dimension (2D's for a dimension other than 1 or 2, which `config_of` refuses).
///
/// # Safety
/// `params` is NULL or points to at least `params->size` readable bytes.
unsafe fn read_params(params: *const shaketray_params) -> Result<shaketray_params, Failure> {
    read_struct(params, "params", |p| {
        // SAFETY: the size is at least 8, so the dimension is the caller's.
        let dimension = unsafe { (p as *const u32).add(1).read() };
        params_of(&default_config(dimension))
    })
}

fn counts_for_area_fractions(
    cfg: &Config,
    rho_large: f64,
    rho_small: f64,
) -> Result<Counts, Failure> {
    if cfg.dimension != 2 {
        return Err(fail!(
            WrongDimension,
            "area fractions describe a 2D system; these params are 1D (give N_L and N_S)"
        ));
    }
    Ok(cfg.params.counts_for_area_fractions(rho_large, rho_small)?)
}

fn total(n_large: usize, n_small: usize) -> Result<Counts, Failure> {
    match n_large.checked_add(n_small) {
        Some(_) => Ok(Counts {
            large: n_large,
            small: n_small,
        }),
        None => Err(fail!(
            CapacityExceeded,
            "N_L = {n_large} and N_S = {n_small} overflow"
        )),
    }
}

/// Allocate an empty system for `cfg` holding `capacity` particles.
fn allocate(cfg: Config, capacity: usize) -> Result<*mut Head, Failure> {
    let tier = engine::pick_tier(cfg.dimension, capacity)?;
    // SAFETY: the layout has a non-zero size (a handle holds a head).
    let mem = unsafe { std::alloc::alloc_zeroed(tier.layout) };
    if mem.is_null() {
        return Err(fail!(
            OutOfMemory,
            "could not allocate {} bytes for a system of {} particles",
            tier.layout.size(),
            tier.tier.capacity().particles
        ));
    }
    // SAFETY: `mem` is fresh, zeroed and of the tier's layout.
    Ok(unsafe { engine::place(tier, mem, true, cfg) })
}

/// `given`: the caller gave the counts (`shaketray_*_random`), not area fractions.
fn set_random(e: &mut dyn Engine, counts: Counts, seed: u64, given: bool) -> Result<(), Failure> {
    match e.set_state(&Init::Random { counts, seed }) {
        // Counts that cannot fit (more disc area than the densest packing, more diameter
        // than the line) are refused before any relaxation: a placement that cannot
        // succeed, worded here with the counts these callers gave.
        Err(Error::TooDense { filled: value, .. }) if given => {
            let space = if e.head().config.dimension == 1 {
                "line"
            } else {
                "box"
            };
            Err(fail!(
                PlacementFailed,
                "N_L = {} and N_S = {} particles cannot be placed: they would cover {value} \
                 of the {space}, more than the densest packing",
                counts.large,
                counts.small
            ))
        }
        other => Ok(other?),
    }
}

fn set_block(e: &mut dyn Engine, counts: Counts) -> Result<(), Failure> {
    if e.head().config.dimension != 1 {
        return Err(fail!(
            WrongDimension,
            "the block state is a 1D state; this system is 2D (use a random state)"
        ));
    }
    Ok(e.set_state(&Init::Block { counts })?)
}

unsafe fn set_explicit(
    e: &mut dyn Engine,
    n: usize,
    species: *const u8,
    positions: *const f64,
    velocities: *const f64,
    step: u64,
) -> Result<(), Failure> {
    if n > e.capacity() {
        return Err(fail!(
            CapacityExceeded,
            "{n} particles given, but this system's capacity is {}",
            e.capacity()
        ));
    }
    let d = e.head().config.dimension as usize;
    let codes = input_slice(species, n, "species")?;
    if let Some(i) = codes.iter().position(|&c| Species::from_code(c).is_none()) {
        return Err(fail!(
            InvalidArgument,
            "species[{i}] = {}: the codes are 0 (L) and 1 (S)",
            codes[i]
        ));
    }
    // SAFETY: every code is 0 or 1, the discriminants of the #[repr(u8)] enum Species.
    let species = core::slice::from_raw_parts(codes.as_ptr() as *const Species, n);
    let positions = input_slice(positions, n * d, "positions")?;
    let velocities = input_slice(velocities, n * d, "velocities")?;
    Ok(e.set_state(&Init::Explicit {
        species,
        positions,
        velocities,
        step,
    })?)
}

/// The running 1D meter's (mean spacing, MSD), or why no meter runs, said of `what`.
fn running_meter(e: &dyn Engine, what: &str) -> Result<(Option<f64>, Option<f64>), Failure> {
    match e.reading() {
        Reading::NotLine => Err(fail!(
            WrongDimension,
            "{what} is a 1D observable; this system is 2D"
        )),
        Reading::NoState => Err(fail!(NotReady, "{what}: the system holds no state")),
        Reading::TooFew(n) => Err(fail!(
            NoValue,
            "{what} needs at least 2 large particles, the system has {n}"
        )),
        Reading::TooMany(n) => Err(fail!(
            CapacityExceeded,
            "{what}: the meter holds at most {} large particles, the system has {n}",
            engine::METER_CAPACITY
        )),
        Reading::LineOrder(i) => Err(fail!(
            NoValue,
            "{what} needs the large particles numbered in their order along the line; \
             particle {i} does not follow the one before it"
        )),
        Reading::Meter {
            mean_spacing, msd, ..
        } => Ok((mean_spacing, msd)),
    }
}

fn meter_value(
    e: &dyn Engine,
    what: &str,
    pick: impl Fn(Option<f64>, Option<f64>) -> Option<f64>,
) -> Result<f64, Failure> {
    let cfg = &e.head().config;
    let (mean_spacing, msd) = running_meter(e, what)?;
    pick(mean_spacing, msd).ok_or_else(|| {
        fail!(
            NoValue,
            "{what}: no sample yet; the averaging window [tau, T] = [{}, {}] s has not \
             started (t = {} s)",
            cfg.settings.meter_start,
            cfg.settings.meter_end,
            e.time()
        )
    })
}

// ---------------------------------------------------------------------------------------
// Library information and messages.

/// The library's version, e.g. "0.1.0": a static NUL-terminated string, never NULL, owned
/// by the library (do not free it).
#[no_mangle]
pub extern "C" fn shaketray_version() -> *const c_char {
    const VERSION: &CStr =
        match CStr::from_bytes_with_nul(concat!(env!("CARGO_PKG_VERSION"), "\0").as_bytes()) {
            Ok(v) => v,
            Err(_) => panic!("the version contains a NUL"),
        };
    VERSION.as_ptr()
}

/// A one-sentence description of a status code, e.g. "the buffer is too small", or
/// "unknown status code" for a value that is not one. A static NUL-terminated string,
/// never NULL, owned by the library.
#[no_mangle]
pub extern "C" fn shaketray_status_message(status: i32) -> *const c_char {
    STATUS_TEXT
        .iter()
        .find(|(s, _, _)| *s as i32 == status)
        .map_or(c"unknown status code".as_ptr(), |(_, _, m)| m.as_ptr())
}

/// The name of a status code, e.g. "SHAKETRAY_STATUS_BUFFER_TOO_SMALL", or
/// "SHAKETRAY_STATUS_UNKNOWN" for a value that is not one. A static NUL-terminated string,
/// never NULL, owned by the library.
#[no_mangle]
pub extern "C" fn shaketray_status_name(status: i32) -> *const c_char {
    STATUS_TEXT
        .iter()
        .find(|(s, _, _)| *s as i32 == status)
        .map_or(c"SHAKETRAY_STATUS_UNKNOWN".as_ptr(), |(_, n, _)| n.as_ptr())
}

/// The detailed message of the last failed call, with the values involved (e.g.
/// "mass m_S = -2 must be positive"): the last one on the handle `sys`, or, when `sys` is
/// NULL, the last one on the calling thread among calls that had no live handle to record
/// it on (`shaketray_new`, `shaketray_init_in`, `shaketray_params_*`, calls given a NULL
/// or bad handle). A successful call does not clear it; the empty string means no call
/// has failed yet. This function never records a message itself.
///
/// `buf` receives the message, cut to `len - 1` bytes if needed and NUL-terminated
/// whenever `len > 0`; `buf` may be NULL only when `len` is 0 (a size query). `needed`,
/// if not NULL, receives the message's full length in bytes, without the NUL.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (the message was
/// cut), `SHAKETRAY_STATUS_NULL_POINTER` (`buf` NULL with `len > 0`) or
/// `SHAKETRAY_STATUS_BAD_HANDLE`. A message is at most 512 bytes.
#[no_mangle]
pub unsafe extern "C" fn shaketray_last_error(
    sys: *const shaketray_system,
    buf: *mut c_char,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    let outcome = catch_unwind(AssertUnwindSafe(|| {
        let message = if sys.is_null() {
            thread_message()
        } else {
            match engine::resolve(sys as *mut Head) {
                Ok(e) => e.head().error,
                Err(f) => return f.status,
            }
        };
        let text = message.as_bytes();
        if !needed.is_null() {
            if misaligned(needed) {
                return Status::InvalidArgument;
            }
            needed.write(text.len());
        }
        if buf.is_null() {
            return if len == 0 {
                Status::Ok
            } else {
                Status::NullPointer
            };
        }
        if len == 0 {
            return if text.is_empty() {
                Status::Ok
            } else {
                Status::BufferTooSmall
            };
        }
        let n = text.len().min(len - 1);
        core::ptr::copy_nonoverlapping(text.as_ptr(), buf as *mut u8, n);
        buf.add(n).write(0);
        if n < text.len() {
            Status::BufferTooSmall
        } else {
            Status::Ok
        }
    }));
    outcome.unwrap_or(Status::Panic)
}

// ---------------------------------------------------------------------------------------
// Parameters.

/// Fill `*out` with the paper's parameters (Table 1) for `dimension` 2 (W = 40 cm) or
/// 1 (the Fig. 5 line, W = 20 cm): dt = 1e-4 s, k = 1e4 dyn/cm, A = 10 cm, nu = 2 Hz;
/// L: m = 1 g, D = 1 cm, mu = 1 g/s; S: m = 0.025 g, D = 0.5 cm, mu = 1 g/s; e_LL = 0.2,
/// e_LS = 0.5, e_SS = 0.9; the 1D window [tau, T] = [100, 200] s; automatic neighbour
/// skin, overlap limit 0.9, placement tolerance 0.01 and 100000 iterations. Set
/// `out->size` first (`shaketray_params p = {.size = sizeof p};`); the fields within it are
/// written, the size is left as it is. Change any field afterwards. `*out` is caller
/// memory (no allocation).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE` or `SHAKETRAY_STATUS_INVALID_ARGUMENT`
/// (dimension other than 1 or 2).
#[no_mangle]
pub unsafe extern "C" fn shaketray_params_default(
    dimension: u32,
    out: *mut shaketray_params,
) -> shaketray_status {
    run_free(|| {
        check_struct_out(out, "out")?;
        if dimension != 1 && dimension != 2 {
            return Err(fail!(
                InvalidArgument,
                "dimension = {dimension}: shaketray simulates 1D and 2D systems"
            ));
        }
        write_struct(out, "out", params_of(&default_config(dimension)))
    })
}

/// Check every field of `*params` as a system would, without creating one. The first
/// problem found is the status and the message (read it with
/// `shaketray_last_error(NULL, ...)`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
/// `SHAKETRAY_STATUS_INVALID_PARAMS`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_params_validate(
    params: *const shaketray_params,
) -> shaketray_status {
    run_free(|| config_of(&read_params(params)?).map(|_| ()))
}

/// The particle counts of area fractions (rho_L, rho_S) in 2D: N = round(rho 4 W^2 /
/// (pi D^2)) per species (611 L + 2037 S for the paper's default (0.30, 0.25) at W = 40).
/// `n_large` and `n_small` receive them.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_WRONG_DIMENSION` (1D params) or
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a fraction outside [0, 1), or a sum past the
/// densest packing).
#[no_mangle]
pub unsafe extern "C" fn shaketray_counts_for_area_fractions(
    params: *const shaketray_params,
    rho_large: f64,
    rho_small: f64,
    n_large: *mut usize,
    n_small: *mut usize,
) -> shaketray_status {
    run_free(|| {
        check_out(n_large, "n_large")?;
        check_out(n_small, "n_small")?;
        let cfg = config_of(&read_params(params)?)?;
        let counts = counts_for_area_fractions(&cfg, rho_large, rho_small)?;
        n_large.write(counts.large);
        n_small.write(counts.small);
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------
// Creating and releasing systems.

/// The bytes and alignment that `shaketray_init_in` needs for a system of `dimension`
/// (1 or 2) holding up to `capacity` particles. Capacity comes in fixed tiers (2D: 8192,
/// 262144; 1D: 4096, 262144): the smallest that fits is used, and the size is that of the
/// tier (in this version about 1.2 MB for 2D up to 8192 particles and 37 MB up to 262144;
/// 0.5 MB and 29 MB in 1D).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (dimension) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`
/// (more than `SHAKETRAY_MAX_PARTICLES`).
#[no_mangle]
pub unsafe extern "C" fn shaketray_system_size(
    dimension: u32,
    capacity: usize,
    size: *mut usize,
    align: *mut usize,
) -> shaketray_status {
    run_free(|| {
        check_out(size, "size")?;
        check_out(align, "align")?;
        let tier = engine::pick_tier(dimension, capacity)?;
        size.write(tier.layout.size());
        align.write(tier.layout.align());
        Ok(())
    })
}

/// Allocate an empty system (no state yet: set one with `shaketray_set_*` or
/// `shaketray_snapshot_restore`) with the parameters `*params` (copied) and room for
/// `capacity` particles (rounded up to a tier, see `shaketray_system_size`; the memory is
/// zeroed pages, so a large tier costs only what is used). On success `*out` is a new
/// handle, owned by the caller, to be released with `shaketray_free`; on failure `*out` is
/// NULL and nothing is allocated.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` or
/// `SHAKETRAY_STATUS_OUT_OF_MEMORY`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_new(
    params: *const shaketray_params,
    capacity: usize,
    out: *mut *mut shaketray_system,
) -> shaketray_status {
    run_free(|| {
        check_out(out, "out")?;
        out.write(core::ptr::null_mut());
        let cfg = config_of(&read_params(params)?)?;
        let head = allocate(cfg, capacity)?;
        out.write(head as *mut shaketray_system);
        Ok(())
    })
}

/// Make an empty system (as `shaketray_new`) in caller memory, for callers without a
/// heap: `memory` must be `memory_size` bytes, at least the size and aligned to the
/// alignment that `shaketray_system_size(params->dimension, capacity, ...)` gives. The
/// library zeroes that much of it and never allocates. On success `*out` is the handle
/// (equal to `memory`), on failure NULL. The handle lives until `shaketray_free`, after
/// which the memory is the caller's again (and calls on the stale handle answer
/// `SHAKETRAY_STATUS_BAD_HANDLE` while the memory is unchanged). The memory must stay
/// valid and unmoved meanwhile.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_INVALID_PARAMS`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (`memory_size` too small) or
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (`memory` misaligned).
#[no_mangle]
pub unsafe extern "C" fn shaketray_init_in(
    memory: *mut c_void,
    memory_size: usize,
    params: *const shaketray_params,
    capacity: usize,
    out: *mut *mut shaketray_system,
) -> shaketray_status {
    run_free(|| {
        check_out(out, "out")?;
        out.write(core::ptr::null_mut());
        if memory.is_null() {
            return Err(fail!(NullPointer, "memory is NULL"));
        }
        let cfg = config_of(&read_params(params)?)?;
        let tier = engine::pick_tier(cfg.dimension, capacity)?;
        if (memory as usize) % tier.layout.align() != 0 {
            return Err(fail!(
                InvalidArgument,
                "memory = {memory:p} is not aligned to {} bytes",
                tier.layout.align()
            ));
        }
        if memory_size < tier.layout.size() {
            return Err(fail!(
                BufferTooSmall,
                "memory holds {memory_size} bytes, a system of {} particles in {}D needs {}",
                capacity,
                cfg.dimension,
                tier.layout.size()
            ));
        }
        let mem = memory as *mut u8;
        core::ptr::write_bytes(mem, 0, tier.layout.size());
        let head = engine::place(tier, mem, false, cfg);
        out.write(head as *mut shaketray_system);
        Ok(())
    })
}

/// Release a system: free it if `shaketray_new` allocated it; for `shaketray_init_in`
/// the memory becomes the caller's again. NULL is ignored. Using `sys` afterwards is the
/// caller's error (for an allocated handle the library may not detect it).
///
/// Returns `SHAKETRAY_STATUS_OK` or `SHAKETRAY_STATUS_BAD_HANDLE` (nothing is done).
#[no_mangle]
pub unsafe extern "C" fn shaketray_free(sys: *mut shaketray_system) -> shaketray_status {
    if sys.is_null() {
        return Status::Ok;
    }
    run_free(|| {
        let head = sys as *mut Head;
        engine::resolve(head)?;
        engine::release(head);
        Ok(())
    })
}

// ---------------------------------------------------------------------------------------
// Setting a state.

/// Replace the state by the random state of area fractions (rho_L, rho_S) from `seed`
/// (2D only): uniform random positions relaxed until no pair overlaps by more than
/// `placement_tolerance` of its smaller diameter, at rest, step 0. The particles are
/// numbered in a row-major scan of the box, neighbours near in memory (read their species
/// with `shaketray_copy_species`). A refused argument (area fractions or counts out of
/// range, more particles than the capacity, more disc area than the densest packing)
/// changes nothing: the state before the call, and its meter, stay. A placement that fails
/// or a placed state whose first force evaluation fails leaves the system empty (not
/// ready): set a state again.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_PLACEMENT_FAILED` or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the
/// first force evaluation of the placed state failed: forces that overflow, e.g. a tray
/// speed 2 pi A nu past the largest double).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_area_fractions(
    sys: *mut shaketray_system,
    rho_large: f64,
    rho_small: f64,
    seed: u64,
) -> shaketray_status {
    run_on(sys, |e| {
        let counts = counts_for_area_fractions(&e.head().config, rho_large, rho_small)?;
        set_random(e, counts, seed, false)
    })
}

/// Replace the state by a random state of `n_large` L and `n_small` S particles from
/// `seed` (1D or 2D; as `shaketray_set_area_fractions`; in 1D the L particles come
/// first). A refused argument changes nothing; a failed placement leaves the system
/// empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_PLACEMENT_FAILED` (also at once for counts that cannot fit: more
/// disc area than the densest packing, more diameter than the line) or
/// `SHAKETRAY_STATUS_SIMULATION_FAILED` (as for `shaketray_set_area_fractions`).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_random(
    sys: *mut shaketray_system,
    n_large: usize,
    n_small: usize,
    seed: u64,
) -> shaketray_status {
    run_on(sys, |e| set_random(e, total(n_large, n_small)?, seed, true))
}

/// Replace the state by the 1D unmixed block (1D only): L centres one D_L apart from
/// x = 0, S particles spread evenly over the rest of the line, all at rest, step 0. A
/// refused argument (a 2D system, more particles than the capacity, a block that does not
/// fit) changes nothing; a block whose first force evaluation fails leaves the system
/// empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`, `SHAKETRAY_STATUS_PLACEMENT_FAILED` (the block
/// does not fit on the line) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the block's first
/// force evaluation failed: overlapping particles where the line is too long for the
/// fixed-point positions to separate them, or forces that overflow).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_block(
    sys: *mut shaketray_system,
    n_large: usize,
    n_small: usize,
) -> shaketray_status {
    run_on(sys, |e| set_block(e, total(n_large, n_small)?))
}

/// Replace the state by `n` given particles (copied): `species[n]` codes
/// (`SHAKETRAY_SPECIES_LARGE` = 0, `SHAKETRAY_SPECIES_SMALL` = 1), `positions[n * D]` in
/// cm (particle-major: x0, y0, x1, y1, ... in 2D; any finite value, wrapped into [0, W)),
/// `velocities[n * D]` in cm/s, and the step count `step` (time is step * dt). The arrays
/// may be NULL when `n` is 0. A refused argument (a bad species code, a non-finite value,
/// more particles than the capacity) changes nothing; a state refused once loaded
/// (overlapping past the limit) leaves the system empty.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (a species code, a non-finite value, a misaligned
/// array) or `SHAKETRAY_STATUS_SIMULATION_FAILED` (the state overlaps past the limit).
#[no_mangle]
pub unsafe extern "C" fn shaketray_set_explicit(
    sys: *mut shaketray_system,
    n: usize,
    species: *const u8,
    positions: *const f64,
    velocities: *const f64,
    step: u64,
) -> shaketray_status {
    run_on(sys, |e| {
        set_explicit(e, n, species, positions, velocities, step)
    })
}

// ---------------------------------------------------------------------------------------
// Stepping and reading.

/// Advance `steps` time steps of dt (velocity Verlet). A 1D system samples its
/// agglutination meter after every step. On failure the system stops where it failed.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_NOT_READY` or
/// `SHAKETRAY_STATUS_SIMULATION_FAILED`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_step(
    sys: *mut shaketray_system,
    steps: u64,
) -> shaketray_status {
    run_on(sys, |e| Ok(e.step(steps)?))
}

/// What the system is and where it stands (dimension, capacity, particle counts, step,
/// time, readiness, 1D meter samples) into `*out`; set `out->size` first
/// (`shaketray_info info = {.size = sizeof info};`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_info(
    sys: *const shaketray_system,
    out: *mut shaketray_info,
) -> shaketray_status {
    run_read(sys, |e| {
        let counts = e.counts();
        let meter_samples = match e.reading() {
            Reading::Meter { samples, .. } => samples,
            _ => 0,
        };
        let info = shaketray_info {
            size: 0,
            dimension: e.head().config.dimension,
            ready: e.is_ready(),
            capacity: e.capacity() as u64,
            particles: e.len() as u64,
            large: counts.large as u64,
            small: counts.small as u64,
            step: e.step_count(),
            time: e.time(),
            meter_samples,
        };
        write_struct(out, "out", info)
    })
}

/// The system's parameters into `*out` (those it was created with; after
/// `shaketray_snapshot_restore`, the physical ones are the snapshot's); set `out->size`
/// first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_params(
    sys: *const shaketray_system,
    out: *mut shaketray_params,
) -> shaketray_status {
    run_read(sys, |e| {
        write_struct(out, "out", params_of(&e.head().config))
    })
}

/// The work counters into `*out`; set `out->size` first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_counters(
    sys: *const shaketray_system,
    out: *mut shaketray_counters,
) -> shaketray_status {
    run_read(sys, |e| {
        let c = e.counters();
        let p = e.head().placement;
        let counters = shaketray_counters {
            size: 0,
            contacts: c.contacts,
            listed_pairs: c.listed_pairs,
            neighbour_builds: c.neighbour_builds,
            neighbour_fallbacks: c.neighbour_fallbacks,
            deepest_overlap: c.deepest_overlap,
            deepest_overlap_seen: c.deepest_overlap_seen,
            placement_iterations: u64::from(p.iterations),
            placement_max_overlap: p.max_overlap_fraction,
        };
        write_struct(out, "out", counters)
    })
}

/// Where the time went since the state was set (see `shaketray_profile`) into `*out`;
/// set `out->size` first.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_UNKNOWN_STRUCT_SIZE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_get_profile(
    sys: *const shaketray_system,
    out: *mut shaketray_profile,
) -> shaketray_status {
    run_read(sys, |e| {
        let p = &e.head().profile;
        let profile = shaketray_profile {
            size: 0,
            steps: p.steps,
            step_seconds: p.step,
            neighbour_seconds: p.phases.neighbours,
            force_seconds: p.phases.forces,
            integration_seconds: p.phases.integration,
            meter_seconds: p.phases.sampling,
            order_parameter_calls: p.order_parameter_calls,
            order_parameter_seconds: p.order_parameter,
            placement_seconds: p.placement,
        };
        write_struct(out, "out", profile)
    })
}

/// Copy the positions, in cm in [0, W), particle-major (x0, y0, x1, y1, ... in 2D), into
/// `buf`, which holds `len` doubles and must hold particle count * dimension. `needed`,
/// if not NULL, receives that number (also when the call fails for a small buffer). Query
/// the size with `buf` NULL and `len` 0.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_positions(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    copy_per_axis(sys, buf, len, needed, |e, out| e.write_positions(out))
}

/// Copy the velocities, in cm/s, particle-major, into `buf` (as
/// `shaketray_copy_positions`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_velocities(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    copy_per_axis(sys, buf, len, needed, |e, out| e.write_velocities(out))
}

/// What `shaketray_copy_positions` and `shaketray_copy_velocities` share: one double per
/// particle and axis, checked against `len`, written by `write` into a buffer that holds
/// them all.
unsafe fn copy_per_axis(
    sys: *const shaketray_system,
    buf: *mut f64,
    len: usize,
    needed: *mut usize,
    write: impl FnOnce(&dyn Engine, *mut f64),
) -> shaketray_status {
    run_read(sys, |e| {
        let n = e.len() * e.head().config.dimension as usize;
        put_opt(needed, "needed", n)?;
        if let Some(buf) = out_buffer(buf, len, n, "buf")? {
            write(e, buf);
        }
        Ok(())
    })
}

/// Copy the species codes (0 = L, 1 = S), one byte per particle, into `buf`, which holds
/// `len` bytes and must hold the particle count (`needed` and size queries as
/// `shaketray_copy_positions`).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE` or `SHAKETRAY_STATUS_BUFFER_TOO_SMALL` (nothing written).
#[no_mangle]
pub unsafe extern "C" fn shaketray_copy_species(
    sys: *const shaketray_system,
    buf: *mut u8,
    len: usize,
    needed: *mut usize,
) -> shaketray_status {
    run_read(sys, |e| {
        let codes = e.species_codes();
        put_opt(needed, "needed", codes.len())?;
        if let Some(buf) = out_buffer(buf, len, codes.len(), "buf")? {
            core::ptr::copy_nonoverlapping(codes.as_ptr(), buf, codes.len());
        }
        Ok(())
    })
}

/// The order parameter Phi (Eq. 7 of the paper) on an M x M grid (M = 40 in the paper)
/// into `*out`, in [-1, 1]: near +1 for stripes parallel to the oscillation (along x),
/// near -1 for stripes perpendicular to it (MODEL.md section 5). 2D only; needs
/// 2 M^2 <= the cell capacity (M <= 64 up to 8192 particles).
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_INVALID_ARGUMENT` (M = 0) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_order_parameter(
    sys: *const shaketray_system,
    m: u32,
    out: *mut f64,
) -> shaketray_status {
    run_read(sys, |e| {
        check_out(out, "out")?;
        let phi = e.order_parameter(m as usize)?;
        put(out, "out", phi)
    })
}

/// The current spacing of the L particles along the 1D line, (x^L_last - x^L_first mod
/// W) / (N_L - 1), in cm, into `*out` (the integrand of Eq. 8). 1D only.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION` or
/// `SHAKETRAY_STATUS_NO_VALUE` (fewer than 2 L particles).
#[no_mangle]
pub unsafe extern "C" fn shaketray_large_spacing(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    run_read(sys, |e| {
        check_out(out, "out")?;
        let v = e.large_spacing()?;
        put(out, "out", v)
    })
}

/// x_ave^L (Eq. 8), in cm, into `*out`: the mean L spacing over the steps of the window
/// [tau, T] = [meter_start, meter_end] taken so far. The meter samples the state after
/// every step (and the initial state) whose time lies in the window; it holds up to 4096
/// L particles. It restarts when a state is set or a snapshot restored. 1D only.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER`,
/// `SHAKETRAY_STATUS_BAD_HANDLE`, `SHAKETRAY_STATUS_WRONG_DIMENSION`,
/// `SHAKETRAY_STATUS_NOT_READY`, `SHAKETRAY_STATUS_NO_VALUE` (no sample yet, or fewer
/// than 2 L particles) or `SHAKETRAY_STATUS_CAPACITY_EXCEEDED` (more than 4096 L).
#[no_mangle]
pub unsafe extern "C" fn shaketray_mean_large_spacing(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    run_read(sys, |e| {
        check_out(out, "out")?;
        let v = meter_value(e, "x_ave^L", |mean, _| mean)?;
        put(out, "out", v)
    })
}

/// The MSD of the L particles relative to their centre of mass, in cm^2, averaged over
/// the window [tau, T] so far (defined in the README; sampled as
/// `shaketray_mean_large_spacing`), into `*out`. 1D only.
///
/// Returns the statuses of `shaketray_mean_large_spacing`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_msd(
    sys: *const shaketray_system,
    out: *mut f64,
) -> shaketray_status {
    run_read(sys, |e| {
        check_out(out, "out")?;
        let v = meter_value(e, "the MSD", |_, msd| msd)?;
        put(out, "out", v)
    })
}

/// The 64-bit state hash (FNV-1a over the canonical state: parameters, step count, and
/// each particle's species, fixed-point coordinates, velocity and carried force) into
/// `*out`. Equal hashes mean bit-identical states; it is the same on every platform and
/// build, and equals the Rust kernel's `System::state_hash`.
///
/// Returns `SHAKETRAY_STATUS_OK`, `SHAKETRAY_STATUS_NULL_POINTER` or
/// `SHAKETRAY_STATUS_BAD_HANDLE`.
#[no_mangle]
pub unsafe extern "C" fn shaketray_state_hash(
    sys: *const shaketray_system,
    out: *mut u64,
) -> shaketray_status {
    run_read(sys, |e| put(out, "out", e.state_hash()))
}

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

/// The `*_write` calls' convention: `size`, if not NULL, receives `needed`; a `buf` that is
/// not NULL must hold `needed` bytes and, unless `ready` refuses, receives what `write`
/// writes. Nothing of the caller's bytes is touched on a refusal.
///
/// # Safety
/// `buf` is NULL or valid for `len` writes; `size` is NULL or valid for one write.
unsafe fn write_sized(
    buf: *mut u8,
    len: usize,
    size: *mut usize,
    needed: usize,
    ready: Result<(), Failure>,
    write: impl FnOnce(&mut [u8]) -> Result<usize, Error>,
) -> Result<(), Failure> {
    put_opt(size, "size", needed)?;
    if let Some(buf) = out_buffer(buf, len, needed, "buf")? {
        ready?;
        // The caller's bytes may be uninitialised: zero them before lending them out.
        core::ptr::write_bytes(buf, 0, needed);
        write(core::slice::from_raw_parts_mut(buf, needed))?;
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
    run_on(sys, |e| {
        let bytes = input_slice(buf, len, "buf")?;
        Ok(e.restore_snapshot(bytes)?)
    })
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
    run_read(sys, |e| {
        running_meter(e, "the meter's saved state")?;
        write_sized(buf, len, size, e.meter_size(), Ok(()), |b| e.write_meter(b))
    })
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
    run_on(sys, |e| {
        running_meter(e, "restoring the meter")?;
        let bytes = input_slice(buf, len, "buf")?;
        e.restore_meter(bytes)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn status_table_is_complete_and_in_order() {
        for (i, (s, name, _)) in STATUS_TEXT.iter().enumerate() {
            assert_eq!(*s as i32, i as i32);
            assert!(name.to_str().unwrap().starts_with("SHAKETRAY_STATUS_"));
        }
    }

    #[test]
    fn a_panic_becomes_a_status_and_poisons_the_handle() {
        let mut p = core::mem::MaybeUninit::<shaketray_params>::zeroed();
        let mut sys = core::ptr::null_mut();
        unsafe {
            (*p.as_mut_ptr()).size = core::mem::size_of::<shaketray_params>() as u32;
            assert_eq!(shaketray_params_default(2, p.as_mut_ptr()), Status::Ok);
            assert_eq!(shaketray_new(p.as_ptr(), 10, &mut sys), Status::Ok);
            let status = run_on(sys, |_| panic!("deliberate"));
            assert_eq!(status, Status::Panic);
            let mut buf = [0 as c_char; 600];
            shaketray_last_error(sys, buf.as_mut_ptr(), buf.len(), core::ptr::null_mut());
            let text = CStr::from_ptr(buf.as_ptr()).to_str().unwrap();
            assert!(text.contains("deliberate"), "{text}");
            assert_eq!(shaketray_step(sys, 1), Status::Panic);
            assert_eq!(shaketray_free(sys), Status::Ok);
        }
        assert_eq!(run_free(|| panic!("handle-less")), Status::Panic);
    }
}
