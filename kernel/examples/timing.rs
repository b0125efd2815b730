//! Side-by-side timing with LAMMPS (see benches/lammps/compare.sh).
//!
//!     timing export RHO_L RHO_S SEED W OUT.data   # kernel placement -> LAMMPS data file
//!     timing run STATE.data STEPS                 # load that state, time STEPS steps
//!     timing settle RHO_L RHO_S SEED W T OUT.snap # run to t = T, save a kernel snapshot
//!     timing data STATE.snap OUT.data             # a snapshot -> LAMMPS data file
//!     timing run-snapshot STATE.snap STEPS        # restore a snapshot, time STEPS steps
//!
//! Both engines read the same data file, so they start from the same doubles. `settle`
//! prints, per 10 s of simulated time, the cost per particle-step on this machine and the
//! number of subnormal velocity and force components (the CPU-independent measure of the
//! slow arithmetic that the velocity floor removes). The settled-state fixture of the
//! benches is made with it:
//!
//!     cargo run --release -p shaketray-kernel --example timing -- \
//!         settle 0.30 0.25 1 40 130 benches/fixtures/settled-0.30-0.25-t130.snap

use shaketray_kernel::{ExplicitState, Params, PlacementOptions, Species, System};
use std::io::Write;
use std::time::Instant;

/// Up to 131,072 particles (W = 240 at the paper's densities needs 95,328).
type Big = System<2, 131072, 131072, 786432>;

fn fail(msg: &str) -> ! {
    eprintln!("error: {msg}");
    std::process::exit(2);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("export") if args.len() == 6 => export(&args[1..]),
        Some("settle") if args.len() == 7 => settle(&args[1..]),
        Some("data") if args.len() == 3 => {
            let sys = restored(&args[1]);
            write_data(&sys, &args[2], &format!("restored from {}", args[1]));
        }
        Some("run-snapshot") if args.len() == 3 => {
            let mut sys = restored(&args[1]);
            time_steps(&mut sys, steps_arg(&args[2]));
        }
        Some("run") if args.len() == 3 => run(&args[1], steps_arg(&args[2])),
        _ => fail(
            "usage: timing export RHO_L RHO_S SEED W OUT.data | timing run STATE.data STEPS | \
             timing settle RHO_L RHO_S SEED W T OUT.snap | timing data STATE.snap OUT.data | \
             timing run-snapshot STATE.snap STEPS",
        ),
    }
}

fn steps_arg(s: &str) -> u64 {
    s.parse()
        .unwrap_or_else(|_| fail("STEPS must be an integer"))
}

/// The paper's system at (rho_L, rho_S) from `seed` on a W x W tray.
fn placed(a: &[String]) -> (Box<Big>, String) {
    let num = |s: &String| {
        s.parse::<f64>()
            .unwrap_or_else(|_| fail(&format!("not a number: {s}")))
    };
    let mut params = Params::paper_2d();
    params.box_size = num(&a[3]);
    let counts = params
        .counts_for_area_fractions(num(&a[0]), num(&a[1]))
        .unwrap_or_else(|e| fail(&e.to_string()));
    let seed: u64 = a[2]
        .parse()
        .unwrap_or_else(|_| fail("SEED must be an integer"));
    let mut sys = Big::new_boxed();
    let t0 = Instant::now();
    let report = sys
        .init_random(&params, counts, seed, &PlacementOptions::default())
        .unwrap_or_else(|e| fail(&e.to_string()));
    eprintln!(
        "placed {} L + {} S in W = {} ({} iterations, {:.1} s)",
        counts.large,
        counts.small,
        params.box_size,
        report.iterations,
        t0.elapsed().as_secs_f64()
    );
    let header = format!(
        "W={} N_L={} N_S={} seed={seed}",
        params.box_size, counts.large, counts.small
    );
    (sys, header)
}

fn export(a: &[String]) {
    let (sys, header) = placed(a);
    write_data(&sys, &a[4], &header);
}

/// Run the placed system to t = T in 10 s segments, reporting each, and save a snapshot.
fn settle(a: &[String]) {
    let (mut sys, _) = placed(a);
    let t_end: f64 = a[4].parse().unwrap_or_else(|_| fail("T must be a number"));
    let dt = sys.params().dt;
    let segment = libm::round(10.0 / dt) as u64;
    let total = libm::round(t_end / dt) as u64;
    println!("t_s,ns_per_particle_step,subnormal_components");
    while sys.step_count() < total {
        let steps = segment.min(total - sys.step_count());
        let t0 = Instant::now();
        sys.step(steps).unwrap_or_else(|e| fail(&e.to_string()));
        let ns = t0.elapsed().as_secs_f64() * 1e9 / (steps as f64 * sys.len() as f64);
        let subnormal = sys
            .velocities()
            .iter()
            .chain(sys.forces())
            .flatten()
            .filter(|c| c.is_subnormal())
            .count();
        println!("{},{ns:.2},{subnormal}", sys.time());
    }
    let mut buf = vec![0u8; sys.snapshot_size()];
    sys.write_snapshot(&mut buf)
        .unwrap_or_else(|e| fail(&e.to_string()));
    std::fs::write(&a[5], &buf).unwrap_or_else(|e| fail(&format!("{}: {e}", a[5])));
    eprintln!(
        "t = {} s, hash {:#018x}: {} ({} bytes)",
        sys.time(),
        sys.state_hash(),
        a[5],
        buf.len()
    );
}

fn restored(path: &str) -> Box<Big> {
    let buf = std::fs::read(path).unwrap_or_else(|e| fail(&format!("{path}: {e}")));
    let mut sys = Big::new_boxed();
    sys.restore_snapshot(&buf)
        .unwrap_or_else(|e| fail(&format!("{path}: {e}")));
    sys
}

/// The state as a LAMMPS data file (atom style sphere), positions and velocities.
fn write_data(sys: &Big, path: &str, header: &str) {
    let params = sys.params();
    let mut out = std::io::BufWriter::new(
        std::fs::File::create(path).unwrap_or_else(|e| fail(&e.to_string())),
    );
    let w = params.box_size;
    writeln!(out, "shaketray state: {header}\n").unwrap();
    writeln!(
        out,
        "{} atoms\n2 atom types\n\n0 {w} xlo xhi\n0 {w} ylo yhi\n-0.5 0.5 zlo zhi\n",
        sys.len()
    )
    .unwrap();
    writeln!(out, "Atoms # sphere\n").unwrap();
    for i in 0..sys.len() {
        let s = sys.species(i).unwrap();
        let [x, y] = sys.position(i).unwrap();
        writeln!(
            out,
            "{} {} {} 1 {x} {y} 0",
            i + 1,
            s.index() + 1,
            params.species[s.index()].diameter
        )
        .unwrap();
    }
    writeln!(out, "\nVelocities\n").unwrap();
    for i in 0..sys.len() {
        let [vx, vy] = sys.velocity(i).unwrap();
        // With an exponent: a tiny velocity in plain notation is hundreds of digits long,
        // which LAMMPS's read_data does not survive (it crashes on 5e-324 written out).
        writeln!(out, "{} {vx:e} {vy:e} 0 0 0 0", i + 1).unwrap();
    }
}

fn run(path: &str, steps: u64) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| fail(&format!("{path}: {e}")));
    let mut w = None;
    let (mut species, mut pos, mut vel) = (Vec::new(), Vec::new(), Vec::new());
    let mut section = "";
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.len() >= 4 && f[2] == "xlo" {
            w = f[1].parse::<f64>().ok();
        }
        match f.first() {
            Some(&"Atoms") => section = "atoms",
            Some(&"Velocities") => section = "velocities",
            _ if f.len() >= 6 && section == "atoms" => {
                species.push(if f[1] == "1" {
                    Species::Large
                } else {
                    Species::Small
                });
                pos.push([f[4].parse().unwrap(), f[5].parse().unwrap()]);
            }
            _ if f.len() >= 3 && section == "velocities" => {
                vel.push([f[1].parse().unwrap(), f[2].parse().unwrap()])
            }
            _ => {}
        }
    }
    let mut params = Params::paper_2d();
    params.box_size = w.unwrap_or_else(|| fail("no xlo xhi line"));
    let mut sys = Big::new_boxed();
    if let Ok(skin) = std::env::var("SHAKETRAY_SKIN") {
        sys.set_neighbour_skin(
            skin.parse()
                .unwrap_or_else(|_| fail("SHAKETRAY_SKIN must be a number")),
        )
        .unwrap_or_else(|e| fail(&e.to_string()));
    }
    sys.init_explicit(
        &params,
        &ExplicitState {
            species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
            positions: &pos,
            velocities: &vel,
            step: 0,
        },
    )
    .unwrap_or_else(|e| fail(&e.to_string()));
    time_steps(&mut sys, steps);
}

/// Time `steps` steps and print the one-line report compare.sh reads.
fn time_steps(sys: &mut Big, steps: u64) {
    let t0 = Instant::now();
    sys.step(steps).unwrap_or_else(|e| fail(&e.to_string()));
    let secs = t0.elapsed().as_secs_f64();
    let c = sys.counters();
    println!(
        "shaketray: {} particles, {steps} steps, {secs:.3} s, {:.2} ns/particle-step, {} neighbour builds ({} fallbacks), {:.2} listed pairs per particle, hash {:#018x}",
        sys.len(),
        secs * 1e9 / (steps as f64 * sys.len() as f64),
        c.neighbour_builds,
        c.neighbour_fallbacks,
        c.listed_pairs as f64 / sys.len() as f64,
        sys.state_hash()
    );
}
