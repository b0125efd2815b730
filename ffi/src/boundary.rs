//! The boundary every entry point passes: the panic guard (a panic becomes
//! `SHAKETRAY_STATUS_PANIC` and poisons the handle), the argument checks (NULL, alignment,
//! lengths) and the writes of outputs and caller-sized structs.
//!
//! # What a C caller promises
//! What the library cannot check, and the `SAFETY:` comments of the entry points name (the
//! header's conventions and each function's documentation say it to the caller):
//! - *handle*: `sys` is NULL or a handle that `shaketray_new` or `shaketray_init_in` made
//!   (one that `shaketray_free` released only if its memory is the caller's, still
//!   readable), and no other thread uses it during the call;
//! - *output*: an output pointer (`out`, `size`, `needed`, ...) that is not NULL is
//!   writable for one value of its type;
//! - *array*: an array passed with its length (`buf` and `len`, `species` and `n`, ...) that
//!   is not NULL holds that many elements, readable (an input, which nothing writes during
//!   the call) or writable (an output), in memory of the caller's, not the handle's;
//! - *struct*: a struct pointer that is not NULL has `size` (its first field) readable
//!   bytes, also writable for an output.
//!
//! The helpers here check the rest before any access: NULL, alignment, lengths against
//! what is needed, struct sizes, and the handle's magic and tier.

use super::*;

// ---------------------------------------------------------------------------------------
// Plumbing: the panic guard, argument checks, outputs.

/// Run a call that has no handle; a failure is recorded for this thread.
pub(crate) fn run_free(f: impl FnOnce() -> Result<(), Failure>) -> Status {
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
///
/// # Safety
/// As [`tiers::resolve`]: `sys` is NULL or points to readable memory of at least a
/// `Head`, and nothing else uses the handle during the call (the header's rule of one
/// thread per handle).
pub(crate) unsafe fn run_on(
    sys: *mut shaketray_system,
    f: impl FnOnce(&mut dyn Engine) -> Result<(), Failure>,
) -> Status {
    // SAFETY: this function's contract is `resolve`'s, and the handle is ours alone for
    // the call, so the `&mut` it gives aliases nothing.
    let engine = match unsafe { tiers::resolve(sys as *mut Head) } {
        Ok(e) => e,
        Err(failure) => {
            record_thread(&failure);
            return failure.status;
        }
    };
    if engine.head().poisoned {
        let failure = fail!(
            Panic,
            "an earlier call on this handle panicked; it only accepts shaketray_last_error \
             and shaketray_free"
        );
        engine.head_mut().error = failure.message;
        return failure.status;
    }
    let outcome = catch_unwind(AssertUnwindSafe(|| f(&mut *engine)));
    let failure = match outcome {
        Ok(Ok(())) => return Status::Ok,
        Ok(Err(failure)) => failure,
        Err(payload) => {
            engine.head_mut().poisoned = true;
            panic_failure(&*payload)
        }
    };
    engine.head_mut().error = failure.message;
    failure.status
}

/// Run a read on the handle `sys`, which `const` promises not to change: it changes no
/// state (it may still record a failure message on the handle, add the time it took to
/// the handle's profile, and lend the handle's scratch storage to Phi).
///
/// # Safety
/// As [`run_on`].
pub(crate) unsafe fn run_read(
    sys: *const shaketray_system,
    f: impl FnOnce(&mut dyn Engine) -> Result<(), Failure>,
) -> Status {
    // SAFETY: the contract is `run_on`'s. Writing through the cast pointer is allowed: a
    // handle is memory the library got mutable (`alloc_zeroed`, or the `void *memory` of
    // `shaketray_init_in`), and C's `const` makes no Rust shared reference to it.
    unsafe { run_on(sys as *mut shaketray_system, f) }
}

/// Run a read on `sys` whose one value goes to `*out`. `out` is checked first, after the
/// handle and before any work, so a NULL or misaligned `out` is the status whatever the
/// read would have said.
///
/// # Safety
/// As [`run_on`] for `sys`, and as [`put`] for `out`.
pub(crate) unsafe fn read_into<T>(
    sys: *const shaketray_system,
    out: *mut T,
    f: impl FnOnce(&mut dyn Engine) -> Result<T, Failure>,
) -> Status {
    // SAFETY: the contracts are `run_read`'s and `put`'s, which the caller keeps.
    unsafe {
        run_read(sys, |e| {
            check_out(out, "out")?;
            let value = f(e)?;
            put(out, "out", value)
        })
    }
}

pub(crate) fn misaligned<T>(p: *const T) -> bool {
    (p as usize) % core::mem::align_of::<T>() != 0
}

/// Check an output pointer before any work is done.
pub(crate) fn check_out<T>(p: *mut T, name: &str) -> Result<(), Failure> {
    if p.is_null() {
        Err(fail!(NullPointer, "{name} is NULL"))
    } else if misaligned(p) {
        Err(fail!(InvalidArgument, "{name} = {p:p} is misaligned"))
    } else {
        Ok(())
    }
}

/// Store `value` through an output pointer.
///
/// # Safety
/// `p` is NULL or valid for a write of a `T` (NULL and misaligned pointers are refused).
pub(crate) unsafe fn put<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    check_out(p, name)?;
    // SAFETY: `check_out` found `p` non-NULL and aligned, and the caller promises that
    // such a `p` is valid for a write of a `T`.
    unsafe { p.write(value) };
    Ok(())
}

/// Store `value` through an optional output pointer (NULL: not wanted).
///
/// # Safety
/// As [`put`].
pub(crate) unsafe fn put_opt<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    if p.is_null() {
        Ok(())
    } else {
        // SAFETY: the contract is `put`'s.
        unsafe { put(p, name, value) }
    }
}

/// An input array of `len` elements (may be NULL when `len` is 0).
///
/// # Safety
/// When `len` > 0, `p` is NULL or points to `len` initialised `T`s, valid for reads and
/// not written while the slice lives (the caller picks `'a`: no longer than the C call
/// that passed `p`).
pub(crate) unsafe fn input_slice<'a, T>(
    p: *const T,
    len: usize,
    name: &str,
) -> Result<&'a [T], Failure> {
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
    // SAFETY: `p` is non-NULL and aligned (checked above) and, by the caller's promise, an
    // array of `len` initialised `T`s that nothing writes during `'a`; being one array, it
    // spans at most isize::MAX bytes.
    Ok(unsafe { core::slice::from_raw_parts(p, len) })
}

/// An output array of `len` elements that must hold `needed`. `Ok(None)` is a size query
/// (`buf` NULL and `len` 0).
pub(crate) fn out_buffer<T>(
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
pub(crate) unsafe trait Sized_: Copy {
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

// SAFETY: #[repr(C)], `size: u32` first; after it only u32, u64 and f64 fields (also in
// the nested species and restitution arrays), for which any bits are a value.
unsafe impl Sized_ for shaketray_params {
    const NAME: &'static str = "shaketray_params";
}
// SAFETY: #[repr(C)], `size: u32` first; after it only u64 and f64 fields.
unsafe impl Sized_ for shaketray_counters {
    const NAME: &'static str = "shaketray_counters";
}
// SAFETY: #[repr(C)], `size: u32` first; after it u32, u64 and f64 fields and the bool
// `ready`, which the library only writes (`write_struct`), never reads from a caller.
unsafe impl Sized_ for shaketray_info {
    const NAME: &'static str = "shaketray_info";
}
// SAFETY: #[repr(C)], `size: u32` first; after it only u64 and f64 fields.
unsafe impl Sized_ for shaketray_profile {
    const NAME: &'static str = "shaketray_profile";
}

/// The smallest `size` of any struct: the size field and the 4 bytes after it.
pub(crate) const MIN_STRUCT_SIZE: usize = 8;

/// The checked `size` of the caller's struct at `p` (not NULL, aligned): a multiple of 8
/// from 8 to `sizeof(T)`; the bytes the library reads or writes.
///
/// # Safety
/// `p` is not NULL, is aligned for `T` and points to at least 4 readable bytes.
pub(crate) unsafe fn struct_size<T: Sized_>(p: *const T, name: &str) -> Result<usize, Failure> {
    // SAFETY: `p` is non-NULL and has 4 readable bytes (the caller's promise), aligned for
    // a u32 since it is for `T`, which starts with one (`Sized_`); any bits are a u32.
    let size = unsafe { (p as *const u32).read() } as usize;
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
/// `defaults` is called only once `p->size` has been checked (at least 8), so it may read
/// the first 8 bytes at `p`.
///
/// # Safety
/// `p` is NULL or points to at least `p->size` readable bytes (what the caller promises).
pub(crate) unsafe fn read_struct<T: Sized_>(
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
    // SAFETY: `p` is non-NULL and aligned (checked above), and its size field, the first
    // 4 bytes of the `p->size` the caller promises, is readable.
    let size = unsafe { struct_size(p, name)? };
    let mut value = defaults(p);
    let at = &mut value as *mut T as *mut u8;
    // The caller's bytes after its size field, over the defaults (Sized_: any bytes are
    // valid values of these fields).
    // SAFETY: `struct_size` checked 8 <= size <= size_of::<T>(), so bytes 4..size lie in
    // the caller's `size` readable bytes and in the local `value`, which is a distinct
    // object; `at` is `value`'s address, aligned for the u32 it starts with (`Sized_`).
    unsafe {
        core::ptr::copy_nonoverlapping((p as *const u8).add(4), at.add(4), size - 4);
        (at as *mut u32).write(core::mem::size_of::<T>() as u32);
    }
    Ok(value)
}

/// Check the caller's output struct at `p` before any work: not NULL, aligned, a known
/// `size`.
///
/// # Safety
/// `p` is NULL or points to at least 4 readable bytes.
pub(crate) unsafe fn check_struct_out<T: Sized_>(p: *mut T, name: &str) -> Result<usize, Failure> {
    check_out(p, name)?;
    // SAFETY: `check_out` found `p` non-NULL and aligned; the caller promises 4 readable
    // bytes at such a `p`.
    unsafe { struct_size(p as *const T, name) }
}

/// Write `value` into the caller's struct at `p`: its first `size` bytes, the size field
/// left as the caller set it.
///
/// # Safety
/// `p` is NULL or points to at least `p->size` readable and writable bytes.
pub(crate) unsafe fn write_struct<T: Sized_>(
    p: *mut T,
    name: &str,
    value: T,
) -> Result<(), Failure> {
    // SAFETY: the caller promises that `p`, if not NULL, has `p->size` readable and
    // writable bytes; `check_struct_out` refuses NULL and misaligned pointers and checks
    // 8 <= size <= size_of::<T>(), so bytes 4..size lie both in the caller's struct and
    // in the local `value`, a distinct object.
    unsafe {
        let size = check_struct_out(p, name)?;
        let from = &value as *const T as *const u8;
        core::ptr::copy_nonoverlapping(from.add(4), (p as *mut u8).add(4), size - 4);
    }
    Ok(())
}
