//! The run loop shared by `run`, `sweep` and `paper`: build the system, step it in chunks
//! from one event to the next (a sample, a snapshot, the 1D window, the end), and hand
//! each observation to an [`Observer`].
//!
//! The loop's whole state between chunks is the system, the meter and the [`RunLoop`]
//! accumulators, so a checkpoint ([`Saved`]) is a kernel snapshot, the meter's saved state
//! and those few numbers. An observer asks for one at any event boundary, after that
//! step's observations; [`simulate_from`] continues from it bit-exactly. Checkpoints never
//! move the chunk boundaries (and stepping gives the same bits however the steps are split,
//! which the tests below check).

use std::time::Instant;

use shaketray_kernel::tiers::{FLAT_2D, HUGE_1D, HUGE_2D, LINE_1D, MAX_PARTICLES, METER_CAPACITY};
use shaketray_kernel::{
    AgglutinationMeter, Clock, Counters, Counts, Error, ExplicitState, Params, PhaseTimes,
    PlacementReport, Species, Stopwatch, System, Tier,
};

use crate::setup::Setup;
use crate::Failure;

/// One particle as drawn in a snapshot or written to a dump (1D: y = 0 and v_y = 0).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    pub species: Species,
    /// Diameter, cm (the species').
    pub diameter: f64,
    /// Position in [0, W)^2, cm.
    pub pos: [f64; 2],
    /// Velocity, cm/s.
    pub vel: [f64; 2],
}

/// A state to start from instead of the random placement (2D) or the block (1D): read
/// from a LAMMPS data file or dump frame (`run --from-lammps`). 1D: only `pos[i][0]` and
/// `vel[i][0]` are used.
#[derive(Clone, Debug, PartialEq)]
pub struct Initial {
    pub species: Vec<Species>,
    pub pos: Vec<[f64; 2]>,
    pub vel: Vec<[f64; 2]>,
    /// Step count n of the state (t = n dt).
    pub step: u64,
}

impl Initial {
    pub fn counts(&self) -> Counts {
        let large = self
            .species
            .iter()
            .filter(|s| **s == Species::Large)
            .count();
        Counts {
            large,
            small: self.species.len() - large,
        }
    }
}

/// What a run does besides its samples: snapshots, dumps, and where it starts.
#[derive(Clone, Copy, Debug, Default)]
pub struct Plan<'a> {
    /// Snapshot times, s (rounded to steps; times past T, or before the start, are
    /// ignored).
    pub snapshot_times: &'a [f64],
    /// Dump the particles every this many steps (at multiples of it, at the first step
    /// and at the last).
    pub dump_every: Option<u64>,
    /// The state to start from (None: the random placement or the 1D block).
    pub initial: Option<&'a Initial>,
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
    /// A dump frame (see [`Plan::dump_every`]), after the step's samples and snapshot.
    fn dump(&mut self, _step: u64, _t: f64, _particles: &[Particle]) -> Result<(), Failure> {
        Ok(())
    }
    fn progress(&mut self, _step: u64, _end: u64) {}
    /// Once, when the system is built (or restored and checked) and before the first
    /// observation; `from` is the checkpoint the run continues from.
    fn start(&mut self, _from: Option<&Saved>) -> Result<(), Failure> {
        Ok(())
    }
    /// Asked at each event boundary before the end, after that step's observations:
    /// whether to save a checkpoint there.
    fn checkpoint_due(&mut self, _step: u64) -> bool {
        false
    }
    /// The loop's state at a boundary where [`checkpoint_due`](Self::checkpoint_due) said
    /// yes.
    fn checkpoint(&mut self, _saved: &Saved) -> Result<(), Failure> {
        Ok(())
    }
}

/// Everything the run loop needs to continue from an event boundary bit-exactly: its state
/// after the observations of `step` (which a continued run does not repeat).
#[derive(Clone, Debug, PartialEq)]
pub struct Saved {
    pub step: u64,
    /// The kernel snapshot (`System::write_snapshot`).
    pub system: Vec<u8>,
    /// The 1D meter's saved state (`AgglutinationMeter::encode`); empty in 2D.
    pub meter: Vec<u8>,
    /// Where the neighbour list was built (`System::neighbour_reference`, D u64 per
    /// particle, little-endian), so that the continued run rebuilds it at the same steps
    /// and ends with the work counters of the run never stopped; empty: the list is built
    /// where the particles stand (checkpoints of format version 1).
    pub neighbours: Vec<u8>,
    /// Snapshot times already taken (an index into the sorted snapshot steps).
    pub next_snapshot: usize,
    /// The Phi_av accumulators and the last Phi.
    pub phi_sum: f64,
    pub phi_count: u64,
    pub phi_last: Option<f64>,
    /// The 2D placement, reported once in the summary.
    pub placement: Option<PlacementReport>,
    /// Work counters summed over the segments so far (a restore starts the kernel's at 0).
    pub neighbour_builds: u64,
    pub neighbour_fallbacks: u64,
    pub deepest_overlap_seen: f64,
    /// Wall time of the segments so far, s.
    pub wall_time_s: f64,
}

/// The kernel's counters of this segment on top of those of the segments before.
fn combined(c: Counters, from: Option<&Saved>) -> Counters {
    match from {
        None => c,
        Some(b) => Counters {
            neighbour_builds: b.neighbour_builds + c.neighbour_builds,
            neighbour_fallbacks: b.neighbour_fallbacks + c.neighbour_fallbacks,
            deepest_overlap_seen: c.deepest_overlap_seen.max(b.deepest_overlap_seen),
            ..c
        },
    }
}

/// Where a run's wall time went, s: the kernel's phases (timed by the kernel's clock hook,
/// which changes no result) and the CLI's own. Of this process only: a run continued from
/// a checkpoint counts from the resume.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Timing {
    /// Building the initial state (the 2D placement, the 1D block) or restoring the
    /// checkpoint's.
    pub placement_s: f64,
    /// The kernel's neighbour checks and list builds, contact forces, and integration.
    pub phases: PhaseTimes,
    /// Phi sampling (2D).
    pub phi_s: f64,
    /// The 1D meter and L-spacing samples.
    pub meter_s: f64,
    /// The observer's outputs: the series CSV lines, snapshot CSVs and pictures.
    pub output_s: f64,
    /// Checkpoints: the kernel snapshot and writing the file.
    pub checkpoint_s: f64,
    /// This process's wall time of the run, all of the above included.
    pub wall_s: f64,
}

/// Seconds since `start`.
fn since(start: Instant) -> f64 {
    start.elapsed().as_secs_f64()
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
    pub timing: Timing,
}

impl Outcome {
    /// Particle-steps per second of wall time (placement included).
    pub fn steps_per_second(&self) -> f64 {
        self.steps as f64 / self.wall_time_s.max(1e-9)
    }
}

/// Run `setup` to its end, with snapshots at the given times (rounded to steps; times
/// past T are ignored). (Every command continues checkpoints now, through
/// [`simulate_from`]; the tests run from t = 0.)
#[cfg(test)]
pub fn simulate(
    setup: &Setup,
    snapshot_times: &[f64],
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    simulate_from(setup, snapshot_times, observer, None)
}

/// [`simulate`], continuing from a checkpoint of the same setup and snapshot times when
/// `from` is given.
pub fn simulate_from(
    setup: &Setup,
    snapshot_times: &[f64],
    observer: &mut dyn Observer,
    from: Option<&Saved>,
) -> Result<Outcome, Failure> {
    let plan = Plan {
        snapshot_times,
        ..Plan::default()
    };
    simulate_plan(setup, &plan, observer, from)
}

/// [`simulate_from`] with dumps and a given initial state.
pub fn simulate_plan(
    setup: &Setup,
    plan: &Plan<'_>,
    observer: &mut dyn Observer,
    from: Option<&Saved>,
) -> Result<Outcome, Failure> {
    setup.check()?;
    let params = setup.params()?;
    let counts = match plan.initial {
        Some(i) => i.counts(),
        None => setup.counts(&params)?,
    };
    let total = counts.total();
    let run = Run {
        setup,
        params: &params,
        counts,
        plan,
        from,
    };
    // The kernel's capacity tiers (the C ABI's too).
    match tier_for(setup, total)? {
        Tier::Flat2D => {
            run_2d::<{ FLAT_2D.particles }, { FLAT_2D.cells }, { FLAT_2D.pairs }>(run, observer)
        }
        Tier::Huge2D => {
            run_2d::<{ HUGE_2D.particles }, { HUGE_2D.cells }, { HUGE_2D.pairs }>(run, observer)
        }
        Tier::Line1D => {
            run_1d::<{ LINE_1D.particles }, { LINE_1D.cells }, { LINE_1D.pairs }, METER_CAPACITY>(
                run, observer,
            )
        }
        Tier::Huge1D => {
            run_1d::<{ HUGE_1D.particles }, { HUGE_1D.cells }, { HUGE_1D.pairs }, METER_CAPACITY>(
                run, observer,
            )
        }
    }
}

/// The smallest of the kernel's tiers that holds `total` particles of `setup`'s dimension.
fn tier_for(setup: &Setup, total: usize) -> Result<Tier, Failure> {
    Tier::smallest(setup.dimension as usize, total).ok_or(Failure::Kernel(
        Error::CapacityExceeded {
            requested: total,
            capacity: MAX_PARTICLES,
        },
    ))
}

/// The state a run of `setup` starts from (the 2D placement, the 1D block), or, given a
/// kernel snapshot of such a run, the state it holds: (step, particles).
pub fn state_of(setup: &Setup, snapshot: Option<&[u8]>) -> Result<(u64, Vec<Particle>), Failure> {
    setup.check()?;
    let params = setup.params()?;
    let counts = setup.counts(&params)?;
    fn get<const D: usize, const N: usize, const G: usize, const P: usize>(
        setup: &Setup,
        params: &Params,
        counts: Counts,
        snapshot: Option<&[u8]>,
    ) -> Result<(u64, Vec<Particle>), Failure> {
        let mut sys = zeroed_system::<D, N, G, P>();
        match snapshot {
            Some(bytes) => sys
                .restore_snapshot(bytes)
                .map_err(|e| Failure::Io(format!("the checkpoint's kernel snapshot: {e}")))?,
            None if D == 2 => {
                sys.init_random(params, counts, setup.seed, &setup.settings().placement)
                    .map_err(Failure::Kernel)?;
            }
            None => sys.init_block(params, counts).map_err(Failure::Kernel)?,
        }
        Ok((sys.step_count(), particles_of(&*sys)))
    }
    let (p, c, s) = (&params, counts, snapshot);
    match tier_for(setup, counts.total())? {
        Tier::Flat2D => {
            get::<2, { FLAT_2D.particles }, { FLAT_2D.cells }, { FLAT_2D.pairs }>(setup, p, c, s)
        }
        Tier::Huge2D => {
            get::<2, { HUGE_2D.particles }, { HUGE_2D.cells }, { HUGE_2D.pairs }>(setup, p, c, s)
        }
        Tier::Line1D => {
            get::<1, { LINE_1D.particles }, { LINE_1D.cells }, { LINE_1D.pairs }>(setup, p, c, s)
        }
        Tier::Huge1D => {
            get::<1, { HUGE_1D.particles }, { HUGE_1D.cells }, { HUGE_1D.pairs }>(setup, p, c, s)
        }
    }
}

/// What both run loops start from.
#[derive(Clone, Copy)]
struct Run<'a> {
    setup: &'a Setup,
    params: &'a Params,
    counts: Counts,
    plan: &'a Plan<'a>,
    from: Option<&'a Saved>,
}

impl Run<'_> {
    fn first_step(&self) -> u64 {
        self.plan.initial.map_or(0, |i| i.step)
    }

    fn run_loop(&self) -> Result<RunLoop, Failure> {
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
        species: &initial.species,
        positions: &pos,
        velocities: &vel,
        step: initial.step,
    };
    sys.init_explicit(params, &state).map_err(Failure::Kernel)
}

/// Why a checkpoint cannot continue this run (its checksum was fine, so a bug or a
/// crafted file).
fn refused(why: impl std::fmt::Display) -> Failure {
    Failure::Io(format!("the checkpoint does not continue this run: {why}"))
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

/// The loop's state at step `n`, after its observations.
fn save<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &System<D, N, G, P>,
    meter: Vec<u8>,
    lp: &RunLoop,
    run: &Run<'_>,
    placement: Option<PlacementReport>,
    start: Instant,
) -> Result<Saved, Failure> {
    let mut system = vec![0; sys.snapshot_size()];
    sys.write_snapshot(&mut system).map_err(Failure::Kernel)?;
    let c = combined(sys.counters(), run.from);
    let neighbours = sys
        .neighbour_reference()
        .iter()
        .flatten()
        .flat_map(|c| c.to_le_bytes())
        .collect();
    Ok(Saved {
        step: sys.step_count(),
        system,
        meter,
        neighbours,
        next_snapshot: lp.next_snapshot,
        phi_sum: lp.phi_sum,
        phi_count: lp.phi_count,
        phi_last: lp.phi_last,
        placement,
        neighbour_builds: c.neighbour_builds,
        neighbour_fallbacks: c.neighbour_fallbacks,
        deepest_overlap_seen: c.deepest_overlap_seen,
        wall_time_s: wall_time(run.from, start),
    })
}

fn wall_time(from: Option<&Saved>, start: Instant) -> f64 {
    from.map_or(0.0, |s| s.wall_time_s) + start.elapsed().as_secs_f64()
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
    /// The first step (0, or that of the initial state) and the last.
    first: u64,
    end: u64,
    sample_every: u64,
    dump_every: Option<u64>,
    snapshots: Vec<u64>,
    next_snapshot: usize,
    /// Phi_av takes samples with step + window > end.
    average_window: u64,
    phi_sum: f64,
    phi_count: u64,
    phi_last: Option<f64>,
}

impl RunLoop {
    fn new(setup: &Setup, plan: &Plan<'_>, first: u64) -> RunLoop {
        let end = setup.end_step();
        let mut snapshots: Vec<u64> = plan
            .snapshot_times
            .iter()
            .filter(|t| t.is_finite() && **t >= 0.0)
            .map(|t| (t / setup.dt).round() as u64)
            .filter(|&n| n >= first && n <= end)
            .collect();
        snapshots.sort_unstable();
        snapshots.dedup();
        RunLoop {
            first,
            end,
            sample_every: ((setup.sample_every / setup.dt).round() as u64).max(1),
            dump_every: plan.dump_every.map(|k| k.max(1)),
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
        let dump = self.dump_every.map_or(u64::MAX, |k| (n / k + 1) * k);
        sample.min(snap).min(dump).min(self.end)
    }

    fn is_dump(&self, n: u64) -> bool {
        self.dump_every
            .is_some_and(|k| n.is_multiple_of(k) || n == self.end || n == self.first)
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

    /// Take over a checkpoint's accumulators, checking that they fit this schedule.
    fn resume(&mut self, saved: &Saved) -> Result<(), Failure> {
        let n = saved.step;
        let k = saved.next_snapshot;
        let fits = n < self.end
            && k <= self.snapshots.len()
            && self.snapshots[..k].iter().all(|&s| s <= n)
            && self.snapshots[k..].iter().all(|&s| s > n);
        if !fits {
            return Err(refused(format!(
                "step {n} and {k} snapshots taken do not fit a run of {} steps with snapshots at \
                 steps {:?}",
                self.end, self.snapshots
            )));
        }
        self.next_snapshot = k;
        self.phi_sum = saved.phi_sum;
        self.phi_count = saved.phi_count;
        self.phi_last = saved.phi_last;
        Ok(())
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
            let v = sys.velocity(i);
            let species = sys.species(i);
            Particle {
                species,
                diameter: sys.params().species[species.index()].diameter,
                pos: [p[0], if D == 2 { p[D - 1] } else { 0.0 }],
                vel: [v[0], if D == 2 { v[D - 1] } else { 0.0 }],
            }
        })
        .collect()
}

/// What a run observes at its event steps, and how it steps between them: Phi in 2D, the
/// L spacing and the agglutination meter in 1D.
trait Observation<const D: usize> {
    /// The samples of step `n` (the snapshots are taken by [`drive`]).
    fn observe<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &mut System<D, N, G, P>,
        lp: &mut RunLoop,
        observer: &mut dyn Observer,
        n: u64,
    ) -> Result<(), Failure>;
    /// State of its own for a checkpoint.
    fn saved_state(&self) -> Result<Vec<u8>, Failure>;
    /// Step `sys` by `steps`, timed by `clock`.
    fn advance<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &mut System<D, N, G, P>,
        steps: u64,
        clock: &mut impl Clock,
    ) -> Result<(), Error> {
        sys.step_timed(steps, clock)
    }
}

/// The 2D observation: Phi on an M x M grid at each sample step.
struct Phi {
    m: usize,
    seconds: f64,
}

impl Observation<2> for Phi {
    fn observe<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &mut System<2, N, G, P>,
        lp: &mut RunLoop,
        observer: &mut dyn Observer,
        n: u64,
    ) -> Result<(), Failure> {
        if lp.is_sample(n) {
            let started = Instant::now();
            let phi = sys.order_parameter(self.m).map_err(Failure::Kernel)?;
            self.seconds += since(started);
            lp.add_phi(n, phi);
            observer.sample(&Sample::Phi {
                step: n,
                t: sys.time(),
                phi,
            })?;
        }
        Ok(())
    }

    fn saved_state(&self) -> Result<Vec<u8>, Failure> {
        Ok(Vec::new())
    }
}

/// The 1D observation: the meter at every step of its window, the L spacing at each sample
/// step (both only with two or more L particles).
struct Line<const L: usize> {
    meter: AgglutinationMeter<L>,
    large: usize,
    seconds: f64,
    /// Whether the meter has seen the run's first state (the kernel's 1D driver samples
    /// every later one as it steps).
    sampled_first: bool,
}

impl<const L: usize> Observation<1> for Line<L> {
    fn observe<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &mut System<1, N, G, P>,
        lp: &mut RunLoop,
        observer: &mut dyn Observer,
        n: u64,
    ) -> Result<(), Failure> {
        if self.large < 2 {
            return Ok(());
        }
        if !self.sampled_first {
            let started = Instant::now();
            self.meter.sample(&*sys).map_err(Failure::Kernel)?;
            self.seconds += since(started);
            self.sampled_first = true;
        }
        if lp.is_sample(n) {
            let started = Instant::now();
            let spacing = sys.large_spacing().map_err(Failure::Kernel)?;
            self.seconds += since(started);
            observer.sample(&Sample::Line {
                step: n,
                t: sys.time(),
                span: spacing * (self.large - 1) as f64,
                spacing,
                x_ave: self.meter.mean_spacing(),
            })?;
        }
        Ok(())
    }

    fn saved_state(&self) -> Result<Vec<u8>, Failure> {
        let mut state = vec![0; self.meter.encoded_size()];
        self.meter.encode(&mut state).map_err(Failure::Kernel)?;
        Ok(state)
    }

    fn advance<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &mut System<1, N, G, P>,
        steps: u64,
        clock: &mut impl Clock,
    ) -> Result<(), Error> {
        if self.large < 2 {
            return sys.step_timed(steps, clock);
        }
        // The kernel's 1D driver: the meter samples every step in the fused loop.
        sys.step_with_meter(steps, &mut self.meter, clock)
    }
}

/// The run loop both dimensions share: the observations and snapshots of each event step,
/// progress, checkpoints when due, and the steps in between. Returns the final step.
#[allow(clippy::too_many_arguments)]
fn drive<const D: usize, const N: usize, const G: usize, const P: usize>(
    sys: &mut System<D, N, G, P>,
    lp: &mut RunLoop,
    run: &Run<'_>,
    observer: &mut dyn Observer,
    report: Option<PlacementReport>,
    start: Instant,
    what: &mut impl Observation<D>,
    timing: &mut Timing,
) -> Result<u64, Failure> {
    let mut n = sys.step_count();
    // A continued run has made the observations of its first step already.
    let mut observe = run.from.is_none();
    let mut output = Timed {
        inner: observer,
        seconds: 0.0,
    };
    let clock = || since(start);
    let result = loop {
        if observe {
            what.observe(sys, lp, &mut output, n)?;
            let snapshot = lp.take_snapshot(n);
            let dump = lp.is_dump(n);
            if snapshot || dump {
                let started = Instant::now();
                let particles = particles_of(&*sys);
                if snapshot {
                    output.inner.snapshot(sys.time(), &particles)?;
                }
                if dump {
                    output.inner.dump(n, sys.time(), &particles)?;
                }
                output.seconds += since(started);
            }
        }
        observe = true;
        output.inner.progress(n, lp.end);
        if n >= lp.end {
            break Ok(n);
        }
        if output.inner.checkpoint_due(n) {
            let started = Instant::now();
            let saved = save(&*sys, what.saved_state()?, lp, run, report, start)?;
            output.inner.checkpoint(&saved)?;
            timing.checkpoint_s += since(started);
        }
        let next = lp.next_event(n);
        let mut stopwatch = Stopwatch::start(clock, &mut timing.phases);
        what.advance(sys, next - n, &mut stopwatch)
            .map_err(Failure::Kernel)?;
        n = next;
    };
    timing.output_s += output.seconds;
    result
}

/// The observer's samples, timed (the output they write: CSV lines).
struct Timed<'a> {
    inner: &'a mut dyn Observer,
    seconds: f64,
}

impl Observer for Timed<'_> {
    fn sample(&mut self, sample: &Sample) -> Result<(), Failure> {
        let started = Instant::now();
        let result = self.inner.sample(sample);
        self.seconds += since(started);
        result
    }
}

fn run_2d<const N: usize, const G: usize, const P: usize>(
    run: Run<'_>,
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    let start = Instant::now();
    let setup = run.setup;
    let mut sys = zeroed_system::<2, N, G, P>();
    let mut lp = run.run_loop()?;
    let mut timing = Timing::default();
    let report = match (run.from, run.plan.initial) {
        (Some(saved), _) => {
            restore(&mut *sys, &run, saved)?;
            lp.resume(saved)?;
            saved.placement
        }
        (None, Some(initial)) => {
            load(&mut *sys, run.params, initial)?;
            observer.placed(run.counts, None);
            None
        }
        (None, None) => {
            let report = sys
                .init_random(
                    run.params,
                    run.counts,
                    setup.seed,
                    &setup.settings().placement,
                )
                .map_err(Failure::Kernel)?;
            observer.placed(run.counts, Some(&report));
            Some(report)
        }
    };
    timing.placement_s = since(start);
    observer.start(run.from)?;
    let mut phi = Phi {
        m: setup.cells,
        seconds: 0.0,
    };
    let n = drive(
        &mut *sys,
        &mut lp,
        &run,
        observer,
        report,
        start,
        &mut phi,
        &mut timing,
    )?;
    timing.phi_s = phi.seconds;
    timing.wall_s = since(start);
    Ok(Outcome {
        counts: run.counts,
        placement: report,
        steps: n,
        state_hash: sys.state_hash(),
        phi_av: (lp.phi_count > 0).then(|| lp.phi_sum / lp.phi_count as f64),
        phi_av_samples: lp.phi_count,
        phi_final: lp.phi_last,
        x_ave: None,
        msd: None,
        window_samples: 0,
        counters: combined(sys.counters(), run.from),
        wall_time_s: wall_time(run.from, start),
        timing,
    })
}

fn run_1d<const N: usize, const G: usize, const P: usize, const L: usize>(
    run: Run<'_>,
    observer: &mut dyn Observer,
) -> Result<Outcome, Failure> {
    let start = Instant::now();
    let setup = run.setup;
    let counts = run.counts;
    let mut sys = zeroed_system::<1, N, G, P>();
    let mut lp = run.run_loop()?;
    let mut timing = Timing::default();
    let meter = match run.from {
        Some(saved) => {
            restore(&mut *sys, &run, saved)?;
            lp.resume(saved)?;
            AgglutinationMeter::<L>::decode(&saved.meter)
                .map_err(|e| refused(format!("1D meter: {e}")))?
        }
        None => {
            match run.plan.initial {
                Some(initial) => load(&mut *sys, run.params, initial)?,
                None => sys
                    .init_block(run.params, counts)
                    .map_err(Failure::Kernel)?,
            }
            observer.placed(counts, None);
            let settings = setup.settings();
            AgglutinationMeter::<L>::new(settings.meter_start, settings.meter_end, setup.dt)
                .map_err(Failure::Kernel)?
        }
    };
    timing.placement_s = since(start);
    observer.start(run.from)?;
    let mut line = Line {
        meter,
        large: counts.large,
        seconds: 0.0,
        sampled_first: run.from.is_some(),
    };
    let n = drive(
        &mut *sys,
        &mut lp,
        &run,
        observer,
        None,
        start,
        &mut line,
        &mut timing,
    )?;
    // The samples' own time (the L spacing, the first state) beside the driver's.
    timing.meter_s = line.seconds;
    timing.wall_s = since(start);
    let meter = line.meter;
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
        counters: combined(sys.counters(), run.from),
        wall_time_s: wall_time(run.from, start),
        timing,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny_2d() -> Setup {
        let mut s = Setup::paper(2);
        s.w = 8.0;
        s.cells = 8;
        s.t_end = 0.3;
        s
    }

    fn tiny_1d() -> Setup {
        let mut s = Setup::paper(1);
        s.n_l = Some(5);
        s.n_s = Some(8);
        s.t_end = 0.3;
        s.tau = 0.15;
        s
    }

    /// Step counts from a fixed SplitMix64 stream, in 1..=max.
    fn chunks(mut seed: u64, total: u64, max: u64) -> Vec<u64> {
        let mut out = Vec::new();
        let mut left = total;
        while left > 0 {
            seed = seed.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = seed;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            let k = (z ^ (z >> 31)) % max + 1;
            let k = k.min(left);
            out.push(k);
            left -= k;
        }
        out
    }

    /// One call, random chunks, and random chunks with a snapshot and restore into a new
    /// system half way: the same bits. The claim checkpoints rest on.
    fn check_split<const D: usize, const N: usize, const G: usize, const P: usize>(
        init: impl Fn(&mut System<D, N, G, P>),
        total: u64,
    ) {
        let mut whole = zeroed_system::<D, N, G, P>();
        init(&mut whole);
        whole.step(total).unwrap();
        for seed in [1, 2, 3] {
            let mut sys = zeroed_system::<D, N, G, P>();
            init(&mut sys);
            let plan = chunks(seed, total, 700);
            let half = plan.len() / 2;
            for (i, k) in plan.into_iter().enumerate() {
                if i == half {
                    let mut buf = vec![0; sys.snapshot_size()];
                    sys.write_snapshot(&mut buf).unwrap();
                    sys = zeroed_system::<D, N, G, P>();
                    sys.restore_snapshot(&buf).unwrap();
                }
                sys.step(k).unwrap();
            }
            assert_eq!(sys.step_count(), total);
            assert_eq!(sys.state_hash(), whole.state_hash(), "chunk seed {seed}");
            assert_eq!(sys.forces(), whole.forces());
        }
    }

    #[test]
    fn stepping_does_not_depend_on_how_the_steps_are_split() {
        let s2 = tiny_2d();
        let p2 = s2.params().unwrap();
        let c2 = s2.counts(&p2).unwrap();
        check_split::<2, 8192, 8192, 65536>(
            |sys| {
                sys.init_random(&p2, c2, 1, &shaketray_kernel::PlacementOptions::default())
                    .unwrap();
            },
            3000,
        );
        let s1 = tiny_1d();
        let p1 = s1.params().unwrap();
        let c1 = s1.counts(&p1).unwrap();
        check_split::<1, 256, 256, 2048>(|sys| sys.init_block(&p1, c1).unwrap(), 3000);
    }

    /// Records every observation, and a checkpoint at every boundary.
    #[derive(Default)]
    struct Recorder {
        log: Vec<String>,
        saved: Vec<Saved>,
        save: bool,
    }

    impl Observer for Recorder {
        fn sample(&mut self, s: &Sample) -> Result<(), Failure> {
            self.log.push(match *s {
                Sample::Phi { step, phi, .. } => format!("{step} {:x}", phi.to_bits()),
                Sample::Line {
                    step,
                    spacing,
                    x_ave,
                    ..
                } => format!(
                    "{step} {:x} {:?}",
                    spacing.to_bits(),
                    x_ave.map(f64::to_bits)
                ),
            });
            Ok(())
        }
        fn snapshot(&mut self, t: f64, particles: &[Particle]) -> Result<(), Failure> {
            self.log.push(format!("snapshot {t} {particles:?}"));
            Ok(())
        }
        fn checkpoint_due(&mut self, _step: u64) -> bool {
            self.save
        }
        fn checkpoint(&mut self, saved: &Saved) -> Result<(), Failure> {
            self.saved.push(saved.clone());
            Ok(())
        }
    }

    fn results(o: &Outcome) -> String {
        let c = o.counters;
        format!(
            "{} {:x} {:?} {} {:?} {:?} {:?} {} {} {:x} {:x} {} {} {}",
            o.steps,
            o.state_hash,
            o.phi_av.map(f64::to_bits),
            o.phi_av_samples,
            o.phi_final.map(f64::to_bits),
            o.x_ave.map(f64::to_bits),
            o.msd.map(f64::to_bits),
            o.window_samples,
            c.contacts,
            c.deepest_overlap.to_bits(),
            c.deepest_overlap_seen.to_bits(),
            c.neighbour_builds,
            c.neighbour_fallbacks,
            c.listed_pairs,
        )
    }

    /// Continuing from any checkpoint gives the observations after it and the outcome of
    /// the run that never stopped.
    fn check_resume(setup: &Setup, times: &[f64]) {
        let mut whole = Recorder {
            save: true,
            ..Recorder::default()
        };
        let expected = simulate(setup, times, &mut whole).unwrap();
        assert!(whole.saved.len() > 5, "{} checkpoints", whole.saved.len());
        let total = whole.log.len();
        for saved in &whole.saved {
            let mut rest = Recorder::default();
            let got = simulate_from(setup, times, &mut rest, Some(saved)).unwrap();
            assert_eq!(
                results(&got),
                results(&expected),
                "from step {}",
                saved.step
            );
            assert_eq!(
                rest.log[..],
                whole.log[total - rest.log.len()..],
                "from step {}",
                saved.step
            );
            assert_eq!(got.placement, expected.placement);
        }
    }

    #[test]
    fn a_run_continued_from_any_checkpoint_ends_as_the_whole_run() {
        check_resume(&tiny_2d(), &[0.0, 0.1, 0.3]);
        // 1D: checkpoints at the samples (every 100 steps), before the window [1500, 2000]
        // and inside it, where the kernel's driver samples the meter as it steps.
        let mut s = tiny_1d();
        s.t_end = 0.2;
        s.tau = 0.15;
        s.sample_every = 0.01;
        check_resume(&s, &[0.0, 0.1, 0.2]);
    }

    #[test]
    fn a_checkpoint_of_another_run_is_refused() {
        let mut rec = Recorder {
            save: true,
            ..Recorder::default()
        };
        let setup = tiny_2d();
        simulate(&setup, &[0.1], &mut rec).unwrap();
        let saved = rec.saved[1].clone();
        let mut other = setup.clone();
        other.mu_l = 0.5;
        let e = simulate_from(&other, &[0.1], &mut Recorder::default(), Some(&saved));
        assert!(matches!(e, Err(Failure::Io(m)) if m.contains("other parameters")));
        // Past the snapshot at step 1000 without having taken it.
        let mut late = rec.saved[3].clone();
        assert_eq!((late.step, late.next_snapshot), (1500, 1));
        late.next_snapshot = 0;
        let e = simulate_from(&setup, &[0.1], &mut Recorder::default(), Some(&late));
        assert!(matches!(e, Err(Failure::Io(m)) if m.contains("do not fit")));
    }
}
