//! Cost of one step (criterion). `cargo bench -p shaketray-kernel --bench step`; the figure to read is the
//! time per step divided by the particle count (criterion's throughput line, "elements" =
//! particle-steps). Each iteration is a call of `STEPS` steps, as a running program makes
//! them: a call's first opening kick and last closing kick are passes of their own, which
//! the steps in between share (so `step(1)` calls cost about a tenth more per step).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use shaketray_kernel::{Counts, Params, PlacementOptions, System, Torus};

type Paper2D = System<2, 8192, 8192, 49152>;
/// Room for the size scan: W = 250 at (0.30, 0.25) is over 100,000 particles.
type Large2D = System<2, 131072, 131072, 786432>;
type Line = System<1, 256, 256, 1536>;

/// Steps per measured call.
const STEPS: u64 = 10;

/// The paper's 2D system at (rho_L, rho_S), seed 1, after 2,000 steps of warm-up so that
/// the contacts are those of a running system, not of the relaxed start.
fn warmed(rho_l: f64, rho_s: f64) -> Box<Paper2D> {
    let mut sys = Paper2D::new_boxed();
    warm_up(&mut sys, 40.0, rho_l, rho_s);
    sys
}

fn warm_up<const N: usize, const G: usize, const P: usize>(
    sys: &mut System<2, N, G, P>,
    box_size: f64,
    rho_l: f64,
    rho_s: f64,
) {
    let mut params = Params::paper_2d();
    params.box_size = box_size;
    let counts = params.counts_for_area_fractions(rho_l, rho_s).unwrap();
    sys.init_random(&params, counts, 1, &PlacementOptions::default())
        .unwrap();
    sys.step(2_000).unwrap();
}

fn step_2d(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_2d");
    for (rl, rs) in [(0.30, 0.25), (0.30, 0.55), (0.05, 0.80)] {
        let mut sys = warmed(rl, rs);
        group.throughput(Throughput::Elements(STEPS * sys.len() as u64));
        group.bench_function(
            BenchmarkId::from_parameter(format!("{rl:.2}_{rs:.2}_n{}", sys.len())),
            |b| b.iter(|| sys.step(STEPS).unwrap()),
        );
    }
    group.finish();
}

/// The settled state against the random start: the default case at t = 130 s (its stripes
/// formed; the fixture comes from the command in kernel/examples/timing.rs) and the same
/// case 2,000 steps after placement, measured together.
fn step_2d_settled(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_2d_settled_0.30_0.25");
    let mut start = warmed(0.30, 0.25);
    let mut settled = Paper2D::new_boxed();
    settled
        .restore_snapshot(include_bytes!(
            "../../benches/fixtures/settled-0.30-0.25-t130.snap"
        ))
        .unwrap();
    for (name, sys) in [("random_start", &mut start), ("t130", &mut settled)] {
        group.throughput(Throughput::Elements(STEPS * sys.len() as u64));
        group.bench_function(name, |b| b.iter(|| sys.step(STEPS).unwrap()));
    }
    group.finish();
}

/// Cost per particle-step from 2,648 to over 100,000 particles at (0.30, 0.25): W = 40 .. 250
/// (the W = 40, 80, 160, 240, and 250 to pass 100,000).
fn size_scan(c: &mut Criterion) {
    let mut group = c.benchmark_group("size_scan_0.30_0.25");
    group.sample_size(20);
    for w in [40.0, 80.0, 160.0, 240.0, 250.0] {
        let mut sys = Large2D::new_boxed();
        warm_up(&mut sys, w, 0.30, 0.25);
        group.throughput(Throughput::Elements(STEPS * sys.len() as u64));
        group.bench_function(
            BenchmarkId::from_parameter(format!("w{w}_n{}", sys.len())),
            |b| b.iter(|| sys.step(STEPS).unwrap()),
        );
    }
    group.finish();
}

fn step_1d(c: &mut Criterion) {
    let mut line = Line::new_boxed();
    line.init_block(
        &Params::paper_1d(),
        Counts {
            large: 8,
            small: 16,
        },
    )
    .unwrap();
    line.step(2_000).unwrap();
    let mut group = c.benchmark_group("step_1d");
    group.throughput(Throughput::Elements(STEPS * line.len() as u64));
    group.bench_function("8_16", |b| b.iter(|| line.step(STEPS).unwrap()));
    group.finish();
}

fn order_parameter(c: &mut Criterion) {
    const M: usize = 40;
    const CELLS: usize = M * M;
    let sys = warmed(0.30, 0.25);
    let mut group = c.benchmark_group("order_parameter");
    group.throughput(Throughput::Elements(sys.len() as u64));
    group.bench_function("m40_0.30_0.25", |b| {
        let mut scratch = vec![0; shaketray_kernel::order_parameter_scratch(M)];
        b.iter(|| sys.order_parameter(M, &mut scratch).unwrap())
    });
    // A floor under Phi: the cell of every particle from its fixed-point coordinates, as
    // Phi finds it (exact: one 64 x 64 -> 128-bit product per axis), and nothing else:
    // no counting and none of Eq. 7's passes over the M^2 cells.
    let cell_of = |q: &[u64; 2]| Torus::bin(q[0], M) + M * Torus::bin(q[1], M);
    let coords = sys.coordinates();
    group.bench_function("m40_floor_cells_only", |b| {
        b.iter(|| {
            let mut sum = 0usize;
            for q in coords {
                sum += cell_of(q);
            }
            black_box(sum)
        })
    });
    // A lower floor for the same cells: the bin of each coordinate from two 32 x 32-bit
    // products, floor(q M / 2^64) = (hi(q) M + (lo(q) M >> 32)) >> 32 (exact), over the
    // coordinates laid flat, which the compiler turns into packed SSE2 multiplies. The
    // kernel's Phi does not use it: in its fused loop (bin, then count) the scalar form is
    // as fast. It is here so that the floor the README quotes is the lowest one measured.
    let flat: Vec<u64> = coords.iter().flatten().copied().collect();
    let bin32 = |q: u64| ((q >> 32) * M as u64 + (((q & 0xffff_ffff) * M as u64) >> 32)) >> 32;
    for &q in &flat {
        assert_eq!(bin32(q) as usize, Torus::bin(q, M));
    }
    let mut bins = vec![0u32; flat.len()];
    group.bench_function("m40_floor_bins_packed", |b| {
        b.iter(|| {
            for (o, &q) in bins.iter_mut().zip(black_box(&flat)) {
                *o = bin32(q) as u32;
            }
            black_box(&bins);
        })
    });
    // The second part's floor: counting precomputed cells, both species packed in one word
    // per cell and four copies filled by turns, as Phi counts them (zeroing included).
    let cells: Vec<usize> = coords.iter().map(cell_of).collect();
    let species = sys.species_codes().to_vec();
    let mut ways = vec![0u32; 4 * CELLS];
    group.bench_function("m40_floor_counts_only", |b| {
        b.iter(|| {
            ways.fill(0);
            let (w01, w23) = ways.split_at_mut(2 * CELLS);
            let (w0, w1) = w01.split_at_mut(CELLS);
            let (w2, w3) = w23.split_at_mut(CELLS);
            let one = |s: u8| 1u32 << (16 * (s & 1) as u32);
            for (c, s) in black_box(&cells)
                .chunks_exact(4)
                .zip(species.chunks_exact(4))
            {
                w0[c[0]] += one(s[0]);
                w1[c[1]] += one(s[1]);
                w2[c[2]] += one(s[2]);
                w3[c[3]] += one(s[3]);
            }
            black_box(&ways);
        })
    });
    group.finish();
}

criterion_group!(
    benches,
    step_2d,
    step_2d_settled,
    size_scan,
    step_1d,
    order_parameter
);
criterion_main!(benches);
