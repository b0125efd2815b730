//! The run loop shared by `run`, `sweep` and `paper`: build the system, step it in chunks
//! from one event to the next (a sample, a snapshot, the 1D window, the end), and hand
//! each observation to an [`Observer`].
//!
//! The loop's whole state between chunks is the system, the meter and the [`RunLoop`]
//! accumulators, so a checkpoint is a kernel snapshot plus those few numbers.

use std::time::Instant;

use shaketray_kernel::{
    AgglutinationMeter, Counters, Counts, Params, PlacementOptions, PlacementReport, Species,
    System,
};

use crate::setup::Setup;
use crate::Failure;

/// One particle as drawn in a snapshot (1D: y = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub species: Species,
    pub pos: [f64; 2],
}

/// A periodic sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Sample {
    /// 2D: Phi(t) (Eq. 7).
    Phi { step: u64, t: f64, phi: f64 },
    /// 1D: the L span (x^L_{N_L} - x^L_1) mod W, its spacing span / (N_L - 1) (the
    /// integrand of Eq. 8), and x_ave^L so far (None before tau).
    Line {
        step: u64,
        t: f64,
        span: f64,
        spacing: f64,
        x_ave: Option<f64>,
    },
}

/// What a caller does with the observations. Every method has a do-nothing default.
pub trait Observer {
    fn placed(&mut self, _counts: Counts, _report: Option<&PlacementReport>) {}
    fn sample(&mut self, _sample: &Sample) -> Result<(), Failure> {
        Ok(())
    }
    fn snapshot(&mut self, _t: f64, _particles: &[Particle]) -> Result<(), Failure> {
        Ok(())
    }
    fn progress(&mut self, _step: u64, _end: u64) {}
}

/// What a finished run reports.
#[derive(Clone, Debug)]
pub struct Outcome {
    pub counts: Counts,
    pub placement: Option<PlacementReport>,
    pub steps: u64,
    pub state_hash: u64,
    /// 2D: Phi_av over (T - average_over, T], the samples it averages and the last Phi.
    pub phi_av: Option<f64>,
    pub phi_av_samples: u64,
    pub phi_final: Option<f64>,
    /// 1D: x_ave^L and the MSD over [tau, T] (sampled after every step), and how many
    /// steps they average.
    pub x_ave: Option<f64>,
    pub msd: Option<f64>,
    pub window_samples: u64,
    pub counters: Counters,
    pub wall_time_s: f64,
}

impl Outcome {
    /// Particle-steps per second of wall time (placement included).
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.wall_time_s.max(1e-9)
    }
}

/// Run `setup` to its end, with snapshots at the given times (rounded to steps; times
/// past T are ignored).
pub fn simulate(
    setup: &Setup,
    snapshot_times: &[f64],
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    setup.check()?;
    let params = setup.params()?;
    let counts = setup.counts(&params)?;
    let total = counts.total();
    if setup.dimension == 2 {
        if total <= 8192 {
            run_2d::<8192, 8192, 65536>(setup, &params, counts, snapshot_times, observer)
        } else {
            run_2d::<65536, 65536, 524288>(setup, &params, counts, snapshot_times, observer)
        }
    } else if total <= 256 && counts.large <= 64 {
        run_1d::<256, 256, 2048, 64>(setup, &params, counts, snapshot_times, observer)
    } else {
        run_1d::<4096, 4096, 32768, 4096>(setup, &params, counts, snapshot_times, observer)
    }
}

/// A system on the heap without passing through the stack.
fn zeroed_system<const D: usize, const N: usize, const G: usize, const P: usize>(
) -> Box<System<D, N, G, P>> {
    // SAFETY: the kernel documents that an all-zero `System` is a valid empty system
    // (every field is an integer, float or bool, and zero means "uninitialised").
    unsafe { Box::<System<D, N, G, P>>::new_zeroed().assume_init() }
}

/// The event schedule and the accumulators of one run.
struct RunLoop {
    end: u64,
    sample_every: u64,
    snapshots: Vec<u64>,
    next_snapshot: usize,
    /// Phi_av takes samples with step + window > end.
    average_window: u64,
    phi_sum: f64,
    phi_count: u64,
    phi_last: Option<f64>,
}

impl RunLoop {
    fn new(setup: &Setup, snapshot_times: &[f64]) -> RunLoop {
        let end = setup.end_step();
        let mut snapshots: Vec<u64> = snapshot_times
            .iter()
            .filter(|t| t.is_finite() && **t >= 0.0)
            .map(|t| (t / setup.dt).round() as u64)
            .filter(|&n| n <= end)
            .collect();
        snapshots.sort_unstable();
        snapshots.dedup();
        RunLoop {
            end,
            sample_every: ((setup.sample_every / setup.dt).round() as u64).max(1),
            snapshots,
            next_snapshot: 0,
            average_window: (setup.average_over / setup.dt).round() as u64,
            phi_sum: 0.0,
            phi_count: 0,
            phi_last: None,
        }
    }

    /// The next step after `n` at which something is observed.
    fn next_event(&self, n: u64) -> u64 {
        let sample = (n / self.sample_every + 1) * self.sample_every;
        let snap = self
            .snapshots
            .get(self.next_snapshot)
            .copied()
            .unwrap_or(u64::MAX);
        sample.min(snap).min(self.end)
    }

    fn is_sample(&self, n: u64) -> bool {
        n.is_multiple_of(self.sample_every) || n == self.end
    }

    fn take_snapshot(&mut self, n: u64) -> bool {
        if self.snapshots.get(self.next_snapshot) == Some(&n) {
            self.next_snapshot += 1;
            true
        } else {
            false
        }
    }

    fn add_phi(&mut self, n: u64, phi: f64) {
        if n + self.average_window > self.end {
            self.phi_sum += phi;
            self.phi_count += 1;
        }
        self.phi_last = Some(phi);
    }
}

fn particles_of<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) -> Vec<Particle> {
    (0..sys.len())
        .map(|i| {
            let p = sys.position(i);
            Particle {
                species: sys.species(i),
                pos: [p[0], if D == 2 { p[D - 1] } else { 0.0 }],
            }
        })
        .collect()
}

fn run_2d<const N: usize, const G: usize, const P: usize>(
    setup: &Setup,
    params: &Params,
    counts: Counts,
    snapshot_times: &[f64],
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    let start = Instant::now();
    let mut sys = zeroed_system::<2, N, G, P>();
    let report = sys
        .init_random(params, counts, setup.seed, &PlacementOptions::default())
        .map_err(Failure::Kernel)?;
    observer.placed(counts, Some(&report));
    let mut lp = RunLoop::new(setup, snapshot_times);
    let m = setup.cells;
    let mut n = 0u64;
    loop {
        if lp.is_sample(n) {
            let phi = sys.order_parameter(m).map_err(Failure::Kernel)?;
            lp.add_phi(n, phi);
            observer.sample(&Sample::Phi {
                step: n,
                t: sys.time(),
                phi,
            })?;
        }
        if lp.take_snapshot(n) {
            observer.snapshot(sys.time(), &particles_of(&*sys))?;
        }
        observer.progress(n, lp.end);
        if n >= lp.end {
            break;
        }
        let next = lp.next_event(n);
        sys.step(next - n).map_err(Failure::Kernel)?;
        n = next;
    }
    Ok(Outcome {
        counts,
        placement: Some(report),
        steps: n,
        state_hash: sys.state_hash(),
        phi_av: (lp.phi_count > 0).then(|| lp.phi_sum / lp.phi_count as f64),
        phi_av_samples: lp.phi_count,
        phi_final: lp.phi_last,
        x_ave: None,
        msd: None,
        window_samples: 0,
        counters: sys.counters(),
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}

fn run_1d<const N: usize, const G: usize, const P: usize, const L: usize>(
    setup: &Setup,
    params: &Params,
    counts: Counts,
    snapshot_times: &[f64],
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    let start = Instant::now();
    let mut sys = zeroed_system::<1, N, G, P>();
    sys.init_block(params, counts).map_err(Failure::Kernel)?;
    observer.placed(counts, None);
    let mut meter =
        AgglutinationMeter::<L>::new(setup.tau, setup.t_end, setup.dt).map_err(Failure::Kernel)?;
    let window_start = (setup.tau / setup.dt).round() as u64;
    let mut lp = RunLoop::new(setup, snapshot_times);
    let measurable = counts.large >= 2;
    let mut n = 0u64;
    loop {
        if measurable {
            meter.sample(&*sys).map_err(Failure::Kernel)?;
        }
        if measurable && lp.is_sample(n) {
            let spacing = sys.large_spacing().map_err(Failure::Kernel)?;
            observer.sample(&Sample::Line {
                step: n,
                t: sys.time(),
                span: spacing * (counts.large - 1) as f64,
                spacing,
                x_ave: meter.mean_spacing(),
            })?;
        }
        if lp.take_snapshot(n) {
            observer.snapshot(sys.time(), &particles_of(&*sys))?;
        }
        observer.progress(n, lp.end);
        if n >= lp.end {
            break;
        }
        // Inside the window the meter needs every step.
        let next = if n + 1 >= window_start {
            n + 1
        } else {
            lp.next_event(n).min(window_start)
        };
        sys.step(next - n).map_err(Failure::Kernel)?;
        n = next;
    }
    Ok(Outcome {
        counts,
        placement: None,
        steps: n,
        state_hash: sys.state_hash(),
        phi_av: None,
        phi_av_samples: 0,
        phi_final: None,
        x_ave: meter.mean_spacing(),
        msd: meter.msd(),
        window_samples: meter.samples(),
        counters: sys.counters(),
        wall_time_s: start.elapsed().as_secs_f64(),
    })
}
