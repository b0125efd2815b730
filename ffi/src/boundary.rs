//! The boundary every entry point passes: the panic guard (a panic becomes
//! `SHAKETRAY_STATUS_PANIC` and poisons the handle), the argument checks (NULL, alignment,
//! lengths) and the writes of outputs and caller-sized structs.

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
pub(crate) unsafe fn run_on(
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
pub(crate) unsafe fn run_read(
    sys: *const shaketray_system,
    f: impl FnOnce(&mut dyn Engine) -> Result<(), Failure>,
) -> Status {
    run_on(sys as *mut shaketray_system, f)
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
pub(crate) unsafe fn put<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    check_out(p, name)?;
    p.write(value);
    Ok(())
}

/// Store `value` through an optional output pointer (NULL: not wanted).
pub(crate) unsafe fn put_opt<T>(p: *mut T, name: &str, value: T) -> Result<(), Failure> {
    if p.is_null() {
        Ok(())
    } else {
        put(p, name, value)
    }
}

/// An input array of `len` elements (may be NULL when `len` is 0).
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
    Ok(core::slice::from_raw_parts(p, len))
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
pub(crate) const MIN_STRUCT_SIZE: usize = 8;

/// The checked `size` of the caller's struct at `p` (not NULL, aligned): a multiple of 8
/// from 8 to `sizeof(T)`; the bytes the library reads or writes.
///
/// # Safety
/// `p` points to at least 4 readable bytes.
pub(crate) unsafe fn struct_size<T: Sized_>(p: *const T, name: &str) -> Result<usize, Failure> {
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
pub(crate) unsafe fn check_struct_out<T: Sized_>(p: *mut T, name: &str) -> Result<usize, Failure> {
    check_out(p, name)?;
    struct_size(p as *const T, name)
}

/// Write `value` into the caller's struct at `p`: its first `size` bytes, the size field
/// left as the caller set it.
///
/// # Safety
/// `p` is NULL or points to at least `p->size` writable bytes.
pub(crate) unsafe fn write_struct<T: Sized_>(
    p: *mut T,
    name: &str,
    value: T,
) -> Result<(), Failure> {
    let size = check_struct_out(p, name)?;
    let from = &value as *const T as *const u8;
    core::ptr::copy_nonoverlapping(from.add(4), (p as *mut u8).add(4), size - 4);
    Ok(())
}
