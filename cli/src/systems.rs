//! The system of each dimension and what a run observes of it, for the run loop
//! ([`crate::simulate`]): the 2D tray with Phi ([`TrayRun`]), the 1D line with its
//! agglutination meter ([`LineRun`]). Each is made fresh or from a checkpoint, steps,
//! observes, and saves its part of a checkpoint; the loop around them is the same.

use std::time::Instant;

use shaketray_kernel::{
    order_parameter_scratch, AgglutinationMeter, Clock, Counters, Counts, Error, ExplicitState,
    Params, PlacementReport, System,
};

use crate::events::{Initial, Particle, Plan, Sample, Saved, Timing};
use crate::failure::Failure;
use crate::schedule::{refused, RunLoop};
use crate::setup::Setup;

/// What a run starts from.
#[derive(Clone, Copy)]
pub struct Run<'a> {
    pub setup: &'a Setup,
    pub params: &'a Params,
    pub counts: Counts,
    pub plan: &'a Plan<'a>,
    /// The checkpoint it continues from.
    pub from: Option<&'a Saved>,
}

impl Run<'_> {
    fn first_step(&self) -> u64 {
        self.plan.initial.map_or(0, |i| i.step)
    }

    /// The run's event schedule, from its first step.
    pub fn run_loop(&self) -> Result<RunLoop, Failure> {
        let first = self.first_step();
        if first >= self.setup.end_step() && self.plan.initial.is_some() {
            return Err(Failure::Usage(format!(
                "the initial state is at step {first} (t = {} s), not before the end of the \
                 run (--t-end {} s)",
                first as f64 * self.setup.dt,
                self.setup.t_end
            )));
        }
        Ok(RunLoop::new(self.setup, self.plan, first))
    }
}

/// How a model's state was made.
pub enum Start {
    /// Restored from the run's checkpoint (and checked against the run).
    Resumed,
    /// Made fresh: the 2D random placement's report, or None for the 1D block or a given
    /// initial state.
    Placed(Option<PlacementReport>),
}

/// One dimension's system and what a run observes of it at its event steps.
pub trait Model: Sized {
    /// The model of `run`: made fresh, or restored from its checkpoint (whose accumulators
    /// `lp` takes over) and checked against it.
    fn start(run: &Run<'_>, lp: &mut RunLoop) -> Result<(Self, Start), Failure>;
    fn step_count(&self) -> u64;
    /// t = n dt, s.
    fn time(&self) -> f64;
    /// The sample of event step `n`, if there is one (the snapshots and dumps are the
    /// loop's); the time it takes goes to `timing`.
    fn observe(
        &mut self,
        lp: &mut RunLoop,
        n: u64,
        timing: &mut Timing,
    ) -> Result<Option<Sample>, Failure>;
    /// Step by `steps`, telling `clock` where the kernel's time goes.
    fn advance<C: Clock>(&mut self, steps: u64, clock: &mut C) -> Result<(), Failure>;
    fn particles(&self) -> Vec<Particle>;
    /// This model's part of a checkpoint: the kernel snapshot, the meter state (empty in
    /// 2D) and the neighbour reference.
    fn save(&self) -> Result<[Vec<u8>; 3], Failure>;
    fn counters(&self) -> Counters;
    fn state_hash(&self) -> u64;
    /// 1D: x_ave^L, the MSD and the steps they average.
    fn window(&self) -> (Option<f64>, Option<f64>, u64) {
        (None, None, 0)
    }
}

/// The 2D tray: Phi on an M x M grid at each sample step.
pub struct TrayRun<const N: usize, const G: usize, const P: usize> {
    sys: Box<System<2, N, G, P>>,
    cells: usize,
    /// Phi's working storage for M = `cells`.
    scratch: Vec<u32>,
}

impl<const N: usize, const G: usize, const P: usize> Model for TrayRun<N, G, P> {
    /// The tray of `run`: its checkpoint's, the given initial state, or the random
    /// placement.
    fn start(run: &Run<'_>, lp: &mut RunLoop) -> Result<(Self, Start), Failure> {
        let mut sys = System::<2, N, G, P>::new_boxed();
        let start = match (run.from, run.plan.initial) {
            (Some(saved), _) => {
                restore(&mut *sys, run, saved)?;
                lp.resume(saved)?;
                Start::Resumed
            }
            (None, Some(initial)) => {
                load(&mut *sys, run.params, initial)?;
                Start::Placed(None)
            }
            (None, None) => {
                let report = sys
                    .init_random(
                        run.params,
                        run.counts,
                        run.setup.seed,
                        &run.setup.settings().placement,
                    )
                    .map_err(Failure::Kernel)?;
                Start::Placed(Some(report))
            }
        };
        let cells = run.setup.cells;
        // Phi's grid is bounded by the tier's cell capacity (2 M^2 <= G), as it always was.
        let scratch = vec![0; order_parameter_scratch(cells).min(G)];
        Ok((
            TrayRun {
                sys,
                cells,
                scratch,
            },
            start,
        ))
    }

    fn step_count(&self) -> u64 {
        self.sys.step_count()
    }

    fn time(&self) -> f64 {
        self.sys.time()
    }

    fn observe(
        &mut self,
        lp: &mut RunLoop,
        n: u64,
        timing: &mut Timing,
    ) -> Result<Option<Sample>, Failure> {
        if !lp.is_sample(n) {
            return Ok(None);
        }
        let started = Instant::now();
        let needed = self.cells.saturating_mul(self.cells).saturating_mul(2);
        if needed > G {
            return Err(Failure::Kernel(Error::GridCapacityExceeded {
                requested: needed,
                capacity: G,
            }));
        }
        let phi = self
            .sys
            .order_parameter(self.cells, &mut self.scratch)
            .map_err(Failure::Kernel)?;
        timing.phi_s += since(started);
        lp.add_phi(n, phi);
        Ok(Some(Sample::Phi {
            step: n,
            t: self.sys.time(),
            phi,
        }))
    }

    fn advance<C: Clock>(&mut self, steps: u64, clock: &mut C) -> Result<(), Failure> {
        self.sys.step_timed(steps, clock).map_err(Failure::Kernel)
    }

    fn particles(&self) -> Vec<Particle> {
        particles_of(&*self.sys)
    }

    fn save(&self) -> Result<[Vec<u8>; 3], Failure> {
        let (system, neighbours) = save_system(&*self.sys)?;
        Ok([system, Vec::new(), neighbours])
    }

    fn counters(&self) -> Counters {
        self.sys.counters()
    }

    fn state_hash(&self) -> u64 {
        self.sys.state_hash()
    }
}

/// The 1D line and its meter, stepped together by the kernel's 1D driver (the meter
/// samples every step of its window inside the fused loop), and the L spacing at each
/// sample step (both only with two or more L particles).
pub struct LineRun<const N: usize, const G: usize, const P: usize, const L: usize> {
    sys: Box<System<1, N, G, P>>,
    meter: AgglutinationMeter<L>,
    large: usize,
    /// Whether the meter has seen the run's first state (the driver samples every later
    /// one as it steps).
    sampled_first: bool,
}

impl<const N: usize, const G: usize, const P: usize, const L: usize> Model for LineRun<N, G, P, L> {
    /// The line of `run` and its meter: its checkpoint's, or the given initial state or the
    /// block with a new meter.
    fn start(run: &Run<'_>, lp: &mut RunLoop) -> Result<(Self, Start), Failure> {
        let setup = run.setup;
        let mut sys = System::<1, N, G, P>::new_boxed();
        let (meter, start) = match run.from {
            Some(saved) => {
                restore(&mut *sys, run, saved)?;
                lp.resume(saved)?;
                let meter = AgglutinationMeter::<L>::decode(&saved.meter)
                    .map_err(|e| refused(format!("1D meter: {e}")))?;
                (meter, Start::Resumed)
            }
            None => {
                match run.plan.initial {
                    Some(initial) => load(&mut *sys, run.params, initial)?,
                    None => sys
                        .init_block(run.params, run.counts)
                        .map_err(Failure::Kernel)?,
                }
                let settings = setup.settings();
                let meter = AgglutinationMeter::<L>::new(
                    settings.meter_start,
                    settings.meter_end,
                    setup.dt,
                )
                .map_err(Failure::Kernel)?;
                (meter, Start::Placed(None))
            }
        };
        let line = LineRun {
            sys,
            meter,
            large: run.counts.large,
            sampled_first: run.from.is_some(),
        };
        Ok((line, start))
    }

    fn step_count(&self) -> u64 {
        self.sys.step_count()
    }

    fn time(&self) -> f64 {
        self.sys.time()
    }

    fn observe(
        &mut self,
        lp: &mut RunLoop,
        n: u64,
        timing: &mut Timing,
    ) -> Result<Option<Sample>, Failure> {
        if self.large < 2 {
            return Ok(None);
        }
        if !self.sampled_first {
            let started = Instant::now();
            self.meter.sample(&*self.sys).map_err(Failure::Kernel)?;
            timing.meter_s += since(started);
            self.sampled_first = true;
        }
        if !lp.is_sample(n) {
            return Ok(None);
        }
        let started = Instant::now();
        let spacing = self.sys.large_spacing().map_err(Failure::Kernel)?;
        timing.meter_s += since(started);
        Ok(Some(Sample::Line {
            step: n,
            t: self.sys.time(),
            span: spacing * (self.large - 1) as f64,
            spacing,
            x_ave: self.meter.mean_spacing(),
        }))
    }

    fn advance<C: Clock>(&mut self, steps: u64, clock: &mut C) -> Result<(), Failure> {
        if self.large < 2 {
            return self.sys.step_timed(steps, clock).map_err(Failure::Kernel);
        }
        // The kernel's 1D driver: the meter samples every step in the fused loop.
        self.sys
            .step_with_meter(steps, &mut self.meter, clock)
            .map_err(Failure::Kernel)
    }

    fn particles(&self) -> Vec<Particle> {
        particles_of(&*self.sys)
    }

    fn save(&self) -> Result<[Vec<u8>; 3], Failure> {
        let (system, neighbours) = save_system(&*self.sys)?;
        let mut meter = vec![0; self.meter.encoded_size()];
        self.meter.encode(&mut meter).map_err(Failure::Kernel)?;
        Ok([system, meter, neighbours])
    }

    fn counters(&self) -> Counters {
        self.sys.counters()
    }

    fn state_hash(&self) -> u64 {
        self.sys.state_hash()
    }

    fn window(&self) -> (Option<f64>, Option<f64>, u64) {
        (
            self.meter.mean_spacing(),
            self.meter.msd(),
            self.meter.samples(),
        )
    }
}

/// Seconds since `start`.
pub fn since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64()
}

/// The particles as a snapshot draws them and a dump writes them.
pub fn particles_of<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) -> Vec<Particle> {
    (0..sys.len())
        .filter_map(|i| {
            let (p, v, species) = (sys.position(i)?, sys.velocity(i)?, sys.species(i)?);
            Some(Particle {
                species,
                diameter: sys.params().species[species.index()].diameter,
                pos: [p[0], if D == 2 { p[D - 1] } else { 0.0 }],
                vel: [v[0], if D == 2 { v[D - 1] } else { 0.0 }],
            })
        })
        .collect()
}

/// Load an initial state into a system.
fn load<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    params: &Params,
    initial: &Initial,
) -> Result<(), Failure> {
    let pos: Vec<[f64; D]> = initial
        .pos
        .iter()
        .map(|p| core::array::from_fn(|a| p[a]))
        .collect();
    let vel: Vec<[f64; D]> = initial
        .vel
        .iter()
        .map(|v| core::array::from_fn(|a| v[a]))
        .collect();
    let state = ExplicitState {
        species: &initial
            .species
            .iter()
            .map(|s| s.code())
            .collect::<Vec<u8>>(),
        positions: &pos,
        velocities: &vel,
        step: initial.step,
    };
    sys.init_explicit(params, &state).map_err(Failure::Kernel)
}

/// Restore the system of a checkpoint and check that it is this run's.
fn restore<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    run: &Run<'_>,
    saved: &Saved,
) -> Result<(), Failure> {
    sys.restore_snapshot(&saved.system)
        .map_err(|e| refused(format!("kernel snapshot: {e}")))?;
    if sys.params() != run.params || sys.counts() != run.counts {
        return Err(refused("other parameters or particle counts"));
    }
    if !saved.neighbours.is_empty() {
        if saved.neighbours.len() != 8 * D * sys.len() {
            return Err(refused(format!(
                "{} bytes of neighbour reference for {} particles",
                saved.neighbours.len(),
                sys.len()
            )));
        }
        let mut reference: Vec<[u64; D]> = saved
            .neighbours
            .chunks_exact(8 * D)
            .map(|p| {
                core::array::from_fn(|a| {
                    u64::from_le_bytes(p[8 * a..8 * a + 8].try_into().expect("8 bytes"))
                })
            })
            .collect();
        sys.rebuild_neighbours_at(&mut reference)
            .map_err(|e| refused(format!("neighbour reference: {e}")))?;
    }
    if sys.step_count() != saved.step {
        return Err(refused(format!(
            "step {} in the snapshot, {} in the checkpoint",
            sys.step_count(),
            saved.step
        )));
    }
    Ok(())
}

/// The kernel snapshot of `sys` and where its neighbour list was built (D u64 per
/// particle, little-endian).
fn save_system<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
) -> Result<(Vec<u8>, Vec<u8>), Failure> {
    let mut system = vec![0; sys.snapshot_size()];
    sys.write_snapshot(&mut system).map_err(Failure::Kernel)?;
    let neighbours = sys
        .neighbour_reference()
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    Ok((system, neighbours))
}
