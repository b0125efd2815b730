//! The default case straight through the Rust kernel (no C ABI), printed as the C, C++ and
//! Python callers print it, so tests/run-all.sh can compare the four hashes:
//!
//!     cargo run --release -p shaketray-ffi --example paper_default_rust [STEPS]

use shaketray_kernel::{Params, PlacementOptions, System};

type Tray = System<2, 8192, 8192, 65536>;

fn main() -> Result<(), shaketray_kernel::Error> {
    let steps: u64 = std::env::args()
        .nth(1)
        .map_or(1000, |s| s.parse().expect("STEPS must be a number"));
    let params = Params::paper_2d();
    let counts = params.counts_for_area_fractions(0.30, 0.25)?;
    // SAFETY: an all-zero System is a valid empty system (documented on System).
    let mut sys: Box<Tray> = unsafe {
        let memory = std::alloc::alloc_zeroed(std::alloc::Layout::new::<Tray>());
        assert!(!memory.is_null(), "out of memory");
        Box::from_raw(memory as *mut Tray)
    };
    sys.init_random(&params, counts, 1, &PlacementOptions::default())?;
    sys.step(steps)?;
    println!(
        "shaketray {} (Rust): {} particles, {steps} steps, t = {} s",
        env!("CARGO_PKG_VERSION"),
        sys.len(),
        sys.time()
    );
    println!(
        "phi_m40 = {:?}",
        sys.order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])?
    );
    println!("hash = {:#018x}", sys.state_hash());
    Ok(())
}
