//! The run loop shared by `run`, `sweep` and `paper`: build the system, step it in chunks
//! from one event step to the next (a sample, a snapshot, a dump frame, the end), and hand
//! out what happens as [`Event`]s ([`events`]). Data flows one way: a front
//! end describes the run ([`Plan`], the [`Saved`] state of a checkpoint) and consumes the
//! events in order; it never calls back into the loop.
//!
//! The loop's whole state between chunks is the system, the meter and the
//! [`RunLoop`] accumulators, so a checkpoint ([`Saved`]) is a kernel snapshot, the meter's
//! saved state and those few numbers. When the plan's checkpoint schedule says one is due (or
//! a signal asks the run to stop), the loop hands one out at an event step, after that
//! step's observations; [`events`] continues from it bit-exactly. Checkpoints never move the chunk
//! boundaries (and stepping gives the same bits however the steps are split, which the
//! tests below check).
//!
//! The loop also times itself ([`Timing`]): the kernel's phases through its clock hook, and
//! the front end's share as the time between handing out an event and being asked for the
//! next one (after a sample, snapshot or dump: output; after a checkpoint: checkpoint).

use std::collections::VecDeque;
use std::time::Instant;

use shaketray_kernel::tiers::{FLAT_2D, HUGE_1D, HUGE_2D, LINE_1D, MAX_PARTICLES, METER_CAPACITY};
use shaketray_kernel::{Counters, Counts, Error, Params, PlacementReport, Stopwatch, System, Tier};

use crate::events::{Event, Outcome, Particle, Plan, Saved, Timing};
use crate::failure::Failure;
use crate::schedule::{CheckpointClock, RunLoop};
use crate::setup::Setup;
use crate::systems::{particles_of, since, LineRun, Model, Run, Start, TrayRun};

/// The events of a run, in order (see [`Event`]). It ends after [`Event::Finished`],
/// after [`Event::Stopped`], or after the first error.
pub struct Events(Box<dyn Iterator<Item = Result<Event, Failure>>>);

impl Iterator for Events {
    type Item = Result<Event, Failure>;

    fn next(&mut self) -> Option<Self::Item> {
        self.0.next()
    }
}

/// Make the run of `setup` and `plan`, continuing from `from` (a checkpoint of the same
/// setup and plan) if given: the system is built, placed or restored and checked here, so
/// an error comes before any event. Its events follow from the iterator.
pub fn events(setup: &Setup, plan: &Plan<'_>, from: Option<&Saved>) -> Result<Events, Failure> {
    let start = Instant::now();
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
        Tier::Flat2D => driven::<
            TrayRun<{ FLAT_2D.particles }, { FLAT_2D.cells }, { FLAT_2D.pairs }>,
        >(start, &run),
        Tier::Huge2D => driven::<
            TrayRun<{ HUGE_2D.particles }, { HUGE_2D.cells }, { HUGE_2D.pairs }>,
        >(start, &run),
        Tier::Line1D => driven::<
            LineRun<{ LINE_1D.particles }, { LINE_1D.cells }, { LINE_1D.pairs }, METER_CAPACITY>,
        >(start, &run),
        Tier::Huge1D => driven::<
            LineRun<{ HUGE_1D.particles }, { HUGE_1D.cells }, { HUGE_1D.pairs }, METER_CAPACITY>,
        >(start, &run),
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

/// The events of `run` on the model `M`.
fn driven<M: Model + 'static>(start: Instant, run: &Run<'_>) -> Result<Events, Failure> {
    let mut lp = run.run_loop()?;
    let (model, how) = M::start(run, &mut lp)?;
    Ok(Events(Box::new(Driver::new(model, lp, run, how, start))))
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
        let mut sys = System::<D, N, G, P>::new_boxed();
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

/// What the segments before this one (up to the checkpoint it continues) add to its
/// counters and wall time.
#[derive(Clone, Copy)]
struct Earlier {
    neighbour_builds: u64,
    neighbour_fallbacks: u64,
    deepest_overlap_seen: f64,
    wall_time_s: f64,
}

impl Earlier {
    fn of(from: Option<&Saved>) -> Earlier {
        match from {
            Some(s) => Earlier {
                neighbour_builds: s.neighbour_builds,
                neighbour_fallbacks: s.neighbour_fallbacks,
                deepest_overlap_seen: s.deepest_overlap_seen,
                wall_time_s: s.wall_time_s,
            },
            None => Earlier {
                neighbour_builds: 0,
                neighbour_fallbacks: 0,
                deepest_overlap_seen: 0.0,
                wall_time_s: 0.0,
            },
        }
    }

    /// The kernel's counters of this segment on top of those of the segments before.
    fn counters(&self, c: Counters) -> Counters {
        Counters {
            neighbour_builds: self.neighbour_builds + c.neighbour_builds,
            neighbour_fallbacks: self.neighbour_fallbacks + c.neighbour_fallbacks,
            deepest_overlap_seen: c.deepest_overlap_seen.max(self.deepest_overlap_seen),
            ..c
        }
    }
}

/// Where the loop stands at its event step `n`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Stage {
    /// Make the step's observations (not on the first step of a continued run: the run
    /// it continues made them).
    Observe {
        repeat: bool,
    },
    /// The end, a checkpoint, or on.
    Decide,
    /// The front end has saved the checkpoint handed out: stop, or on.
    Saved,
    /// Step to the next event step.
    Advance,
    Done,
}

/// Whose time the front end spends after an event.
#[derive(Clone, Copy)]
enum Spent {
    Output,
    Checkpoint,
}

/// The run loop over one dimension's model, as an iterator of events.
struct Driver<M> {
    model: M,
    lp: RunLoop,
    n: u64,
    stage: Stage,
    /// The events of this step not handed out yet.
    queue: VecDeque<Event>,
    counts: Counts,
    placement: Option<PlacementReport>,
    earlier: Earlier,
    clock: CheckpointClock,
    stop: fn() -> Option<i32>,
    start: Instant,
    timing: Timing,
    /// The last event handed out whose consumer's time is counted, and when.
    handed: Option<(Spent, Instant)>,
}

impl<M: Model> Driver<M> {
    fn new(model: M, lp: RunLoop, run: &Run<'_>, how: Start, start: Instant) -> Self {
        let n = model.step_count();
        let mut queue = VecDeque::new();
        let placement = match how {
            Start::Resumed => run.from.and_then(|s| s.placement),
            Start::Placed(report) => {
                queue.push_back(Event::Placed {
                    counts: run.counts,
                    report,
                });
                report
            }
        };
        let timing = Timing {
            placement_s: since(start),
            ..Timing::default()
        };
        Driver {
            model,
            lp,
            n,
            stage: Stage::Observe {
                repeat: run.from.is_some(),
            },
            queue,
            counts: run.counts,
            placement,
            earlier: Earlier::of(run.from),
            clock: CheckpointClock::new(&run.plan.checkpoints, n, start),
            stop: run.plan.checkpoints.stop,
            start,
            timing,
            handed: None,
        }
    }

    /// Move on by one stage, queueing its events.
    fn turn(&mut self) -> Result<(), Failure> {
        let n = self.n;
        match self.stage {
            Stage::Observe { repeat } => {
                if !repeat {
                    self.observe()?;
                }
                self.queue.push_back(Event::Progress {
                    step: n,
                    end: self.lp.end,
                });
                self.stage = Stage::Decide;
            }
            Stage::Decide => {
                if n >= self.lp.end {
                    let outcome = self.outcome();
                    self.queue.push_back(Event::Finished(Box::new(outcome)));
                    self.stage = Stage::Done;
                } else if self.clock.due(n, (self.stop)().is_some()) {
                    let started = Instant::now();
                    let saved = self.save()?;
                    self.timing.checkpoint_s += since(started);
                    self.queue.push_back(Event::Checkpoint(Box::new(saved)));
                    self.stage = Stage::Saved;
                } else {
                    self.stage = Stage::Advance;
                }
            }
            Stage::Saved => {
                self.clock.saved(n);
                self.stage = match (self.stop)() {
                    Some(signal) => {
                        self.queue.push_back(Event::Stopped { signal, step: n });
                        Stage::Done
                    }
                    None => Stage::Advance,
                };
            }
            Stage::Advance => {
                let next = self.lp.next_event(n);
                let start = self.start;
                let mut stopwatch = Stopwatch::start(|| since(start), &mut self.timing.phases);
                self.model.advance(next - n, &mut stopwatch)?;
                self.n = next;
                self.stage = Stage::Observe { repeat: false };
            }
            Stage::Done => {}
        }
        Ok(())
    }

    /// The observations of this step: its sample, then its snapshot, then its dump frame.
    fn observe(&mut self) -> Result<(), Failure> {
        let n = self.n;
        if let Some(sample) = self.model.observe(&mut self.lp, n, &mut self.timing)? {
            self.queue.push_back(Event::Sample(sample));
        }
        let snapshot = self.lp.take_snapshot(n);
        let dump = self.lp.is_dump(n);
        if snapshot || dump {
            let started = Instant::now();
            let t = self.model.time();
            let particles = self.model.particles();
            match (snapshot, dump) {
                (true, true) => {
                    self.queue.push_back(Event::Snapshot {
                        t,
                        particles: particles.clone(),
                    });
                    self.queue.push_back(Event::Dump {
                        step: n,
                        t,
                        particles,
                    });
                }
                (true, false) => self.queue.push_back(Event::Snapshot { t, particles }),
                _ => self.queue.push_back(Event::Dump {
                    step: n,
                    t,
                    particles,
                }),
            }
            self.timing.output_s += since(started);
        }
        Ok(())
    }

    fn wall_time(&self) -> f64 {
        self.earlier.wall_time_s + since(self.start)
    }

    /// The loop's state at this step, after its observations.
    fn save(&self) -> Result<Saved, Failure> {
        let [system, meter, neighbours] = self.model.save()?;
        let c = self.earlier.counters(self.model.counters());
        let lp = &self.lp;
        Ok(Saved {
            step: self.model.step_count(),
            system,
            meter,
            neighbours,
            next_snapshot: lp.next_snapshot,
            phi_sum: lp.phi_sum,
            phi_count: lp.phi_count,
            phi_last: lp.phi_last,
            placement: self.placement,
            neighbour_builds: c.neighbour_builds,
            neighbour_fallbacks: c.neighbour_fallbacks,
            deepest_overlap_seen: c.deepest_overlap_seen,
            wall_time_s: self.wall_time(),
        })
    }

    fn outcome(&mut self) -> Outcome {
        self.timing.wall_s = since(self.start);
        let lp = &self.lp;
        let (x_ave, msd, window_samples) = self.model.window();
        Outcome {
            counts: self.counts,
            placement: self.placement,
            steps: self.n,
            state_hash: self.model.state_hash(),
            phi_av: (lp.phi_count > 0).then(|| lp.phi_sum / lp.phi_count as f64),
            phi_av_samples: lp.phi_count,
            phi_final: lp.phi_last,
            x_ave,
            msd,
            window_samples,
            counters: self.earlier.counters(self.model.counters()),
            wall_time_s: self.wall_time(),
            timing: self.timing,
        }
    }
}

impl<M: Model> Iterator for Driver<M> {
    type Item = Result<Event, Failure>;

    fn next(&mut self) -> Option<Self::Item> {
        if let Some((spent, at)) = self.handed.take() {
            let seconds = since(at);
            match spent {
                Spent::Output => self.timing.output_s += seconds,
                Spent::Checkpoint => self.timing.checkpoint_s += seconds,
            }
        }
        while self.queue.is_empty() {
            if self.stage == Stage::Done {
                return None;
            }
            if let Err(e) = self.turn() {
                self.stage = Stage::Done;
                return Some(Err(e));
            }
        }
        let event = self.queue.pop_front()?;
        self.handed = match event {
            Event::Sample(_) | Event::Snapshot { .. } | Event::Dump { .. } => {
                Some((Spent::Output, Instant::now()))
            }
            Event::Checkpoint(_) => Some((Spent::Checkpoint, Instant::now())),
            _ => None,
        };
        Some(Ok(event))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::{Sample, Schedule};
    use shaketray_kernel::System;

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
        let mut whole = System::<D, N, G, P>::new_boxed();
        init(&mut whole);
        whole.step(total).unwrap();
        for seed in [1, 2, 3] {
            let mut sys = System::<D, N, G, P>::new_boxed();
            init(&mut sys);
            let plan = chunks(seed, total, 700);
            let half = plan.len() / 2;
            for (i, k) in plan.into_iter().enumerate() {
                if i == half {
                    let mut buf = vec![0; sys.snapshot_size()];
                    sys.write_snapshot(&mut buf).unwrap();
                    sys = System::<D, N, G, P>::new_boxed();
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

    /// A plan with these snapshot times, a dump frame every 700 steps and `checkpoints`.
    fn plan(times: &[f64], checkpoints: Schedule) -> Plan<'_> {
        Plan {
            snapshot_times: times,
            dump_every: Some(700),
            checkpoints,
            ..Plan::default()
        }
    }

    /// A checkpoint at every event step but the first.
    fn every_step() -> Schedule {
        Schedule {
            every_steps: Some(1),
            ..Schedule::default()
        }
    }

    /// What a run hands out: every event but the checkpoints as a line of text (floats as
    /// bits), the checkpoints, and the outcome if it finished.
    struct Record {
        log: Vec<String>,
        saved: Vec<Saved>,
        outcome: Option<Outcome>,
        stopped: Option<(i32, u64)>,
    }

    fn record(setup: &Setup, plan: &Plan<'_>, from: Option<&Saved>) -> Result<Record, Failure> {
        let mut r = Record {
            log: Vec::new(),
            saved: Vec::new(),
            outcome: None,
            stopped: None,
        };
        for event in events(setup, plan, from)? {
            assert!(
                r.outcome.is_none() && r.stopped.is_none(),
                "an event after the last"
            );
            match event? {
                Event::Placed { counts, report } => {
                    r.log.push(format!("placed {counts:?} {report:?}"))
                }
                Event::Sample(Sample::Phi { step, phi, .. }) => {
                    r.log.push(format!("{step} {:x}", phi.to_bits()))
                }
                Event::Sample(Sample::Line {
                    step,
                    spacing,
                    x_ave,
                    ..
                }) => r.log.push(format!(
                    "{step} {:x} {:?}",
                    spacing.to_bits(),
                    x_ave.map(f64::to_bits)
                )),
                Event::Snapshot { t, particles } => {
                    r.log.push(format!("snapshot {t} {particles:?}"))
                }
                Event::Dump {
                    step, particles, ..
                } => r.log.push(format!("dump {step} {particles:?}")),
                Event::Progress { step, end } => r.log.push(format!("progress {step}/{end}")),
                Event::Checkpoint(saved) => r.saved.push(*saved),
                Event::Stopped { signal, step } => r.stopped = Some((signal, step)),
                Event::Finished(outcome) => r.outcome = Some(*outcome),
            }
        }
        Ok(r)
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

    /// Continuing from any checkpoint hands out the events after it (from its step's
    /// progress on) and ends with the outcome of the run that never stopped.
    fn check_resume(setup: &Setup, times: &[f64]) {
        let whole = record(setup, &plan(times, every_step()), None).unwrap();
        let expected = whole.outcome.as_ref().expect("finished");
        assert!(whole.saved.len() >= 5, "{} checkpoints", whole.saved.len());
        for saved in &whole.saved {
            let rest = record(setup, &plan(times, Schedule::default()), Some(saved)).unwrap();
            let got = rest.outcome.as_ref().expect("finished");
            assert_eq!(results(got), results(expected), "from step {}", saved.step);
            let tail = &whole.log[whole.log.len() - rest.log.len()..];
            assert_eq!(rest.log[..], *tail, "from step {}", saved.step);
            assert_eq!(
                rest.log[0],
                format!("progress {}/{}", saved.step, setup.end_step())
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

    /// A stop asked for before the first step: a checkpoint of step 0, then the stop, then
    /// nothing; the run continued from that checkpoint is the whole run.
    #[test]
    fn a_stop_hands_out_a_checkpoint_then_ends() {
        fn sigterm() -> Option<i32> {
            Some(15)
        }
        let setup = tiny_2d();
        let times = [0.1];
        let stopping = Schedule {
            stop: sigterm,
            ..Schedule::default()
        };
        let stopped = record(&setup, &plan(&times, stopping), None).unwrap();
        assert_eq!(stopped.stopped, Some((15, 0)));
        assert!(stopped.outcome.is_none());
        assert_eq!(stopped.saved.len(), 1);
        assert_eq!(stopped.log.last().unwrap(), "progress 0/3000");
        let whole = record(&setup, &plan(&times, Schedule::default()), None).unwrap();
        let rest = record(
            &setup,
            &plan(&times, Schedule::default()),
            Some(&stopped.saved[0]),
        )
        .unwrap();
        assert_eq!(
            results(rest.outcome.as_ref().unwrap()),
            results(whole.outcome.as_ref().unwrap())
        );
        assert_eq!([&stopped.log[..], &rest.log[1..]].concat(), whole.log);
    }

    #[test]
    fn a_checkpoint_of_another_run_is_refused() {
        let setup = tiny_2d();
        let times = [0.1];
        let whole = record(&setup, &plan(&times, every_step()), None).unwrap();
        let saved = whole.saved[1].clone();
        let mut other = setup.clone();
        other.mu_l = 0.5;
        let e = record(&other, &plan(&times, Schedule::default()), Some(&saved));
        assert!(matches!(e, Err(Failure::Io(m)) if m.contains("other parameters")));
        // Past the snapshot at step 1000 without having taken it.
        let mut late = whole.saved.iter().find(|s| s.step == 1500).unwrap().clone();
        assert_eq!(late.next_snapshot, 1);
        late.next_snapshot = 0;
        let e = record(&setup, &plan(&times, Schedule::default()), Some(&late));
        assert!(matches!(e, Err(Failure::Io(m)) if m.contains("do not fit")));
    }
}
