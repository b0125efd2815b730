//! Where a step's time goes, without a clock in the kernel: the integrator tells a
//! [`Clock`] when each phase of a step ends, and the caller's clock decides what that costs.
//!
//! [`System::step`](crate::System::step) passes [`NoClock`], whose `lap` is empty and
//! compiles away, so the plain step runs the same instructions as before and gives the same
//! bits. A front end with a time source (the C ABI, the CLI) passes a [`Stopwatch`] over
//! its own `now()` and reads the [`PhaseTimes`] it adds up, like Box2D's `b2Profile` or
//! LAMMPS's end-of-run breakdown. A clock only observes: no result depends on it.

/// The phases of a step (ARCHITECTURE.md, "One step").
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    /// The half kicks, the drift and the tray friction (steps 1, 2 and 6).
    Integration,
    /// The neighbour check, list builds and near-list filtering (steps 3 and 4).
    Neighbours,
    /// The contact forces of the near pairs (step 5).
    Forces,
    /// The 1D agglutination meter's sample of each new state
    /// ([`System::step_with_meter`](crate::System::step_with_meter)).
    Sampling,
}

/// Told by the integrator at the end of each phase; the time since the previous call (or
/// since the caller started the clock) belongs to `phase`.
pub trait Clock {
    fn lap(&mut self, phase: Phase);
}

/// The clock of [`System::step`](crate::System::step): measures nothing, costs nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct NoClock;

impl Clock for NoClock {
    #[inline(always)]
    fn lap(&mut self, _: Phase) {}
}

/// Seconds spent in each [`Phase`], summed over the steps a [`Stopwatch`] timed.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    pub integration: f64,
    pub neighbours: f64,
    pub forces: f64,
    pub sampling: f64,
}

impl PhaseTimes {
    /// The sum of the phases, s.
    pub fn total(&self) -> f64 {
        self.integration + self.neighbours + self.forces + self.sampling
    }
}

/// A [`Clock`] over a caller's time source `now` (seconds, monotonic), adding each lap to
/// `times`. It starts when made.
#[derive(Debug)]
pub struct Stopwatch<'a, F: FnMut() -> f64> {
    now: F,
    last: f64,
    times: &'a mut PhaseTimes,
}

impl<'a, F: FnMut() -> f64> Stopwatch<'a, F> {
    pub fn start(mut now: F, times: &'a mut PhaseTimes) -> Self {
        let last = now();
        Stopwatch { now, last, times }
    }
}

impl<F: FnMut() -> f64> Clock for Stopwatch<'_, F> {
    fn lap(&mut self, phase: Phase) {
        let t = (self.now)();
        let spent = t - self.last;
        self.last = t;
        let slot = match phase {
            Phase::Integration => &mut self.times.integration,
            Phase::Neighbours => &mut self.times.neighbours,
            Phase::Forces => &mut self.times.forces,
            Phase::Sampling => &mut self.times.sampling,
        };
        *slot += spent;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stopwatch_gives_each_lap_to_its_phase() {
        let mut t = 0.0;
        let mut times = PhaseTimes::default();
        let mut clock = Stopwatch::start(
            || {
                t += 1.0;
                t
            },
            &mut times,
        );
        clock.lap(Phase::Integration); // 1 -> 2
        clock.lap(Phase::Neighbours); // 2 -> 3
        clock.lap(Phase::Forces); // 3 -> 4
        clock.lap(Phase::Forces); // 4 -> 5
        assert_eq!(
            times,
            PhaseTimes {
                integration: 1.0,
                neighbours: 1.0,
                forces: 2.0,
                sampling: 0.0,
            }
        );
        assert_eq!(times.total(), 4.0);
    }
}
