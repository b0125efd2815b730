// The C ABI fuzz target's program and checks, shared by `fuzz_targets/c_abi.rs` and by the
// regression test `ffi/tests/fuzz_regressions.rs` (both `include!` this file inside a
// module). `c_abi(data)` reads the fuzzer's bytes as a sequence of calls to the extern "C"
// entry points of libshaketray (`ffi/src/`), with fuzzer-chosen arguments, and panics when
// an invariant breaks. See README.md next to this file.
//
// Pointers are always NULL or valid for what the call may touch (misaligned ones included:
// they point into memory of the right size); passing wild pointers is the caller's error by
// contract, not something the library can detect. The handles the program uses are live
// handles, NULL, handles in its own memory after `shaketray_free` or with their magic word
// overwritten (the library must answer BAD_HANDLE), and pointers into its own memory that
// never were handles (never with the live magic word).

use core::ffi::{c_char, CStr};
use core::marker::PhantomData;
use core::mem::{align_of, size_of, size_of_val};
use core::ptr::{null, null_mut};

use fuzz_bytes::Bytes;
use shaketray::shaketray_status as S;
use shaketray::*;
use shaketray_kernel::hash::Fnv1a;
use shaketray_kernel::rng::SplitMix64;

/// `head.magic` of a live handle and of a released one (`ffi/src/tiers.rs`); the program
/// overwrites or forges only this word of a handle, never its tier.
const MAGIC: u64 = 0x5348_414b_4554_5259;
const DEAD: u64 = 0x4445_4144_2d2d_4844;
/// Longest message (`shaketray_last_error`).
const MESSAGE_MAX: usize = 512;
/// Bounds that keep one input fast: random placements of at most this many particles,
/// at most this many placement iterations, steps per input.
const MAX_PLACED: usize = 48;
const MAX_ITERATIONS: u32 = 2000;
const STEP_BUDGET: u64 = 3000;
const MAX_OPS: usize = 48;
const SLOTS: usize = 4;

// ---------------------------------------------------------------------------------------
// Input decoding

// The decoder is `fuzz_bytes::Bytes` (shared with the kernel's targets, `kernel/fuzz/`),
// over this table of special values, and a count that knows the ABI's tiers.

/// A count: small, at a tier edge, past the largest system, or anything.
trait Count {
    fn count(&mut self, small: usize) -> usize;
}

impl Count for Bytes<'_> {
    fn count(&mut self, small: usize) -> usize {
        match self.u8() % 8 {
            0 => 0,
            1 => [4096, 4097, 8192, 8193, 262_144, 262_145][self.u8() as usize % 6],
            2 => usize::MAX - (self.u8() as usize),
            3 => self.u64() as usize,
            _ => self.u8() as usize % (small + 1),
        }
    }
}

/// The special values `Bytes::f64_near` picks from.
pub const SPECIALS: [f64; 22] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    2.0,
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
];

// ---------------------------------------------------------------------------------------
// Pointers the program passes

/// NULL, a valid pointer, or a pointer `k` bytes past an aligned one (valid memory).
#[derive(Clone, Copy, Debug, PartialEq)]
enum Kind {
    Null,
    Valid,
    Misaligned(usize),
}

impl Kind {
    /// A pointer of this kind at `base`: NULL, `base` itself, or `k` bytes past it. The
    /// callers' memory has room for what a call may touch past those bytes.
    fn at<T>(self, base: *const u8) -> *const T {
        match self {
            Kind::Null => null(),
            Kind::Valid => base as *const T,
            Kind::Misaligned(k) => base.wrapping_add(k) as *const T,
        }
    }
}

fn kind(b: &mut Bytes, align: usize) -> Kind {
    match b.u8() % 8 {
        0 => Kind::Null,
        1 if align > 1 => Kind::Misaligned(1 + b.u8() as usize % (align - 1)),
        _ => Kind::Valid,
    }
}

const SENTINEL: u8 = 0xa5;
const SENTINEL_WORD: u64 = u64::from_ne_bytes([SENTINEL; 8]);

/// An output of type `T` the library may write: sentinel-filled memory and a pointer of
/// some kind into it.
struct Out<T> {
    words: Vec<u64>,
    /// `words` as made (the sentinel, and a struct's size field where it has one).
    initial: Vec<u64>,
    kind: Kind,
    _t: PhantomData<T>,
}

impl<T: Copy> Out<T> {
    fn new(b: &mut Bytes) -> Self {
        Self::of_kind(kind(b, align_of::<T>()))
    }
    fn valid() -> Self {
        Self::of_kind(Kind::Valid)
    }
    fn of_kind(kind: Kind) -> Self {
        assert!(align_of::<T>() <= 8);
        let words = vec![SENTINEL_WORD; size_of::<T>() / 8 + 2];
        Out {
            initial: words.clone(),
            words,
            kind,
            _t: PhantomData,
        }
    }
    /// A struct with a leading `size` (the header's "Structs"): mostly its own size, now
    /// and then an older one, none, one too large, or one no version has.
    fn sized(b: &mut Bytes) -> Self {
        let ours = size_of::<T>() as u32;
        let size = match b.u8() % 16 {
            0 => 0,
            1 => ours + 8,
            2 => 12,
            3 => b.u32(),
            4 | 5 => 8 * (1 + b.u8() as u32 % (ours / 8)),
            _ => ours,
        };
        Self::with_size(kind(b, align_of::<T>()), size)
    }
    /// A valid pointer to a struct of this library's size.
    fn valid_sized() -> Self {
        Self::with_size(Kind::Valid, size_of::<T>() as u32)
    }
    fn with_size(kind: Kind, size: u32) -> Self {
        let mut out = Self::of_kind(kind);
        if kind != Kind::Null {
            // SAFETY: room for a T past the pointer's (< 8) bytes of offset.
            unsafe { (out.ptr() as *mut u32).write_unaligned(size) };
        }
        out.initial = out.words.clone();
        out
    }
    /// The size field this struct was given (0 for a NULL pointer).
    fn size(&mut self) -> u32 {
        if self.kind == Kind::Null {
            return 0;
        }
        // SAFETY: as in `with_size`.
        unsafe { (self.ptr() as *const u32).read_unaligned() }
    }
    /// Into `words`, which has room for a T past 8 bytes.
    fn ptr(&mut self) -> *mut T {
        self.kind.at::<T>(self.words.as_mut_ptr() as *const u8) as *mut T
    }
    fn misaligned(&self) -> bool {
        matches!(self.kind, Kind::Misaligned(_))
    }
    fn untouched(&self) -> bool {
        self.words == self.initial
    }
    /// The value written (only after a successful call on a valid pointer).
    fn get(&self) -> T {
        assert_eq!(self.kind, Kind::Valid);
        // SAFETY: aligned, in bounds, and written by the library with a valid T.
        unsafe { (self.words.as_ptr() as *const T).read() }
    }
}

/// An output array of `len` elements of `T` (of an allocation of `alloc >= len`), NULL, or
/// misaligned, filled with the sentinel.
struct OutBuf<T> {
    words: Vec<u64>,
    ptr_kind: Kind,
    len: usize,
    _t: PhantomData<T>,
}

impl<T: Copy> OutBuf<T> {
    /// A size query, a NULL buffer with a length, or a buffer of a length near `needed`.
    fn new(b: &mut Bytes, needed: usize) -> Self {
        let (ptr_kind, len) = match b.u8() % 8 {
            0 => (Kind::Null, 0),
            1 => (Kind::Null, 1 + b.u8() as usize),
            2 => (Kind::Valid, needed.saturating_sub(1 + b.u8() as usize % 3)),
            3 => (Kind::Valid, needed + b.u8() as usize % 5),
            4 => (Kind::Valid, b.u16() as usize % (2 * needed + 8)),
            5 if align_of::<T>() > 1 => (
                Kind::Misaligned(1 + b.u8() as usize % (align_of::<T>() - 1)),
                needed,
            ),
            _ => (Kind::Valid, needed),
        };
        let bytes = len * size_of::<T>() + 16;
        OutBuf {
            words: vec![SENTINEL_WORD; bytes / 8 + 1],
            ptr_kind,
            len,
            _t: PhantomData,
        }
    }
    /// Into `words`, which has 16 bytes of room past `len` elements.
    fn ptr(&mut self) -> *mut T {
        self.ptr_kind.at::<T>(self.words.as_mut_ptr() as *const u8) as *mut T
    }
    fn misaligned(&self) -> bool {
        matches!(self.ptr_kind, Kind::Misaligned(_))
    }
    fn bytes(&self) -> &[u8] {
        // SAFETY: plain bytes of `words`.
        unsafe {
            core::slice::from_raw_parts(self.words.as_ptr() as *const u8, self.words.len() * 8)
        }
    }
    /// Whether no byte at or past element `from` was written.
    fn untouched_from(&self, from: usize) -> bool {
        self.bytes()[from * size_of::<T>()..]
            .iter()
            .all(|&x| x == SENTINEL)
    }
    fn get(&self, n: usize) -> Vec<T> {
        assert_eq!(self.ptr_kind, Kind::Valid);
        assert!(n <= self.len);
        // SAFETY: aligned, in bounds, written by the library.
        unsafe { core::slice::from_raw_parts(self.words.as_ptr() as *const T, n).to_vec() }
    }
}

/// An input array of `n` elements: NULL, valid, or misaligned (into memory of room enough).
struct InBuf<T> {
    words: Vec<u64>,
    ptr_kind: Kind,
    _t: PhantomData<T>,
}

impl<T: Copy> InBuf<T> {
    fn new(ptr_kind: Kind, values: &[T]) -> Self {
        let bytes = size_of_val(values) + 16;
        let mut words = vec![0u64; bytes / 8 + 1];
        let offset = match ptr_kind {
            Kind::Misaligned(k) => k,
            _ => 0,
        };
        // SAFETY: `words` has room for the values past `offset` (< 8) bytes.
        unsafe {
            let dst = (words.as_mut_ptr() as *mut u8).add(offset);
            core::ptr::copy_nonoverlapping(values.as_ptr() as *const u8, dst, size_of_val(values));
        }
        InBuf {
            words,
            ptr_kind,
            _t: PhantomData,
        }
    }
    /// Into `words`, where the values were copied.
    fn ptr(&self) -> *const T {
        self.ptr_kind.at(self.words.as_ptr() as *const u8)
    }
    fn misaligned(&self) -> bool {
        matches!(self.ptr_kind, Kind::Misaligned(_))
    }
}

// ---------------------------------------------------------------------------------------
// Documented statuses (include/shaketray.h). A misaligned pointer argument may also give
// INVALID_ARGUMENT (the status's own documentation), checked separately.

const GETTER: &[S] = &[S::Ok, S::NullPointer, S::BadHandle];
/// A read into a struct with a size field.
const GET_STRUCT: &[S] = &[S::Ok, S::NullPointer, S::BadHandle, S::UnknownStructSize];
const COPY: &[S] = &[S::Ok, S::NullPointer, S::BadHandle, S::BufferTooSmall];
const LAST_ERROR: &[S] = &[S::Ok, S::BufferTooSmall, S::NullPointer, S::BadHandle];
const PARAMS_DEFAULT: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidArgument,
    S::UnknownStructSize,
];
const PARAMS_VALIDATE: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidParams,
    S::UnknownStructSize,
];
const COUNTS: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidParams,
    S::UnknownStructSize,
    S::WrongDimension,
    S::InvalidArgument,
];
const SYSTEM_SIZE: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidArgument,
    S::CapacityExceeded,
];
const NEW: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidParams,
    S::UnknownStructSize,
    S::CapacityExceeded,
    S::OutOfMemory,
];
const SET_AREA_FRACTIONS: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::WrongDimension,
    S::InvalidArgument,
    S::CapacityExceeded,
    S::PlacementFailed,
    S::SimulationFailed,
];
const SET_RANDOM: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::CapacityExceeded,
    S::PlacementFailed,
    S::SimulationFailed,
];
const SET_BLOCK: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::WrongDimension,
    S::CapacityExceeded,
    S::PlacementFailed,
    S::SimulationFailed,
];
const SET_EXPLICIT: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::CapacityExceeded,
    S::InvalidArgument,
    S::SimulationFailed,
];
const INIT_IN: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::InvalidParams,
    S::UnknownStructSize,
    S::CapacityExceeded,
    S::BufferTooSmall,
    S::InvalidArgument,
];
const FREE: &[S] = &[S::Ok, S::BadHandle];
const STEP: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::NotReady,
    S::SimulationFailed,
    // A step count past u64::MAX.
    S::InvalidArgument,
];
const ORDER_PARAMETER: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::WrongDimension,
    S::InvalidArgument,
    S::CapacityExceeded,
];
const LARGE_SPACING: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::WrongDimension,
    S::NoValue,
];
const METER: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::WrongDimension,
    S::NotReady,
    S::NoValue,
    S::CapacityExceeded,
];
const SNAPSHOT_WRITE: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::NotReady,
    S::BufferTooSmall,
];
const SNAPSHOT_RESTORE: &[S] = &[
    S::Ok,
    S::NullPointer,
    S::BadHandle,
    S::SnapshotTruncated,
    S::SnapshotCorrupt,
    S::SnapshotIncompatible,
    S::SimulationFailed,
];

/// `message`: the failure's message, for the report (read only when it fails).
fn assert_allowed(
    name: &str,
    status: S,
    allowed: &[S],
    misaligned: bool,
    message: impl Fn() -> Vec<u8>,
) {
    let fine = allowed.contains(&status) || (misaligned && status == S::InvalidArgument);
    assert!(
        fine && status != S::Panic,
        "{name} returned {status:?} ({:?}), not one of its documented statuses {allowed:?}{}",
        String::from_utf8_lossy(&message()),
        if misaligned {
            " (or InvalidArgument for the misaligned pointer)"
        } else {
            ""
        }
    );
}

// ---------------------------------------------------------------------------------------
// Messages

/// The message `shaketray_last_error(sys)` gives, read the documented way (size query,
/// then the whole), checked to be at most 512 bytes and NUL-terminated.
unsafe fn message_of(sys: *const shaketray_system) -> Vec<u8> {
    let mut needed = usize::MAX;
    assert_eq!(shaketray_last_error(sys, null_mut(), 0, &mut needed), S::Ok);
    assert!(needed <= MESSAGE_MAX, "a message of {needed} bytes");
    let mut buf = vec![0x5au8; needed + 1];
    let mut again = usize::MAX;
    assert_eq!(
        shaketray_last_error(sys, buf.as_mut_ptr() as *mut c_char, buf.len(), &mut again),
        S::Ok
    );
    assert_eq!(again, needed);
    let text = CStr::from_bytes_until_nul(&buf).expect("message without a NUL");
    assert_eq!(text.to_bytes().len(), needed, "message shorter than told");
    text.to_bytes().to_vec()
}

/// A static string the library returns: non-NULL, NUL-terminated, non-empty UTF-8.
unsafe fn static_str(p: *const c_char, what: &str) -> String {
    assert!(!p.is_null(), "{what} is NULL");
    let s = CStr::from_ptr(p).to_str().expect("not UTF-8");
    assert!(!s.is_empty(), "{what} is empty");
    s.to_string()
}

// ---------------------------------------------------------------------------------------
// Handles

enum Slot {
    /// Nothing: its handle is NULL.
    Empty,
    /// Made by `shaketray_new*`, live.
    Owned(*mut shaketray_system),
    /// Made by `shaketray_init_in` in this memory at this byte offset; live while the
    /// magic word is the live one (not after `shaketray_free` or an overwrite).
    InPlace(Vec<u64>, usize),
    /// Memory that never held a handle, at this byte offset (maybe misaligned).
    Garbage(Vec<u64>, usize),
}

impl Slot {
    fn handle(&mut self) -> *mut shaketray_system {
        match self {
            Slot::Empty => null_mut(),
            Slot::Owned(h) => *h,
            Slot::InPlace(m, at) | Slot::Garbage(m, at) => {
                // SAFETY: within the memory.
                unsafe { (m.as_mut_ptr() as *mut u8).add(*at) as *mut shaketray_system }
            }
        }
    }
    fn live(&self) -> bool {
        match self {
            Slot::Owned(_) => true,
            // SAFETY: the memory holds at least a head.
            Slot::InPlace(m, at) => unsafe {
                ((m.as_ptr() as *const u8).add(*at) as *const u64).read_unaligned() == MAGIC
            },
            _ => false,
        }
    }
}

/// What can be read of a live handle's state, to compare before and after a call.
#[derive(Debug, PartialEq)]
struct Seen {
    hash: u64,
    ready: bool,
    count: usize,
    step: u64,
}

unsafe fn info_of(h: *mut shaketray_system) -> shaketray_info {
    let mut info = shaketray_info::default();
    assert_eq!(shaketray_get_info(h, &mut info), S::Ok);
    let (d, n) = (info.dimension, info.particles);
    assert!(d == 1 || d == 2, "dimension {d}");
    assert_eq!(info.large + info.small, n, "L + S != N");
    assert!(
        n <= info.capacity,
        "{n} particles in a capacity of {}",
        info.capacity
    );
    info
}

unsafe fn seen(h: *mut shaketray_system) -> Seen {
    let mut hash = 0;
    assert_eq!(shaketray_state_hash(h, &mut hash), S::Ok);
    let info = info_of(h);
    Seen {
        hash,
        ready: info.ready,
        count: info.particles as usize,
        step: info.step,
    }
}

/// The 1D meter's sample count (None in 2D).
unsafe fn meter_samples(h: *mut shaketray_system) -> Option<u64> {
    let info = info_of(h);
    (info.dimension == 1).then_some(info.meter_samples)
}

unsafe fn dimension_of(h: *mut shaketray_system) -> u32 {
    info_of(h).dimension
}

unsafe fn capacity_of(h: *mut shaketray_system) -> usize {
    info_of(h).capacity as usize
}

unsafe fn params_of(h: *mut shaketray_system) -> shaketray_params {
    let mut p = Out::<shaketray_params>::valid_sized();
    assert_eq!(shaketray_get_params(h, p.ptr()), S::Ok);
    p.get()
}

unsafe fn default_params(dimension: u32) -> shaketray_params {
    let mut p = Out::<shaketray_params>::valid_sized();
    assert_eq!(shaketray_params_default(dimension, p.ptr()), S::Ok);
    p.get()
}

/// The 14 physical parameters in a snapshot's order (kernel/src/snapshot.rs).
fn words(p: &shaketray_params) -> [f64; 14] {
    let [l, s] = p.species;
    [
        p.box_size,
        p.dt,
        p.stiffness,
        p.amplitude,
        p.frequency,
        l.mass,
        l.diameter,
        l.tray_friction,
        s.mass,
        s.diameter,
        s.tray_friction,
        p.restitution[0][0],
        p.restitution[0][1],
        p.restitution[1][1],
    ]
}

fn reseal(bytes: &mut [u8]) {
    if bytes.len() >= 8 {
        let end = bytes.len() - 8;
        let mut h = Fnv1a::new();
        h.bytes(&bytes[..end]);
        bytes[end..].copy_from_slice(&h.finish().to_le_bytes());
    }
}

// ---------------------------------------------------------------------------------------
// The program

/// The same creation call again, into another handle.
type Twin = Box<dyn Fn(*mut *mut shaketray_system) -> S>;

struct Harness<'a> {
    b: Bytes<'a>,
    /// The params struct the calls get (a pointer of some kind to a copy of it).
    p: shaketray_params,
    slots: [Slot; SLOTS],
    /// The last snapshot written, with the writer's hash and capacity.
    snap: Option<(Vec<u8>, u64, usize)>,
    steps_left: u64,
}

/// Run the fuzzer's bytes as calls into the C ABI; panics when an invariant breaks.
pub fn c_abi(data: &[u8]) {
    let mut b = Bytes::new(data, &SPECIALS);
    let dim = if b.bool() { 2 } else { 1 };
    // SAFETY: every pointer the harness passes is NULL or valid for the call.
    unsafe {
        let mut h = Harness {
            p: default_params(dim),
            b,
            slots: [Slot::Empty, Slot::Empty, Slot::Empty, Slot::Empty],
            snap: None,
            steps_left: STEP_BUDGET,
        };
        h.p.placement_max_iterations = h.p.placement_max_iterations.min(MAX_ITERATIONS);
        let mut ops = 0;
        while !h.b.is_empty() && ops < MAX_OPS {
            h.op();
            ops += 1;
        }
        h.teardown();
    }
}

impl Harness<'_> {
    unsafe fn op(&mut self) {
        match self.b.u8() % 24 {
            0 | 1 => self.mutate_params(),
            2 => self.params_default(),
            3 => self.params_validate(),
            4 => self.counts(),
            5 => self.system_size(),
            6..=8 => self.create(),
            9 => self.init_in(),
            10 => self.free(),
            11 | 12 => self.set_state(),
            13 | 14 => self.step(),
            15 => self.getter(),
            16 => self.observable(),
            17 => self.copy(),
            18 => self.snapshot_write(),
            19 | 20 => self.snapshot_restore(),
            21 => self.last_error(),
            22 => self.statuses(),
            _ => self.forge(),
        }
    }

    fn slot(&mut self) -> usize {
        self.b.u8() as usize % SLOTS
    }

    /// A pointer to (a copy of) the params struct: NULL, valid or misaligned. The copy
    /// lives in the returned buffer.
    fn params_ptr(&mut self) -> InBuf<shaketray_params> {
        let k = kind(&mut self.b, align_of::<shaketray_params>());
        InBuf::new(k, core::slice::from_ref(&self.p))
    }

    /// Check the status of a call made on slot `i`'s handle `h`, which was `live` before.
    /// A failed call on a live handle leaves it usable and tells a message; a call on NULL
    /// or a dead handle is NULL_POINTER or BAD_HANDLE and leaves the thread's message.
    unsafe fn judge(
        &mut self,
        name: &str,
        h: *mut shaketray_system,
        live: bool,
        status: S,
        allowed: &[S],
        misaligned: bool,
    ) {
        assert_ne!(
            status,
            S::Panic,
            "{name}: a panic was caught inside the library"
        );
        if h.is_null() {
            assert_eq!(status, S::NullPointer, "{name} on a NULL handle");
            assert!(!message_of(null()).is_empty(), "{name}: no thread message");
            return;
        }
        if !live {
            assert_eq!(status, S::BadHandle, "{name} on a dead or forged handle");
            assert!(!message_of(null()).is_empty(), "{name}: no thread message");
            return;
        }
        assert_allowed(name, status, allowed, misaligned, || message_of(h));
        if status != S::Ok {
            let m = message_of(h);
            assert!(
                !m.is_empty(),
                "{name} failed with {status:?} and no message"
            );
            // Still usable: every reading answers (`seen` checks the counts).
            seen(h);
        }
    }

    /// After a handle-less call failed: a thread message is there.
    unsafe fn judge_free(&self, name: &str, status: S, allowed: &[S], misaligned: bool) {
        assert_allowed(name, status, allowed, misaligned, || message_of(null()));
        if status != S::Ok {
            assert!(
                !message_of(null()).is_empty(),
                "{name} failed with no message"
            );
        }
    }

    // -- params ---------------------------------------------------------------------------

    fn mutate_params(&mut self) {
        let b = &mut self.b;
        let p = &mut self.p;
        match b.u8() % 26 {
            0 => p.box_size = b.f64_near(p.box_size),
            1 => p.dt = b.f64_near(p.dt),
            2 => p.stiffness = b.f64_near(p.stiffness),
            3 => p.amplitude = b.f64_near(p.amplitude),
            4 => p.frequency = b.f64_near(p.frequency),
            5 => p.species[0].mass = b.f64_near(p.species[0].mass),
            6 => p.species[0].diameter = b.f64_near(p.species[0].diameter),
            7 => p.species[0].tray_friction = b.f64_near(p.species[0].tray_friction),
            8 => p.species[1].mass = b.f64_near(p.species[1].mass),
            9 => p.species[1].diameter = b.f64_near(p.species[1].diameter),
            10 => p.species[1].tray_friction = b.f64_near(p.species[1].tray_friction),
            11 => p.restitution[0][0] = b.f64_near(p.restitution[0][0]),
            12 => p.restitution[0][1] = b.f64_near(p.restitution[0][1]),
            13 => p.restitution[1][0] = b.f64_near(p.restitution[1][0]),
            14 => p.restitution[1][1] = b.f64_near(p.restitution[1][1]),
            15 => {
                let e = b.f64_near(0.5);
                p.restitution[0][1] = e;
                p.restitution[1][0] = e;
            }
            16 => p.meter_start = b.f64_near(p.meter_start),
            17 => p.meter_end = b.f64_near(p.meter_end),
            18 => p.neighbour_skin = b.f64_near(0.25),
            19 => p.overlap_limit = b.f64_near(p.overlap_limit),
            20 => p.placement_tolerance = b.f64_near(p.placement_tolerance),
            21 => p.placement_max_iterations = b.u32(),
            22 => {
                // An older header's size, none, a newer one's, or one no version has.
                let ours = size_of::<shaketray_params>() as u32;
                p.size = match b.u8() % 6 {
                    0 => ours,
                    1 => 8 * (1 + b.u8() as u32 % (ours / 8)),
                    2 => 0,
                    3 => ours + 8,
                    4 => 12,
                    _ => b.u32(),
                }
            }
            23 => {
                p.dimension = if b.bool() {
                    3 - p.dimension.clamp(1, 2)
                } else {
                    b.u32()
                }
            }
            24 => {
                // A smaller, coarser world: fewer particles per area fraction.
                p.box_size = 2.0 + b.unit() * 10.0;
                p.dt *= 1.0 + 9.0 * b.unit();
            }
            _ => {
                // Everything raw.
                p.box_size = f64::from_bits(b.u64());
                p.dt = f64::from_bits(b.u64());
                p.amplitude = f64::from_bits(b.u64());
            }
        }
        p.placement_max_iterations = p.placement_max_iterations.min(MAX_ITERATIONS);
    }

    unsafe fn params_default(&mut self) {
        let dim = match self.b.u8() % 4 {
            0 => 1,
            1 => 2,
            2 => 0,
            _ => self.b.u32(),
        };
        let mut out = Out::<shaketray_params>::sized(&mut self.b);
        let size = out.size();
        let s = shaketray_params_default(dim, out.ptr());
        self.judge_free(
            "shaketray_params_default",
            s,
            PARAMS_DEFAULT,
            out.misaligned(),
        );
        let known = size >= 8 && size % 8 == 0 && size as usize <= size_of::<shaketray_params>();
        if s == S::UnknownStructSize {
            assert!(!known, "size {size} refused");
        }
        if s == S::Ok {
            assert!(dim == 1 || dim == 2);
            assert!(known, "size {size} taken");
            // Only the struct's own bytes are written.
            let words = size as usize / 8;
            if out.kind == Kind::Valid {
                assert_eq!(
                    out.words[words..],
                    out.initial[words..],
                    "written past size {size}"
                );
            }
            if !out.ptr().is_null()
                && !out.misaligned()
                && known
                && size as usize == size_of::<shaketray_params>()
            {
                let p = out.get();
                assert_eq!(p.dimension, dim);
                assert_eq!(
                    shaketray_params_validate(&p),
                    S::Ok,
                    "the defaults are invalid"
                );
                if self.b.bool() {
                    self.p = p;
                    self.p.placement_max_iterations =
                        p.placement_max_iterations.min(MAX_ITERATIONS);
                }
            }
        } else {
            assert!(out.untouched(), "shaketray_params_default wrote on failure");
            if !out.ptr().is_null() && !out.misaligned() && known {
                assert!(dim != 1 && dim != 2);
            }
        }
    }

    unsafe fn params_validate(&mut self) {
        let p = self.params_ptr();
        let s = shaketray_params_validate(p.ptr());
        self.judge_free(
            "shaketray_params_validate",
            s,
            PARAMS_VALIDATE,
            p.misaligned(),
        );
        // A system takes exactly the params the check takes.
        if self.b.bool() {
            let mut out = Out::<*mut shaketray_system>::valid();
            let made = shaketray_new(p.ptr(), 0, out.ptr());
            self.judge_free("shaketray_new", made, NEW, p.misaligned());
            if made == S::Ok {
                assert_eq!(s, S::Ok, "validate refused what shaketray_new took");
                assert_eq!(shaketray_free(out.get()), S::Ok);
            } else if made != S::OutOfMemory {
                assert_eq!(made, s, "validate and shaketray_new disagree");
                assert!(out.get().is_null());
            }
        }
    }

    unsafe fn counts(&mut self) {
        let p = self.params_ptr();
        let (rl, rs) = (self.b.f64_near(0.1), self.b.f64_near(0.1));
        let mut nl = Out::<usize>::new(&mut self.b);
        let mut ns = Out::<usize>::new(&mut self.b);
        let s = shaketray_counts_for_area_fractions(p.ptr(), rl, rs, nl.ptr(), ns.ptr());
        let mis = p.misaligned() || nl.misaligned() || ns.misaligned();
        self.judge_free("shaketray_counts_for_area_fractions", s, COUNTS, mis);
        if s != S::Ok {
            assert!(
                nl.untouched() && ns.untouched(),
                "counts written on failure"
            );
        }
    }

    /// The counts of area fractions under `params`, or None when they are refused (the
    /// creation then fails as fast).
    unsafe fn placed_counts(params: *const shaketray_params, rl: f64, rs: f64) -> Option<usize> {
        let (mut nl, mut ns) = (0usize, 0usize);
        match shaketray_counts_for_area_fractions(params, rl, rs, &mut nl, &mut ns) {
            S::Ok => Some(nl.saturating_add(ns)),
            _ => None,
        }
    }

    unsafe fn system_size(&mut self) {
        let dim = match self.b.u8() % 4 {
            0 => 1,
            1 | 2 => 2,
            _ => self.b.u32(),
        };
        let cap = self.b.count(10_000);
        let mut size = Out::<usize>::new(&mut self.b);
        let mut align = Out::<usize>::new(&mut self.b);
        let s = shaketray_system_size(dim, cap, size.ptr(), align.ptr());
        let mis = size.misaligned() || align.misaligned();
        self.judge_free("shaketray_system_size", s, SYSTEM_SIZE, mis);
        if s == S::Ok {
            let (size, align) = (size.get(), align.get());
            assert!(
                size > 0 && align.is_power_of_two(),
                "size {size}, align {align}"
            );
            assert!(cap <= SHAKETRAY_MAX_PARTICLES);
        } else {
            assert!(
                size.untouched() && align.untouched(),
                "sizes written on failure"
            );
        }
    }

    // -- creating and releasing ---------------------------------------------------------

    /// Put a new live handle into slot `i`, releasing what was there.
    unsafe fn put(&mut self, i: usize, slot: Slot) {
        self.release(i);
        self.slots[i] = slot;
    }

    unsafe fn release(&mut self, i: usize) {
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        if !h.is_null() {
            let s = shaketray_free(h);
            assert_eq!(s, if live { S::Ok } else { S::BadHandle }, "shaketray_free");
        }
        self.slots[i] = Slot::Empty;
    }

    /// Explicit arrays of `n` particles in `d` dimensions, with pointers of any kind.
    fn explicit(&mut self, n: usize, d: usize) -> (InBuf<u8>, InBuf<f64>, InBuf<f64>, u64) {
        let b = &mut self.b;
        let w = if self.p.box_size.is_finite() && self.p.box_size > 0.0 {
            self.p.box_size
        } else {
            40.0
        };
        let mut mix = SplitMix64::new(b.u64());
        let codes = b.u8();
        let species: Vec<u8> = (0..n)
            .map(|i| match codes % 4 {
                0 => (i % 2) as u8,
                1 => u8::from(i >= n / 3),
                2 => (mix.next_u64() % 2) as u8,
                _ => mix.next_u64() as u8 % 3,
            })
            .collect();
        let spacing = 1.2
            * self.p.species[0]
                .diameter
                .abs()
                .max(self.p.species[1].diameter.abs());
        let pattern = b.u8() % 4;
        let per_row = ((w / spacing.max(1e-9)).floor() as usize).max(1);
        let positions: Vec<f64> = (0..n * d)
            .map(|k| {
                let (i, a) = (k / d, k % d);
                match pattern {
                    0 => {
                        let cell = if a == 0 { i % per_row } else { i / per_row };
                        (cell as f64 + 0.5) * spacing
                    }
                    1 => mix.next_unit() * w,
                    2 => (mix.next_unit() - 0.5) * 1e6,
                    _ => f64::from_bits(mix.next_u64()),
                }
            })
            .collect();
        let vpattern = b.u8() % 4;
        let velocities: Vec<f64> = (0..n * d)
            .map(|_| match vpattern {
                0 => 0.0,
                1 => (mix.next_unit() - 0.5) * 20.0,
                2 => (mix.next_unit() - 0.5) * 1e12,
                _ => f64::from_bits(mix.next_u64()),
            })
            .collect();
        let step = match b.u8() % 4 {
            0 => 0,
            1 => u64::MAX - b.u8() as u64,
            _ => b.u64(),
        };
        let kinds = [kind(b, 1), kind(b, 8), kind(b, 8)];
        (
            InBuf::new(kinds[0], &species),
            InBuf::new(kinds[1], &positions),
            InBuf::new(kinds[2], &velocities),
            step,
        )
    }

    /// Small (placed quickly) or past every capacity.
    fn placed_count(&mut self) -> usize {
        match self.b.u8() % 8 {
            0 => SHAKETRAY_MAX_PARTICLES + 1 + self.b.u8() as usize,
            1 => usize::MAX - self.b.u8() as usize,
            _ => self.b.u8() as usize % (MAX_PLACED / 2 + 1),
        }
    }

    /// `shaketray_new`, then (mostly) one of the `shaketray_set_*` calls on the new handle:
    /// the one way to make a system with a state.
    unsafe fn create(&mut self) {
        let i = self.slot();
        let params = self.params_ptr();
        let mut out = Out::<*mut shaketray_system>::new(&mut self.b);
        let mis = params.misaligned() || out.misaligned();
        let dim = self.p.dimension as usize;
        // The capacity to ask for, the state to set, its statuses, whether its pointers
        // may be misaligned, and the particle count and step it should give.
        type Set = Box<dyn Fn(*mut shaketray_system) -> S>;
        type Plan<'a> = (
            &'a str,
            usize,
            Option<Set>,
            &'a [S],
            bool,
            Option<(usize, u64)>,
        );
        let (name, cap, set, allowed, set_mis, want): Plan = match self.b.u8() % 5 {
            0 => (
                "shaketray_new",
                self.b.count(10_000),
                None,
                NEW,
                false,
                None,
            ),
            1 => {
                let (rl, rs) = (self.b.f64_near(0.05), self.b.f64_near(0.05));
                let seed = self.b.u64();
                let planned = Self::placed_counts(params.ptr(), rl, rs);
                if planned.is_some_and(|n| n > MAX_PLACED) {
                    return;
                }
                let set: Set = Box::new(move |h| shaketray_set_area_fractions(h, rl, rs, seed));
                let name = "shaketray_set_area_fractions";
                let cap = planned.unwrap_or(0);
                (
                    name,
                    cap,
                    Some(set),
                    SET_AREA_FRACTIONS,
                    false,
                    planned.map(|n| (n, 0)),
                )
            }
            2 => {
                let (nl, ns, seed) = (self.placed_count(), self.placed_count(), self.b.u64());
                let set: Set = Box::new(move |h| shaketray_set_random(h, nl, ns, seed));
                let n = nl.wrapping_add(ns);
                let cap = nl.saturating_add(ns);
                (
                    "shaketray_set_random",
                    cap,
                    Some(set),
                    SET_RANDOM,
                    false,
                    Some((n, 0)),
                )
            }
            3 => {
                let (nl, ns) = (self.placed_count(), self.placed_count());
                let set: Set = Box::new(move |h| shaketray_set_block(h, nl, ns));
                let (n, cap) = (nl.wrapping_add(ns), nl.saturating_add(ns));
                (
                    "shaketray_set_block",
                    cap,
                    Some(set),
                    SET_BLOCK,
                    false,
                    Some((n, 0)),
                )
            }
            _ => {
                let n = match self.b.u8() % 8 {
                    0 => SHAKETRAY_MAX_PARTICLES + 1,
                    1 => 9000,
                    _ => self.b.u8() as usize % 65,
                };
                let d = if dim == 1 { 1 } else { 2 };
                let (sp, x, v, step) = if n <= 64 {
                    self.explicit(n, d)
                } else {
                    // Too many for the arrays the program makes: NULL (never read).
                    (
                        InBuf::new(Kind::Null, &[]),
                        InBuf::new(Kind::Null, &[]),
                        InBuf::new(Kind::Null, &[]),
                        0,
                    )
                };
                let set_mis = sp.misaligned() || x.misaligned() || v.misaligned();
                let set: Set = Box::new(move |h| {
                    shaketray_set_explicit(h, n, sp.ptr(), x.ptr(), v.ptr(), step)
                });
                let name = "shaketray_set_explicit";
                (name, n, Some(set), SET_EXPLICIT, set_mis, Some((n, step)))
            }
        };
        let twin = self.b.u8() % 4 == 0;
        let s = shaketray_new(params.ptr(), cap, out.ptr());
        self.judge_free("shaketray_new", s, NEW, mis);
        if out.ptr().is_null() || out.misaligned() {
            assert_ne!(
                s,
                S::Ok,
                "shaketray_new succeeded with no place for the handle"
            );
            assert!(out.untouched());
            return;
        }
        let h = out.get();
        if s != S::Ok {
            assert!(h.is_null(), "shaketray_new failed but *out is not NULL");
            return;
        }
        assert!(!h.is_null(), "shaketray_new succeeded with a NULL handle");
        self.put(i, Slot::Owned(h));
        assert_eq!(dimension_of(h) as usize, dim, "shaketray_new: dimension");
        assert!(capacity_of(h) >= cap, "shaketray_new: capacity");
        let empty = seen(h);
        assert!(!empty.ready && empty.count == 0, "a new system has a state");
        let Some(set) = set else { return };
        let s = set(h);
        self.judge(name, h, true, s, allowed, set_mis);
        if want.is_none() {
            assert_ne!(s, S::Ok, "area fractions refused by the counts, taken here");
        }
        let state = seen(h);
        if s != S::Ok {
            // A fresh system: whatever failed, it still holds no state.
            let none = !state.ready && state.count == 0;
            assert!(
                none,
                "{name} failed on a new system and left a state: {state:?}"
            );
            return;
        }
        let (n, step) = want.expect("a state was asked for");
        assert!(state.ready, "{name}: not ready");
        assert_eq!(
            (state.count, state.step),
            (n, step),
            "{name}: count and step"
        );
        // Deterministic: a second system made the same way holds the same state.
        if twin {
            let mut t = null_mut();
            let p = self.p;
            assert_eq!(shaketray_new(&p, cap, &mut t), S::Ok, "shaketray_new again");
            assert_eq!(
                set(t),
                S::Ok,
                "{name}: the same call failed the second time"
            );
            assert_eq!(seen(t), state, "{name}: the same call made another state");
            assert_eq!(shaketray_free(t), S::Ok);
        }
    }

    unsafe fn init_in(&mut self) {
        let i = self.slot();
        let dim = self.p.dimension;
        let cap = match self.b.u8() % 4 {
            0 => self.b.count(10_000),
            _ => self.b.u8() as usize,
        };
        // The memory: the size the library asks for (or less, or more), aligned or
        // not, always valid for the `memory_size` bytes the call is told.
        let (mut size, mut align) = (0usize, 0usize);
        let sized = shaketray_system_size(dim, cap, &mut size, &mut align) == S::Ok;
        let (size, align) = if sized { (size, align) } else { (4096, 8) };
        let memory_size = match self.b.u8() % 6 {
            0 => size.saturating_sub(1 + self.b.u8() as usize),
            1 => 0,
            2 => size + self.b.u8() as usize % 8,
            _ => size,
        };
        let mut mem = vec![0u64; (memory_size.max(size) + align + 16) / 8 + 1];
        let base = mem.as_mut_ptr() as usize;
        let mut at = (align - base % align) % align;
        let mis_mem = self.b.u8() % 8 == 0;
        if mis_mem {
            at += 1 + self.b.u8() as usize % 7;
        }
        let memory = if self.b.u8() % 16 == 0 {
            null_mut()
        } else {
            (mem.as_mut_ptr() as *mut u8).add(at) as *mut core::ffi::c_void
        };
        let params = self.params_ptr();
        let mut out = Out::<*mut shaketray_system>::new(&mut self.b);
        let s = shaketray_init_in(memory, memory_size, params.ptr(), cap, out.ptr());
        let mis = params.misaligned() || out.misaligned() || mis_mem;
        self.judge_free("shaketray_init_in", s, INIT_IN, mis);
        if s != S::Ok {
            // Documented: *out is NULL on failure (when it can be written at all).
            if out.kind == Kind::Valid {
                assert!(
                    out.get().is_null(),
                    "shaketray_init_in failed, *out not NULL"
                );
            } else {
                assert!(out.untouched(), "shaketray_init_in wrote through a bad out");
            }
            return;
        }
        let h = out.get();
        assert_eq!(h as usize, memory as usize, "the handle is not the memory");
        self.put(i, Slot::InPlace(mem, at));
        assert!(self.slots[i].live());
        let state = seen(h);
        assert!(!state.ready && state.count == 0);
        assert!(capacity_of(h) >= cap);
    }

    unsafe fn free(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let s = shaketray_free(h);
        assert_allowed("shaketray_free", s, FREE, false, || message_of(null()));
        if h.is_null() {
            assert_eq!(s, S::Ok, "shaketray_free(NULL)");
            return;
        }
        assert_eq!(s, if live { S::Ok } else { S::BadHandle }, "shaketray_free");
        match self.slots[i] {
            // Memory returned to the allocator: never touched again.
            Slot::Owned(_) => self.slots[i] = Slot::Empty,
            // The memory is ours again; the stale handle must answer BAD_HANDLE.
            _ => {
                assert!(!self.slots[i].live());
                let mut info = shaketray_info::default();
                assert_eq!(shaketray_get_info(h, &mut info), S::BadHandle);
                assert_eq!(
                    shaketray_last_error(h, null_mut(), 0, null_mut()),
                    S::BadHandle
                );
            }
        }
    }

    /// Overwrite the magic word of an in-place handle, or point a slot at memory that
    /// never was a handle.
    unsafe fn forge(&mut self) {
        let i = self.slot();
        if let Slot::InPlace(m, at) = &mut self.slots[i] {
            if self.b.bool() {
                let mut word = if self.b.bool() { DEAD } else { self.b.u64() };
                if word == MAGIC {
                    word ^= 1;
                }
                ((m.as_mut_ptr() as *mut u8).add(*at) as *mut u64).write_unaligned(word);
                return;
            }
        }
        let mut mem: Vec<u64> = (0..64).map(|_| self.b.u64()).collect();
        let at = if self.b.bool() {
            0
        } else {
            self.b.u8() as usize % 8
        };
        if self.b.bool() {
            mem[0] = DEAD;
        }
        // Never the live magic word where the library looks (a forged live handle is the
        // caller's error).
        let word = (mem.as_mut_ptr() as *mut u8).add(at) as *mut u64;
        if word.read_unaligned() == MAGIC {
            word.write_unaligned(!MAGIC);
        }
        self.put(i, Slot::Garbage(mem, at));
    }

    // -- states and steps ---------------------------------------------------------------

    unsafe fn set_state(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let d = if live { dimension_of(h) as usize } else { 2 };
        let before = if live {
            Some((seen(h), meter_samples(h)))
        } else {
            None
        };
        let (name, s, want) = match self.b.u8() % 4 {
            0 => {
                let (rl, rs, seed) = (self.b.f64_near(0.05), self.b.f64_near(0.05), self.b.u64());
                let planned = if live {
                    let p = params_of(h);
                    Self::placed_counts(&p, rl, rs)
                } else {
                    None
                };
                if planned.is_some_and(|n| n > MAX_PLACED) {
                    return;
                }
                let s = shaketray_set_area_fractions(h, rl, rs, seed);
                self.judge(
                    "shaketray_set_area_fractions",
                    h,
                    live,
                    s,
                    SET_AREA_FRACTIONS,
                    false,
                );
                ("shaketray_set_area_fractions", s, planned.map(|n| (n, 0)))
            }
            1 => {
                let (nl, ns, seed) = (self.placed_count(), self.placed_count(), self.b.u64());
                let s = shaketray_set_random(h, nl, ns, seed);
                self.judge("shaketray_set_random", h, live, s, SET_RANDOM, false);
                ("shaketray_set_random", s, Some((nl.wrapping_add(ns), 0)))
            }
            2 => {
                let (nl, ns) = (self.placed_count(), self.placed_count());
                let s = shaketray_set_block(h, nl, ns);
                self.judge("shaketray_set_block", h, live, s, SET_BLOCK, false);
                ("shaketray_set_block", s, Some((nl.wrapping_add(ns), 0)))
            }
            _ => {
                let n = match self.b.u8() % 8 {
                    0 => SHAKETRAY_MAX_PARTICLES + 1,
                    _ => self.b.u8() as usize % 65,
                };
                let (sp, x, v, step) = if n <= 64 {
                    self.explicit(n, d)
                } else {
                    (
                        InBuf::new(Kind::Null, &[]),
                        InBuf::new(Kind::Null, &[]),
                        InBuf::new(Kind::Null, &[]),
                        0,
                    )
                };
                let s = shaketray_set_explicit(h, n, sp.ptr(), x.ptr(), v.ptr(), step);
                let mis = sp.misaligned() || x.misaligned() || v.misaligned();
                self.judge("shaketray_set_explicit", h, live, s, SET_EXPLICIT, mis);
                ("shaketray_set_explicit", s, Some((n, step)))
            }
        };
        if !live {
            return;
        }
        let after = seen(h);
        if s == S::Ok {
            let (n, step) = want.expect("a state was asked for");
            assert!(after.ready, "{name}: not ready after success");
            assert_eq!(
                (after.count, after.step),
                (n, step),
                "{name}: count and step"
            );
        } else if after.ready {
            // A failure leaves the state as it was (its meter included) or empties the
            // system.
            let after = (after, meter_samples(h));
            assert_eq!(
                Some(&after),
                before.as_ref(),
                "{name} failed and changed the state"
            );
        }
    }

    unsafe fn step(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let before = if live { Some(seen(h)) } else { None };
        let ready = before.as_ref().is_some_and(|s| s.ready);
        let steps = match self.b.u8() % 8 {
            0 => 0,
            // Unbounded only where nothing may run.
            1 if !ready => u64::MAX - self.b.u8() as u64,
            2 => self.b.u16() as u64 % 500,
            _ => self.b.u8() as u64 % 64,
        };
        if ready {
            if steps > self.steps_left {
                return;
            }
            self.steps_left -= steps;
        }
        let s = shaketray_step(h, steps);
        self.judge("shaketray_step", h, live, s, STEP, false);
        let Some(before) = before else { return };
        let after = seen(h);
        match s {
            S::Ok => {
                assert!(before.ready && after.ready, "stepped when not ready");
                assert_eq!(after.step, before.step.wrapping_add(steps), "step count");
                assert_eq!(after.count, before.count);
            }
            S::NotReady => assert!(!before.ready && !after.ready),
            S::SimulationFailed => {
                assert!(!after.ready, "a failed step left the system ready");
                assert_eq!(
                    shaketray_step(h, 1),
                    S::NotReady,
                    "stepping after a failure"
                );
            }
            // Refused before any step: the step count would pass u64::MAX.
            S::InvalidArgument => {
                assert!(before.ready && before.step.checked_add(steps).is_none());
                assert_eq!(after, before, "a refused step changed the state");
            }
            _ => unreachable!(),
        }
    }

    // -- reading ------------------------------------------------------------------------

    unsafe fn getter(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        macro_rules! get {
            ($f:ident, $t:ty, $allowed:expr, |$v:ident| $check:expr) => {{
                let mut out = Out::<$t>::new(&mut self.b);
                let s = $f(h, out.ptr());
                self.judge(stringify!($f), h, live, s, $allowed, out.misaligned());
                if s == S::Ok {
                    if !out.misaligned() {
                        let $v = out.get();
                        $check;
                    }
                } else {
                    assert!(out.untouched(), "{} wrote on failure", stringify!($f));
                }
            }};
        }
        macro_rules! get_struct {
            ($f:ident, $t:ty, |$v:ident| $check:expr) => {{
                let mut out = Out::<$t>::sized(&mut self.b);
                let size = out.size();
                let s = $f(h, out.ptr());
                self.judge(stringify!($f), h, live, s, GET_STRUCT, out.misaligned());
                let known = size >= 8 && size % 8 == 0 && size as usize <= size_of::<$t>();
                if s == S::UnknownStructSize {
                    assert!(!known, "{}: size {size} refused", stringify!($f));
                }
                if s == S::Ok {
                    assert!(known, "{}: size {size} taken", stringify!($f));
                    if out.kind == Kind::Valid {
                        let words = size as usize / 8;
                        assert_eq!(out.words[words..], out.initial[words..], "past size");
                        assert_eq!(out.size(), size, "the size field was changed");
                        if size as usize == size_of::<$t>() {
                            let $v = out.get();
                            $check;
                        }
                    }
                } else {
                    assert!(out.untouched(), "{} wrote on failure", stringify!($f));
                }
            }};
        }
        match self.b.u8() % 6 {
            0 => get_struct!(shaketray_get_info, shaketray_info, |info| {
                let s = seen(h);
                assert_eq!(
                    (info.ready, info.particles, info.step),
                    (s.ready, s.count as u64, s.step)
                );
                assert!(info.capacity >= 4096 && info.particles <= info.capacity);
                // t = n dt (kernel/src/system.rs), for a system holding a state.
                if info.ready {
                    assert_eq!(info.time, info.step as f64 * params_of(h).dt, "t != n dt");
                }
                assert!(info.time >= 0.0 && !info.time.is_nan());
                assert_eq!(
                    Some(info.meter_samples).filter(|_| info.dimension == 1),
                    meter_samples(h)
                );
            }),
            1 => get_struct!(shaketray_get_params, shaketray_params, |p| assert_eq!(
                shaketray_params_validate(&p),
                S::Ok,
                "a system's params do not validate"
            )),
            2 => get_struct!(shaketray_get_counters, shaketray_counters, |c| assert!(
                c.neighbour_fallbacks <= c.neighbour_builds
                    && c.placement_max_overlap >= 0.0
                    && c.deepest_overlap.partial_cmp(&c.deepest_overlap_seen)
                        != Some(core::cmp::Ordering::Greater),
                "counters {c:?}"
            )),
            3 => get_struct!(shaketray_get_profile, shaketray_profile, |t| {
                let phases = t.neighbour_seconds + t.force_seconds + t.integration_seconds;
                let all = [
                    phases,
                    t.meter_seconds,
                    t.order_parameter_seconds,
                    t.placement_seconds,
                ];
                assert!(all.iter().all(|x| *x >= 0.0), "profile {t:?}");
                assert!(
                    phases <= t.step_seconds * (1.0 + 1e-9) + 1e-9,
                    "profile {t:?}"
                );
                assert!(t.steps <= seen(h).step, "profile {t:?}");
            }),
            4 => get!(shaketray_state_hash, u64, GETTER, |v| assert_eq!(
                v,
                seen(h).hash
            )),
            _ => {
                // Every read on a handle of any kind, one after another (a failing step
                // just before included): each answers with a documented status.
                let mut info = shaketray_info::default();
                let s = shaketray_get_info(h, &mut info);
                self.judge("shaketray_get_info", h, live, s, GET_STRUCT, false);
                let mut v = 0.0;
                for (name, s, allowed) in [
                    (
                        "shaketray_order_parameter",
                        shaketray_order_parameter(h, 40, &mut v),
                        ORDER_PARAMETER,
                    ),
                    (
                        "shaketray_large_spacing",
                        shaketray_large_spacing(h, &mut v),
                        LARGE_SPACING,
                    ),
                    (
                        "shaketray_mean_large_spacing",
                        shaketray_mean_large_spacing(h, &mut v),
                        METER,
                    ),
                    ("shaketray_msd", shaketray_msd(h, &mut v), METER),
                ] {
                    self.judge(name, h, live, s, allowed, false);
                }
            }
        }
    }

    unsafe fn observable(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let mut out = Out::<f64>::new(&mut self.b);
        let which = self.b.u8() % 4;
        let (name, s) = match which {
            0 => {
                let m = match self.b.u8() % 4 {
                    0 => 40,
                    1 => self.b.u32(),
                    _ => self.b.u8() as u32 % 70,
                };
                (
                    "shaketray_order_parameter",
                    shaketray_order_parameter(h, m, out.ptr()),
                )
            }
            1 => (
                "shaketray_large_spacing",
                shaketray_large_spacing(h, out.ptr()),
            ),
            2 => (
                "shaketray_mean_large_spacing",
                shaketray_mean_large_spacing(h, out.ptr()),
            ),
            _ => ("shaketray_msd", shaketray_msd(h, out.ptr())),
        };
        let allowed = [ORDER_PARAMETER, LARGE_SPACING, METER, METER][which as usize];
        self.judge(name, h, live, s, allowed, out.misaligned());
        if s != S::Ok {
            assert!(out.untouched(), "{name} wrote on failure");
        } else if !out.misaligned() {
            let v = out.get();
            if which == 0 {
                assert!((-1.0..=1.0).contains(&v), "Phi = {v}");
            } else {
                assert!(!v.is_nan(), "{name} = NaN");
            }
        }
    }

    unsafe fn copy(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let (n, d, w) = if live {
            let s = seen(h);
            (s.count, dimension_of(h) as usize, params_of(h).box_size)
        } else {
            (0, 2, 0.0)
        };
        let mut needed = Out::<usize>::new(&mut self.b);
        match self.b.u8() % 3 {
            0 | 1 => {
                let positions = self.b.bool();
                let mut buf = OutBuf::<f64>::new(&mut self.b, n * d);
                let (name, s) = if positions {
                    let s = shaketray_copy_positions(h, buf.ptr(), buf.len, needed.ptr());
                    ("shaketray_copy_positions", s)
                } else {
                    let s = shaketray_copy_velocities(h, buf.ptr(), buf.len, needed.ptr());
                    ("shaketray_copy_velocities", s)
                };
                let mis = buf.misaligned() || needed.misaligned();
                self.judge(name, h, live, s, COPY, mis);
                self.check_copy(name, s, &buf, &needed, n * d);
                if s == S::Ok && positions && !buf.ptr().is_null() && !buf.misaligned() {
                    for x in buf.get(n * d) {
                        assert!((0.0..w).contains(&x), "position {x} outside [0, {w})");
                    }
                }
            }
            _ => {
                let mut buf = OutBuf::<u8>::new(&mut self.b, n);
                let s = shaketray_copy_species(h, buf.ptr(), buf.len, needed.ptr());
                self.judge(
                    "shaketray_copy_species",
                    h,
                    live,
                    s,
                    COPY,
                    needed.misaligned(),
                );
                self.check_copy("shaketray_copy_species", s, &buf, &needed, n);
                if s == S::Ok && !buf.ptr().is_null() {
                    assert!(buf.get(n).iter().all(|&c| c <= 1), "a species code past 1");
                }
            }
        }
    }

    /// A buffer output: on success exactly the `n` elements are written (none for a size
    /// query), on failure none; `needed` tells `n` whenever it is written.
    fn check_copy<T: Copy>(
        &self,
        name: &str,
        s: S,
        buf: &OutBuf<T>,
        needed: &Out<usize>,
        n: usize,
    ) {
        if s == S::Ok {
            let written = if buf.ptr_kind == Kind::Null { 0 } else { n };
            assert!(buf.len >= written, "{name}: wrote past the length");
            assert!(buf.untouched_from(written), "{name}: wrote past the data");
        } else {
            assert!(buf.untouched_from(0), "{name} wrote the buffer on failure");
        }
        if !needed.untouched() && !needed.misaligned() {
            assert_eq!(needed.get(), n, "{name}: needed");
        }
        if s == S::Ok && needed.kind == Kind::Valid {
            assert!(!needed.untouched(), "{name}: needed not written");
        }
    }

    unsafe fn last_error(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = if self.b.u8() % 4 == 0 {
            null_mut()
        } else {
            self.slots[i].handle()
        };
        let full = if h.is_null() || live {
            Some(message_of(h))
        } else {
            None
        };
        let len_hint = full.as_ref().map_or(0, |m| m.len() + 1);
        let mut buf = OutBuf::<u8>::new(&mut self.b, len_hint);
        let mut needed = Out::<usize>::new(&mut self.b);
        let s = shaketray_last_error(h, buf.ptr() as *mut c_char, buf.len, needed.ptr());
        assert_allowed(
            "shaketray_last_error",
            s,
            LAST_ERROR,
            needed.misaligned(),
            Vec::new,
        );
        let Some(full) = full else {
            assert_eq!(s, S::BadHandle, "shaketray_last_error on a dead handle");
            return;
        };
        if needed.misaligned() {
            return;
        }
        if needed.kind == Kind::Valid {
            assert_eq!(needed.get(), full.len(), "needed");
        }
        if buf.ptr_kind == Kind::Null {
            assert_eq!(s, if buf.len == 0 { S::Ok } else { S::NullPointer });
            return;
        }
        let cut = full.len() >= buf.len;
        if buf.len == 0 {
            assert_eq!(
                s,
                if full.is_empty() {
                    S::Ok
                } else {
                    S::BufferTooSmall
                }
            );
            assert!(buf.untouched_from(0));
            return;
        }
        assert_eq!(
            s,
            if cut { S::BufferTooSmall } else { S::Ok },
            "cut message status"
        );
        let k = full.len().min(buf.len - 1);
        let got = buf.get(k + 1);
        assert_eq!(&got[..k], &full[..k], "the message's bytes");
        assert_eq!(got[k], 0, "no NUL after the message");
        assert!(buf.untouched_from(k + 1), "wrote past the NUL");
    }

    unsafe fn statuses(&mut self) {
        let code = match self.b.u8() % 3 {
            0 => self.b.u8() as i32 % 20 - 2,
            _ => self.b.u32() as i32,
        };
        let name = static_str(shaketray_status_name(code), "a status name");
        let text = static_str(shaketray_status_message(code), "a status message");
        if (0..=17).contains(&code) {
            assert!(name.starts_with("SHAKETRAY_STATUS_") && name != "SHAKETRAY_STATUS_UNKNOWN");
        } else {
            assert_eq!(name, "SHAKETRAY_STATUS_UNKNOWN");
            assert_eq!(text, "unknown status code");
        }
        static_str(shaketray_version(), "the version");
    }

    // -- snapshots ----------------------------------------------------------------------

    unsafe fn snapshot_write(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let needed_now = if live {
            let mut n = 0;
            assert_eq!(
                shaketray_snapshot_write(h, null_mut(), 0, &mut n),
                S::Ok,
                "size query"
            );
            n
        } else {
            0
        };
        let before = if live { Some(seen(h)) } else { None };
        let mut buf = OutBuf::<u8>::new(&mut self.b, needed_now);
        let mut size = Out::<usize>::new(&mut self.b);
        let s = shaketray_snapshot_write(h, buf.ptr(), buf.len, size.ptr());
        self.judge(
            "shaketray_snapshot_write",
            h,
            live,
            s,
            SNAPSHOT_WRITE,
            size.misaligned(),
        );
        let Some(before) = before else { return };
        self.check_copy("shaketray_snapshot_write", s, &buf, &size, needed_now);
        if s == S::NotReady {
            assert!(!before.ready);
        }
        if s != S::Ok || buf.ptr_kind == Kind::Null {
            return;
        }
        assert!(before.ready, "a snapshot of a system without a state");
        let bytes = buf.get(needed_now);
        let cap = capacity_of(h);
        // The round trip: a fresh system of the same tier continues from the same state.
        let d = dimension_of(h);
        let fresh_params = default_params(d);
        let mut fresh = null_mut();
        assert_eq!(shaketray_new(&fresh_params, cap, &mut fresh), S::Ok);
        assert_eq!(
            shaketray_snapshot_restore(fresh, bytes.as_ptr(), bytes.len()),
            S::Ok,
            "a snapshot the library wrote is refused: {:?}",
            String::from_utf8_lossy(&message_of(fresh))
        );
        assert_eq!(seen(fresh), before, "the restored state differs");
        assert_eq!(shaketray_free(fresh), S::Ok);
        self.snap = Some((bytes, before.hash, cap));
    }

    /// Snapshot bytes: the last one written (maybe damaged, resealed or not), one made up
    /// here (maybe crowded: hundreds of particles at one point), or raw bytes.
    unsafe fn snapshot_bytes(&mut self) -> (Vec<u8>, Option<u64>) {
        match self.b.u8() % 4 {
            0 | 1 if self.snap.is_some() => {
                let (mut bytes, hash, _) = self.snap.clone().unwrap();
                let edits = self.b.u8() % 4;
                if edits == 0 {
                    return (bytes, Some(hash));
                }
                for _ in 0..edits {
                    let at = self.b.u16() as usize % (bytes.len() + 1);
                    match self.b.u8() % 5 {
                        0 if at < bytes.len() => bytes[at] ^= 1 << (self.b.u8() % 8),
                        1 if at + 8 <= bytes.len() => {
                            let v = SPECIALS[self.b.u8() as usize % SPECIALS.len()];
                            bytes[at..at + 8].copy_from_slice(&v.to_bits().to_le_bytes());
                        }
                        2 if at + 8 <= bytes.len() => {
                            let v = self.b.u64();
                            bytes[at..at + 8].copy_from_slice(&v.to_le_bytes());
                        }
                        3 => bytes.truncate(at),
                        _ => bytes.extend(0..self.b.u8() % 16),
                    }
                }
                if self.b.bool() {
                    reseal(&mut bytes);
                }
                (bytes, None)
            }
            2 => (self.made_up_snapshot(), None),
            _ => {
                let n = self.b.u8() as usize;
                ((0..n).map(|_| self.b.u8()).collect(), None)
            }
        }
    }

    unsafe fn made_up_snapshot(&mut self) -> Vec<u8> {
        let b = &mut self.b;
        let dim: u32 = match b.u8() % 8 {
            0 => b.u32(),
            1..=3 => 1,
            _ => 2,
        };
        let d = if dim == 1 { 1 } else { 2 };
        let n = match b.u8() % 4 {
            0 => 250 + b.u16() as usize % 600,
            1 => b.u8() as usize,
            _ => b.u8() as usize % 40,
        };
        let mut w = words(&default_params(d as u32));
        if b.u8() % 4 == 0 {
            let k = b.u8() as usize % 14;
            w[k] = b.f64_near(w[k]);
        }
        let mut s = Vec::with_capacity(176 + n * (1 + 24 * d));
        s.extend_from_slice(b"SHAKETRY");
        s.extend_from_slice(&(if b.u8() % 16 == 0 { b.u32() } else { 1 }).to_le_bytes());
        s.extend_from_slice(&dim.to_le_bytes());
        s.extend_from_slice(&b.u64().to_le_bytes()); // the writer's capacity: informational
        let count = if b.u8() % 16 == 0 { b.u64() } else { n as u64 };
        s.extend_from_slice(&count.to_le_bytes());
        s.extend_from_slice(&b.u64().to_le_bytes()); // step
        for v in w {
            s.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        let skin = if b.bool() { 0.25 } else { b.f64_near(0.25) };
        let limit = if b.bool() { 0.9 } else { b.f64_near(0.9) };
        s.extend_from_slice(&skin.to_bits().to_le_bytes());
        s.extend_from_slice(&limit.to_bits().to_le_bytes());
        let mut mix = SplitMix64::new(b.u64());
        let codes = b.u8() % 8;
        for i in 0..n {
            s.push(match codes {
                0 => mix.next_u64() as u8,
                1..=3 => (i % 2) as u8,
                _ => (mix.next_u64() % 2) as u8,
            });
        }
        let pattern = b.u8() % 4;
        let centre = mix.next_u64();
        for i in 0..n * d {
            let q = match pattern {
                0 => centre,
                1 => centre.wrapping_add(mix.next_u64() >> 40),
                2 => (i as u64).wrapping_mul(u64::MAX / (n as u64 + 1)),
                _ => mix.next_u64(),
            };
            s.extend_from_slice(&q.to_le_bytes());
        }
        let motion = b.u8() % 4;
        for _ in 0..2 * n * d {
            let v = match motion {
                0 => 0.0,
                1 => (mix.next_unit() - 0.5) * 10.0,
                2 => SPECIALS[mix.next_u64() as usize % SPECIALS.len()],
                _ => f64::from_bits(mix.next_u64()),
            };
            s.extend_from_slice(&v.to_bits().to_le_bytes());
        }
        s.extend_from_slice(&[0; 8]);
        if b.u8() % 16 != 0 {
            reseal(&mut s);
        }
        s
    }

    unsafe fn snapshot_restore(&mut self) {
        let i = self.slot();
        let live = self.slots[i].live();
        let h = self.slots[i].handle();
        let (bytes, hash) = self.snapshot_bytes();
        let (ptr, len) = match self.b.u8() % 8 {
            0 => (null(), 0),
            1 => (null(), 1 + bytes.len()),
            2 if !bytes.is_empty() => (bytes.as_ptr(), self.b.u16() as usize % bytes.len()),
            _ => (bytes.as_ptr(), bytes.len()),
        };
        let before = if live {
            Some((seen(h), meter_samples(h)))
        } else {
            None
        };
        let s = shaketray_snapshot_restore(h, ptr, len);
        self.judge(
            "shaketray_snapshot_restore",
            h,
            live,
            s,
            SNAPSHOT_RESTORE,
            false,
        );
        let Some(before) = before else { return };
        let after = seen(h);
        match s {
            S::Ok => {
                assert!(after.ready, "restored and not ready");
                if let Some(hash) = hash {
                    if len == bytes.len() {
                        assert_eq!(
                            after.hash, hash,
                            "an intact snapshot restored another state"
                        );
                    }
                }
                let mut p = Out::<shaketray_params>::valid_sized();
                assert_eq!(shaketray_get_params(h, p.ptr()), S::Ok);
                assert_eq!(
                    shaketray_params_validate(&p.get()),
                    S::Ok,
                    "restored params invalid"
                );
            }
            S::NullPointer => assert!(ptr.is_null() && len > 0),
            // Crowded: seen only once loaded; documented to leave the system empty.
            S::SimulationFailed => assert!(
                !after.ready && after.count == 0,
                "a crowded snapshot left a state: {after:?}"
            ),
            // Refused: nothing changed, the meter included.
            _ => assert_eq!(
                (after, meter_samples(h)),
                before,
                "a refused snapshot changed the system"
            ),
        }
    }

    // -- the end ------------------------------------------------------------------------

    /// Every live handle still takes a state and steps; then everything is released (the
    /// leak checker of the sanitizer build sees what is not).
    unsafe fn teardown(&mut self) {
        for i in 0..SLOTS {
            if self.slots[i].live() {
                let h = self.slots[i].handle();
                let s = shaketray_set_explicit(h, 0, null(), null(), null(), 0);
                assert_eq!(
                    s,
                    S::Ok,
                    "an empty state refused: {:?}",
                    String::from_utf8_lossy(&message_of(h))
                );
                assert_eq!(shaketray_step(h, 2), S::Ok);
                assert_eq!(seen(h).step, 2);
            }
            self.release(i);
        }
    }
}
