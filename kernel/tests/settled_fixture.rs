//! The settled-state fixture of the benches (benches/fixtures/, made by the command in
//! kernel/examples/timing.rs): the default case at t = 130 s. It must restore, be the state
//! it claims to be, and show what the velocity floor guarantees: no subnormal component,
//! then or 1,000 steps on.

mod common;
use common::Paper2D;

#[test]
fn settled_fixture_is_the_default_case_at_130_s_without_subnormals() {
    let mut sys = Paper2D::new_boxed();
    sys.restore_snapshot(include_bytes!(
        "../../benches/fixtures/settled-0.30-0.25-t130.snap"
    ))
    .unwrap();
    assert_eq!(sys.step_count(), 1_300_000);
    let counts = sys.counts();
    assert_eq!((counts.large, counts.small), (611, 2037));
    let subnormal = |sys: &Paper2D| {
        sys.velocities()
            .iter()
            .chain(sys.forces())
            .flatten()
            .filter(|c| c.is_subnormal())
            .count()
    };
    assert_eq!(subnormal(&sys), 0);
    // Settled: parallel stripes (Phi well above 0), so most particles are free of
    // contacts along y, where the subnormals used to come from.
    let phi = sys
        .order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
        .unwrap();
    assert!(phi > 0.3, "Phi = {phi}");
    sys.step(1_000).unwrap();
    assert_eq!(subnormal(&sys), 0);
}
