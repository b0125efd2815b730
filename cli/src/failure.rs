//! Why a command failed: one error type for every command, printed as a sentence, with
//! the exit code its kind gives (`main`).

/// Why a command failed. Each prints as a sentence; the exit code says which kind.
#[derive(Debug)]
pub enum Failure {
    /// Bad arguments (exit 2).
    Usage(String),
    /// The kernel refused the parameters or stopped the run (exit 1).
    Kernel(shaketray_kernel::Error),
    /// A file could not be read or written (exit 1).
    Io(String),
    /// A run stopped on a signal after saving its checkpoint (exit 128 + the signal: 130
    /// for SIGINT, 143 for SIGTERM).
    Stopped { signal: i32, message: String },
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Failure::Usage(m) | Failure::Io(m) | Failure::Stopped { message: m, .. } => {
                write!(f, "{m}")
            }
            Failure::Kernel(e) => write!(f, "{e}"),
        }
    }
}
