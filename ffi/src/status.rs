//! The library's version, the status names and messages, and `shaketray_last_error`.

use super::*;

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
    // SAFETY: the *handle* promise for `sys` (not NULL here), which is `resolve`'s contract
    // (only the message is read, a copy); the *output* promise for `needed`, written after
    // the NULL and alignment checks; and the *array* promise for `buf` (`len` writable
    // chars): it is not NULL and `len` > 0 where it is written, and n + 1 <= len chars are.
    // The message is a copy in this frame, so the copy does not overlap `buf`.
    let outcome = catch_unwind(AssertUnwindSafe(|| unsafe {
        let message = if sys.is_null() {
            thread_message()
        } else {
            match tiers::resolve(sys as *mut Head) {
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
