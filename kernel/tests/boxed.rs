//! `System::new_boxed` (feature `alloc`) makes the empty system in zeroed heap memory, at
//! any capacity, without passing through the stack. (That every field of `System::new()`
//! is zero bytes, which makes this right, is checked beside `System`, in `system.rs`.)

use shaketray_kernel::{Error, System};

fn check<const D: usize, const N: usize, const G: usize, const P: usize>() {
    let mut boxed = System::<D, N, G, P>::new_boxed();
    assert_eq!((boxed.len(), boxed.step_count()), (0, 0));
    assert!(matches!(boxed.step(1), Err(Error::NotReady)));
    assert_eq!(boxed.state_hash(), System::<D, N, G, P>::new().state_hash());
}

#[test]
fn new_boxed_makes_the_empty_system() {
    check::<2, 64, 64, 384>();
    check::<1, 64, 64, 384>();
    check::<2, 1, 1, 1>();
    // The size of the largest tier (32 MB), which `System::new()` would build on the stack.
    let sys = System::<2, 262144, 262144, 1572864>::new_boxed();
    assert_eq!((sys.len(), sys.step_count()), (0, 0));
}
