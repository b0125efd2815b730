//! Golden values (tests/golden/values.txt). The test command runs this file in the debug
//! and the release profile; both must reproduce the committed bits.

mod common;
use common::{golden, paper_default, Line};
use shaketray_kernel::{Counts, Params};

fn hex(key: &str) -> u64 {
    let v = golden(key);
    u64::from_str_radix(v.trim_start_matches("0x"), 16).unwrap()
}

#[test]
fn paper_default_case_after_10000_steps() {
    let mut sys = paper_default(1);
    assert_eq!(
        sys.state_hash(),
        hex("paper_2d.placed.hash"),
        "placement changed"
    );
    sys.step(1_000).unwrap();
    assert_eq!(
        sys.state_hash(),
        hex("paper_2d.steps_1000.hash"),
        "hash after 1000 steps"
    );
    sys.step(9_000).unwrap();
    assert_eq!(
        sys.state_hash(),
        hex("paper_2d.steps_10000.hash"),
        "hash after 10000 steps"
    );
    let phi = sys
        .order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
        .unwrap();
    assert_eq!(
        phi.to_bits(),
        hex("paper_2d.steps_10000.phi_m40_bits"),
        "Phi = {phi:e}"
    );
}

#[test]
fn line_block_after_10000_steps() {
    let mut line = Line::new_boxed();
    line.init_block(
        &Params::paper_1d(),
        Counts {
            large: 8,
            small: 16,
        },
    )
    .unwrap();
    line.step(10_000).unwrap();
    assert_eq!(line.state_hash(), hex("line_1d.steps_10000.hash"));
    let spacing = line.large_spacing().unwrap();
    assert_eq!(
        spacing.to_bits(),
        hex("line_1d.steps_10000.large_spacing_bits"),
        "{spacing:e}"
    );
}
