//! Status codes from kernel errors, fixed-size error messages, the per-thread message of
//! calls without a handle, and the panic guard's message. Nothing here allocates (except a
//! caught panic's payload, which the panic itself allocated).

use core::fmt::{self, Write};
use std::any::Any;
use std::cell::RefCell;

use shaketray_kernel::{Error, Field, SnapshotError};

use crate::shaketray_status as Status;

/// Longest message kept, in bytes (the kernel's longest sentence is about 250).
pub(crate) const MESSAGE_CAPACITY: usize = 512;

/// A UTF-8 message in fixed storage; longer text is cut at a character boundary.
#[derive(Clone, Copy)]
pub(crate) struct Message {
    len: usize,
    bytes: [u8; MESSAGE_CAPACITY],
}

impl Message {
    pub(crate) const fn new() -> Self {
        Message {
            len: 0,
            bytes: [0; MESSAGE_CAPACITY],
        }
    }

    pub(crate) fn from_args(args: fmt::Arguments<'_>) -> Self {
        let mut m = Message::new();
        // `write_str` below never fails.
        let _ = m.write_fmt(args);
        m
    }

    /// The text, without a terminating NUL (it contains none).
    pub(crate) fn as_bytes(&self) -> &[u8] {
        &self.bytes[..self.len]
    }
}

impl Write for Message {
    fn write_str(&mut self, s: &str) -> fmt::Result {
        let room = MESSAGE_CAPACITY - self.len;
        let mut take = s.len().min(room);
        while !s.is_char_boundary(take) {
            take -= 1;
        }
        for &b in &s.as_bytes()[..take] {
            // A C string cannot hold a NUL.
            self.bytes[self.len] = if b == 0 { b'?' } else { b };
            self.len += 1;
        }
        Ok(())
    }
}

/// A failed call: its status and the detailed message recorded for `shaketray_last_error`.
pub(crate) struct Failure {
    pub(crate) status: Status,
    pub(crate) message: Message,
}

impl Failure {
    pub(crate) fn new(status: Status, args: fmt::Arguments<'_>) -> Self {
        Failure {
            status,
            message: Message::from_args(args),
        }
    }
}

/// `fail!(Status, "format", args...)`: a [`Failure`] with a formatted message.
macro_rules! fail {
    ($status:ident, $($arg:tt)+) => {
        $crate::message::Failure::new($crate::shaketray_status::$status, format_args!($($arg)+))
    };
}
pub(crate) use fail;

impl From<Error> for Failure {
    fn from(e: Error) -> Self {
        Failure {
            status: status_of(&e),
            message: Message::from_args(format_args!("{e}")),
        }
    }
}

/// The status a kernel error is reported as through the ABI.
pub(crate) fn status_of(e: &Error) -> Status {
    match *e {
        Error::NotFinite { field, .. }
        | Error::NotPositive { field, .. }
        | Error::Negative { field, .. } => field_status(field),
        Error::OutOfRange { field, .. } => field_status(field),
        Error::RestitutionOutOfRange { .. }
        | Error::RestitutionAsymmetric { .. }
        | Error::BoxTooSmall { .. }
        | Error::TimeStepTooCoarse { .. }
        | Error::SkinTooLarge { .. }
        | Error::Window { .. } => Status::InvalidParams,
        Error::CapacityExceeded { .. } | Error::GridCapacityExceeded { .. } => {
            Status::CapacityExceeded
        }
        Error::AreaFraction { .. }
        | Error::AreaFractionSum { .. }
        | Error::StepCountOverflow { .. }
        | Error::LengthMismatch { .. }
        | Error::SpeciesCode { .. }
        | Error::StateNotFinite { .. } => Status::InvalidArgument,
        Error::PlacementFailed { .. } | Error::BlockDoesNotFit { .. } | Error::TooDense { .. } => {
            Status::PlacementFailed
        }
        Error::NonFinite { .. }
        | Error::DeepOverlap { .. }
        | Error::RunawayStep { .. }
        | Error::Crowded { .. } => Status::SimulationFailed,
        Error::NotReady => Status::NotReady,
        Error::WrongDimension { .. } => Status::WrongDimension,
        Error::TooFewParticles { .. } | Error::LineOrder { .. } => Status::NoValue,
        Error::BufferTooSmall { .. } => Status::BufferTooSmall,
        Error::Snapshot(s) => match s {
            SnapshotError::Truncated => Status::SnapshotTruncated,
            SnapshotError::BadMagic | SnapshotError::Checksum | SnapshotError::Invalid => {
                Status::SnapshotCorrupt
            }
            SnapshotError::Version { .. }
            | SnapshotError::Dimension { .. }
            | SnapshotError::Capacity { .. }
            | SnapshotError::Population { .. }
            | SnapshotError::Samples { .. } => Status::SnapshotIncompatible,
        },
        // `Error` is non-exhaustive: a kind the kernel adds before this match names it is
        // still refused, with the kernel's own message.
        _ => Status::InvalidArgument,
    }
}

/// Fields of `shaketray_params` are parameters; the others are call arguments.
fn field_status(field: Field) -> Status {
    match field {
        Field::AreaFractionLarge
        | Field::AreaFractionSmall
        | Field::Position
        | Field::Velocity
        | Field::Cells => Status::InvalidArgument,
        _ => Status::InvalidParams,
    }
}

/// The failure reported for a panic caught at the boundary.
pub(crate) fn panic_failure(payload: &(dyn Any + Send)) -> Failure {
    let what = payload
        .downcast_ref::<&str>()
        .copied()
        .or_else(|| payload.downcast_ref::<String>().map(String::as_str))
        .unwrap_or("(no message)");
    fail!(
        Panic,
        "internal error: a panic inside shaketray was caught at the C boundary ({what}); \
         please report it"
    )
}

thread_local! {
    /// The message of the last failed call on this thread that had no live handle to
    /// record it on (creation functions, parameter checks, NULL or bad handles).
    static THREAD_MESSAGE: RefCell<Message> = const { RefCell::new(Message::new()) };
}

pub(crate) fn record_thread(failure: &Failure) {
    let _ = THREAD_MESSAGE.try_with(|m| {
        if let Ok(mut m) = m.try_borrow_mut() {
            *m = failure.message;
        }
    });
}

pub(crate) fn thread_message() -> Message {
    THREAD_MESSAGE
        .try_with(|m| m.try_borrow().map(|m| *m).unwrap_or(Message::new()))
        .unwrap_or(Message::new())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn long_messages_are_cut_at_a_character_boundary() {
        let text = "é".repeat(MESSAGE_CAPACITY);
        let m = Message::from_args(format_args!("{text}"));
        assert!(m.as_bytes().len() <= MESSAGE_CAPACITY);
        assert!(core::str::from_utf8(m.as_bytes()).is_ok());
    }

    #[test]
    fn nul_bytes_are_replaced() {
        let m = Message::from_args(format_args!("a\0b"));
        assert_eq!(m.as_bytes(), b"a?b");
    }

    #[test]
    fn panic_payloads_become_messages() {
        let p = std::panic::catch_unwind(|| panic!("boom {}", 7)).unwrap_err();
        let f = panic_failure(&*p);
        assert_eq!(f.status, Status::Panic);
        let text = core::str::from_utf8(f.message.as_bytes()).unwrap();
        assert!(text.contains("boom 7"), "{text}");
    }
}
