//! Prints tests/golden/values.txt: the golden values the test suite checks.
//!
//!     cargo run --release -p shaketray-kernel --example golden > tests/golden/values.txt
//!
//! Run it only when a change is meant to alter results, and say why in the commit and
//! in CHANGELOG.md.

use shaketray_kernel::{Counts, Params, PlacementOptions, System};

type Paper2D = System<2, 8192, 8192, 49152>;
type Line = System<1, 256, 256, 1536>;

fn main() {
    let params = Params::paper_2d();
    let counts = params.counts_for_area_fractions(0.30, 0.25).unwrap();
    let mut sys: Box<Paper2D> = Box::default();
    let report = sys
        .init_random(&params, counts, 1, &PlacementOptions::default())
        .unwrap();
    println!(
        "# Golden values of shaketray. Regenerate (only for a change meant to alter results):"
    );
    println!(
        "#   cargo run --release -p shaketray-kernel --example golden > tests/golden/values.txt"
    );
    println!(
        "# 2D: the paper's default case (rho_L, rho_S) = (0.30, 0.25), W = 40, dt = 1e-4, seed 1"
    );
    println!(
        "# ({} L + {} S; placement: {} FIRE iterations, largest overlap {:.3e} cm).",
        counts.large, counts.small, report.iterations, report.max_overlap
    );
    println!("paper_2d.placed.hash = {:#018x}", sys.state_hash());
    sys.step(1_000).unwrap();
    println!("paper_2d.steps_1000.hash = {:#018x}", sys.state_hash());
    sys.step(9_000).unwrap();
    let phi = sys
        .order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
        .unwrap();
    println!("paper_2d.steps_10000.hash = {:#018x}", sys.state_hash());
    println!("paper_2d.steps_10000.phi_m40 = {phi:e}");
    println!(
        "paper_2d.steps_10000.phi_m40_bits = {:#018x}",
        phi.to_bits()
    );

    let params = Params::paper_1d();
    let counts = Counts {
        large: 8,
        small: 16,
    };
    let mut line: Box<Line> = Box::default();
    line.init_block(&params, counts).unwrap();
    println!("# 1D: the unmixed block, N_L = 8, N_S = 16, W = 20, dt = 1e-4.");
    line.step(10_000).unwrap();
    let spacing = line.large_spacing().unwrap();
    println!("line_1d.steps_10000.hash = {:#018x}", line.state_hash());
    println!("line_1d.steps_10000.large_spacing = {spacing:e}");
    println!(
        "line_1d.steps_10000.large_spacing_bits = {:#018x}",
        spacing.to_bits()
    );
}
