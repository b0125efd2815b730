//! The main job until the command-line front end exists: the paper's default case,
//! (rho_L, rho_S) = (0.30, 0.25) at W = 40 from seed 1, run to t = 200 s, printing Phi
//! (M = 40) every 5 s of simulated time as CSV on stdout and progress on stderr.
//!
//!     cargo run --release -p shaketray-kernel --example paper_default

use shaketray_kernel::{Params, PlacementOptions, System};
use std::time::Instant;

type Paper2D = System<2, 8192, 8192, 49152>;

fn main() {
    let params = Params::paper_2d();
    let counts = params
        .counts_for_area_fractions(0.30, 0.25)
        .expect("paper grid point");
    let mut sys: Box<Paper2D> = Box::default();
    let report = match sys.init_random(&params, counts, 1, &PlacementOptions::default()) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    eprintln!(
        "{} L + {} S particles placed ({} FIRE iterations, largest overlap {:.2e} cm)",
        counts.large, counts.small, report.iterations, report.max_overlap
    );
    let steps_per_report = (5.0 / params.dt).round() as u64;
    let total_reports = 40;
    let start = Instant::now();
    println!("t_s,phi");
    println!(
        "{:.1},{:.6}",
        sys.time(),
        sys.order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
            .unwrap()
    );
    for k in 1..=total_reports {
        if let Err(e) = sys.step(steps_per_report) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        println!(
            "{:.1},{:.6}",
            sys.time(),
            sys.order_parameter(40, &mut [0; shaketray_kernel::order_parameter_scratch(40)])
                .unwrap()
        );
        let elapsed = start.elapsed().as_secs_f64();
        let left = elapsed / k as f64 * (total_reports - k) as f64;
        eprintln!(
            "t = {:5.1} s  ({k}/{total_reports}, {elapsed:.0} s elapsed, ~{left:.0} s left), deepest overlap so far {:.4} cm",
            sys.time(),
            sys.counters().deepest_overlap_seen
        );
    }
    let c = sys.counters();
    eprintln!(
        "done: {} steps in {:.1} s ({:.1} ns per particle-step), {} neighbour builds, deepest overlap {:.4} cm, state hash {:#018x}",
        sys.step_count(),
        start.elapsed().as_secs_f64(),
        start.elapsed().as_secs_f64() * 1e9 / (sys.step_count() as f64 * sys.len() as f64),
        c.neighbour_builds,
        c.deepest_overlap_seen,
        sys.state_hash()
    );
}
