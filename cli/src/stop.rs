//! Stopping a `run` cleanly on SIGINT (Ctrl-C) or SIGTERM, the signal a batch scheduler
//! sends before a job's time limit. The first signal asks the run loop to save a
//! checkpoint at its next sample or snapshot (milliseconds away) and stop, so that
//! `--resume` continues from there; a second signal ends the process at once, as the
//! signal would have without a handler.
//!
//! `run` and `sweep` install the handlers (a sweep saves a checkpoint of every point in
//! flight and starts no new one); `paper` keeps the default.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, OnceLock};

use crate::failure::Failure;

/// The signal asked for (0: none), once installed.
static REQUESTED: OnceLock<Arc<AtomicUsize>> = OnceLock::new();

/// The signals handled.
#[cfg(unix)]
const SIGNALS: [i32; 2] = [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM];

/// Install the handlers (once per process; later calls do nothing).
pub fn install() -> Result<(), Failure> {
    if REQUESTED.get().is_some() {
        return Ok(());
    }
    let requested = Arc::new(AtomicUsize::new(0));
    #[cfg(unix)]
    {
        let armed = Arc::new(std::sync::atomic::AtomicBool::new(false));
        let fail = |e: std::io::Error| Failure::Io(format!("cannot handle signals: {e}"));
        for sig in SIGNALS {
            // The order matters: the exit is registered first, so that it sees `armed` as
            // the previous signal left it.
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, armed.clone())
                .map_err(fail)?;
            signal_hook::flag::register(sig, armed.clone()).map_err(fail)?;
            signal_hook::flag::register_usize(sig, requested.clone(), sig as usize)
                .map_err(fail)?;
        }
    }
    let _ = REQUESTED.set(requested);
    Ok(())
}

/// The signal that asked the run to stop, if one has.
pub fn requested() -> Option<i32> {
    match REQUESTED.get()?.load(Ordering::Relaxed) {
        0 => None,
        sig => Some(sig as i32),
    }
}

/// The signal's name as the shell spells it ("SIGTERM").
pub fn name(sig: i32) -> String {
    signal_hook::low_level::signal_name(sig).map_or_else(|| format!("signal {sig}"), str::to_owned)
}
