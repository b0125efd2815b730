//! A system in a static buffer, stepped without std or an allocator.
//!
//! Exposes one C function for firmware to call: `shaketray_demo(steps)` places a small
//! mixture (8 L + 24 S on a 6 cm tray), advances it and returns its state hash, or 0 if the
//! kernel refused.
#![no_std]

use core::ptr::addr_of_mut;
use shaketray_kernel::{Counts, Params, PlacementOptions, System};

/// 32 particles of capacity: about 4.7 KB of RAM.
type Demo = System<2, 32, 32, 192>;

/// The system lives in .bss, not on the stack.
static mut DEMO: Demo = System::new();

/// Place, step `steps` times, return the state hash (0 on any error).
#[no_mangle]
pub extern "C" fn shaketray_demo(steps: u32) -> u64 {
    // SAFETY: firmware calls this from one thread of execution, never re-entrantly, so
    // this is the only live reference to DEMO.
    let sys = unsafe { &mut *addr_of_mut!(DEMO) };
    let mut params = Params::paper_2d();
    params.box_size = 6.0;
    let placed = sys.init_random(&params, Counts { large: 8, small: 24 }, 1, &PlacementOptions::default());
    match placed.and_then(|_| sys.step(steps as u64)) {
        Ok(()) => sys.state_hash(),
        Err(_) => 0,
    }
}

#[cfg(not(test))]
#[panic_handler]
fn panic(_: &core::panic::PanicInfo) -> ! {
    loop {}
}
