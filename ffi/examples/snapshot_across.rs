//! The Rust end of the cross-process, cross-language snapshot test
//! (`ffi/tests/snapshot_across.sh`): straight through the Rust kernel, no C ABI. The C,
//! C++ and Python ends (`ffi/tests/across/`) take the same arguments and print the same
//! line, so the script can restore any one's snapshot in any other:
//!
//!     snapshot_across run    2d|1d STEPS        uninterrupted run from the initial state
//!     snapshot_across write  2d|1d STEPS FILE   the same, then the snapshot into FILE
//!     snapshot_across resume FILE STEPS         restore FILE in a fresh system, step on
//!
//! Each prints `hash = 0x...` (the state hash at the end). The initial states: 2D, the
//! paper's default case (rho_L, rho_S) = (0.30, 0.25), W = 40, seed 1; 1D, the unmixed
//! block of 8 L and 16 S on W = 20.

use std::process::ExitCode;

use shaketray_kernel::{Counts, Error, Params, PlacementOptions, System};

// The capacities of the C ABI's small tiers (kernel/src/tiers.rs), so that the snapshot
// bytes (which record the writer's capacity) are the same from every language.
type Flat = System<2, 8192, 8192, 65_536>;
type Line = System<1, 4096, 4096, 32_768>;

/// A zeroed system on the heap, never on the stack.
fn boxed<T>() -> Box<T> {
    // SAFETY: an all-zero System is a valid empty system (documented on System), and T is
    // only ever a System here; the layout has a non-zero size.
    unsafe {
        let layout = std::alloc::Layout::new::<T>();
        let memory = std::alloc::alloc_zeroed(layout);
        if memory.is_null() {
            std::alloc::handle_alloc_error(layout);
        }
        Box::from_raw(memory as *mut T)
    }
}

fn initial_2d() -> Result<Box<Flat>, Error> {
    let params = Params::paper_2d();
    let counts = params.counts_for_area_fractions(0.30, 0.25)?;
    let mut sys = boxed::<Flat>();
    sys.init_random(&params, counts, 1, &PlacementOptions::default())?;
    Ok(sys)
}

fn initial_1d() -> Result<Box<Line>, Error> {
    let mut sys = boxed::<Line>();
    sys.init_block(
        &Params::paper_1d(),
        Counts {
            large: 8,
            small: 16,
        },
    )?;
    Ok(sys)
}

/// Step `sys`, optionally write its snapshot into `file`, and print its hash.
fn finish<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    steps: u64,
    file: Option<&str>,
) -> Result<(), String> {
    sys.step(steps).map_err(|e| format!("step: {e}"))?;
    if let Some(file) = file {
        let mut bytes = vec![0; sys.snapshot_size()];
        sys.write_snapshot(&mut bytes)
            .map_err(|e| format!("write_snapshot: {e}"))?;
        std::fs::write(file, &bytes).map_err(|e| format!("{file}: {e}"))?;
    }
    println!("hash = {:#018x}", sys.state_hash());
    Ok(())
}

fn restore_into<const D: usize, const N: usize, const G: usize, const P: usize>(
    mut sys: Box<System<D, N, G, P>>,
    bytes: &[u8],
    steps: u64,
) -> Result<(), String> {
    sys.restore_snapshot(bytes)
        .map_err(|e| format!("restore_snapshot: {e}"))?;
    finish(&mut sys, steps, None)
}

fn steps_of(arg: &str) -> Result<u64, String> {
    arg.parse()
        .map_err(|_| format!("STEPS = {arg:?} is not a number"))
}

fn run(args: &[String]) -> Result<(), String> {
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    match args[..] {
        [mode @ ("run" | "write"), dim, steps, ref rest @ ..]
            if (mode == "run" && rest.is_empty()) || (mode == "write" && rest.len() == 1) =>
        {
            let steps = steps_of(steps)?;
            let file = rest.first().copied();
            match dim {
                "2d" => finish(&mut *initial_2d().map_err(|e| e.to_string())?, steps, file),
                "1d" => finish(&mut *initial_1d().map_err(|e| e.to_string())?, steps, file),
                _ => Err(format!("dimension {dim:?}: give 2d or 1d")),
            }
        }
        ["resume", file, steps] => {
            let steps = steps_of(steps)?;
            let bytes = std::fs::read(file).map_err(|e| format!("{file}: {e}"))?;
            // The dimension is the u32 at offset 12 (kernel/src/snapshot.rs).
            let dim = bytes
                .get(12..16)
                .map(|d| u32::from_le_bytes(d.try_into().unwrap()));
            match dim {
                Some(2) => restore_into(boxed::<Flat>(), &bytes, steps),
                Some(1) => restore_into(boxed::<Line>(), &bytes, steps),
                _ => Err(format!("{file}: not a 1D or 2D snapshot")),
            }
        }
        _ => Err(
            "usage: snapshot_across run 2d|1d STEPS | write 2d|1d STEPS FILE | \
                  resume FILE STEPS"
                .into(),
        ),
    }
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("snapshot_across (Rust): {e}");
            ExitCode::FAILURE
        }
    }
}
