//! # shaketray-ffi: the C ABI of shaketray
//!
//! `libshaketray.so` / `libshaketray.a` and the header `include/shaketray.h`, which
//! cbindgen generates from this file and its modules (`ffi/cbindgen.toml`; `ffi/tests/header.rs` fails
//! when the committed header is stale, and `SHAKETRAY_BLESS=1 cargo test -p shaketray-ffi
//! --test header` rewrites it). The conventions (statuses, ownership, threads, buffers,
//! versioning of the params struct) are in the header's preamble, in `cbindgen.toml`.
//!
//! Here: the constants and the C types. The entry points, by concern: [`status`] (version,
//! statuses, messages), [`params`], [`lifecycle`] (create, free, set a state, step),
//! [`reads`], [`snapshots`]; every one goes through [`boundary`] (panic guard, argument
//! checks, outputs); [`engine`] holds the handle and what the ABI does with it, [`tiers`]
//! the handles' capacity tiers and memory, [`meter`] the 1D meter, and [`message`] the
//! messages.
//!
//! Every entry point checks its arguments, runs inside `catch_unwind` and returns a
//! [`shaketray_status`]; the detailed message of a failure is recorded on the handle (or,
//! for calls without one, on the calling thread) for `shaketray_last_error`.
#![allow(non_camel_case_types)]
// Every unsafe operation sits in an `unsafe` block, even in an `unsafe fn`, and each block
// says why it is sound in a `// SAFETY:` comment (the caller's promises it relies on are
// listed in `boundary`).
#![deny(unsafe_op_in_unsafe_fn)]
#![deny(clippy::undocumented_unsafe_blocks)]
// Each entry point's documentation (which becomes the header) states what its pointers
// must be; a `# Safety` heading there would only repeat it in the header. (The lint asks
// nothing of crate-private functions; those taking raw pointers have a `# Safety` section.)
#![allow(clippy::missing_safety_doc)]
// A failure carries its message in fixed storage so that no error path allocates (callers
// of `shaketray_init_in` may have no heap); it is only ever built on failure.
#![allow(clippy::result_large_err)]

mod boundary;
mod engine;
mod message;
mod meter;
mod tiers;

// The entry points, by concern, in the order the header lists them (cbindgen reads the
// modules in the order they are declared here).
mod status;

mod params;

mod lifecycle;

mod reads;

mod snapshots;

use boundary::*;
// The entry points at the crate root too, for the Rust callers of the rlib (tests, fuzzing).
pub use lifecycle::*;
pub use params::*;
pub use reads::*;
pub use snapshots::*;
pub use status::*;

use core::ffi::{c_char, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};

use shaketray_kernel::{Counts, Error, Params, PlacementOptions, Settings, SpeciesParams};

use engine::{Config, Engine, Head, Init};
use message::{fail, panic_failure, record_thread, thread_message, Failure};
use meter::Reading;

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
const _: () = assert!(SHAKETRAY_MAX_PARTICLES == tiers::MAX_PARTICLES);
// The header's `placement_max_iterations` says "up to 6 passes": the kernel's count.
const _: () = assert!(PlacementOptions::PASSES == 6);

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
    /// Relaxation iterations of one pass of the random placement (default 100000); it
    /// makes up to 6 passes, each growing the jammed packing again, before
    /// `SHAKETRAY_STATUS_PLACEMENT_FAILED`.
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
        // SAFETY: `p` is zeroed memory of a `shaketray_params` with `size` set, `sys` a
        // local the library writes a handle into (then used on this thread only, and
        // freed last), `buf` a local array of `buf.len()` chars, which
        // `shaketray_last_error` NUL-terminates since its length is not 0.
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
