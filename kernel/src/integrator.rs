//! The integrator (MODEL.md section 2): velocity Verlet on the fixed-point torus, each step
//! a half kick and drift, the neighbour check, the contact forces (`forces.rs`), and the
//! tray friction with the closing half kick, fused into one pass per step, each half kick
//! ending with the velocity floor (`system::VELOCITY_FLOOR`, an invariant of the stored
//! state). See ARCHITECTURE.md, "One step".

use crate::clock::{Clock, NoClock, Phase};
use crate::error::Error;
use crate::system::{flush_tiny, System};
use crate::torus::{drift_units, Spread, Torus};
use crate::tray::tray_velocity;

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// Advance `steps` steps. On an error the system stops (later calls answer
    /// [`Error::NotReady`]) and the state is that of the failing step, for inspection. A
    /// call that would carry the step count past `u64::MAX` is refused with
    /// [`Error::StepCountOverflow`] before any step, and changes nothing.
    pub fn step(&mut self, steps: u64) -> Result<(), Error> {
        self.step_timed(steps, &mut NoClock)
    }

    /// [`step`](Self::step), telling `clock` where each phase of each step ends (see
    /// [`crate::clock`]). The clock only observes: the result is bit-identical to `step`'s.
    pub fn step_timed<C: Clock>(&mut self, steps: u64, clock: &mut C) -> Result<(), Error> {
        self.run(steps, clock, &mut NoSampler)
    }

    /// The checks of [`step_timed`](Self::step_timed), then `steps` steps with `sampler`
    /// looking at each new state; an error stops the system.
    pub(crate) fn run<C: Clock, S: Sampler<D, N, G, P>>(
        &mut self,
        steps: u64,
        clock: &mut C,
        sampler: &mut S,
    ) -> Result<(), Error> {
        if !self.ready {
            return Err(Error::NotReady);
        }
        if self.step.checked_add(steps).is_none() {
            return Err(Error::StepCountOverflow {
                step: self.step,
                steps,
            });
        }
        if let Err(e) = self.advance(steps, clock, sampler) {
            self.ready = false;
            return Err(e);
        }
        Ok(())
    }

    /// `steps` velocity-Verlet steps: half kick, drift, forces at (r_{n+1}, v_{n+1/2},
    /// t_{n+1}), half kick. The closing half kick of one step and the opening half kick and
    /// drift of the next share one pass over the particles (the same operations in the same
    /// order as two passes, so the same bits). The caller has checked that n + steps fits.
    ///
    /// `sampler` sees each new state as soon as its positions are final (after the drift
    /// and n += 1; the closing half kick changes only velocities, which no sampler reads).
    pub(crate) fn advance<C: Clock, S: Sampler<D, N, G, P>>(
        &mut self,
        steps: u64,
        clock: &mut C,
        sampler: &mut S,
    ) -> Result<(), Error> {
        if steps == 0 {
            return Ok(());
        }
        let (mut moved, mut shrunk) = self.kick_drift::<false>()?;
        clock.lap(Phase::Integration);
        for remaining in (0..steps).rev() {
            self.step += 1;
            sampler.sample(self, clock)?;
            let n = self.len;
            if n > 0 && !self.nbr.covers(&moved, self.torus.unit, &self.pos[..n]) {
                self.rebuild()?;
            }
            self.nbr.near_shrunk(shrunk);
            self.refresh_near();
            clock.lap(Phase::Neighbours);
            self.compute_forces()?;
            clock.lap(Phase::Forces);
            if remaining > 0 {
                (moved, shrunk) = self.kick_drift::<true>()?;
            } else {
                self.close_kick()?;
            }
            clock.lap(Phase::Integration);
        }
        Ok(())
    }

    /// Filter the near list again if pair distances may have shrunk by its margin.
    pub(crate) fn refresh_near(&mut self) {
        if self.nbr.near_is_stale() {
            self.filter_near();
        }
    }

    /// If `CLOSE`, the tray friction of the step just computed (added to its contact forces,
    /// see [`compute_forces`](Self::compute_forces)) and its closing half kick
    /// v += (dt/2) F/m; then the opening half kick and the drift of the next step, leaving
    /// the force array cleared for the next evaluation. Returns the per-axis range of the
    /// particles' fixed-point displacements since the neighbour list was built, and a bound
    /// (cm) on how much any pair distance changed in this drift.
    ///
    /// The loop carries no early exits (so it stays branch-free); a failure is flagged and
    /// the offending particle found afterwards.
    pub(crate) fn kick_drift<const CLOSE: bool>(&mut self) -> Result<(Spread<D>, f64), Error> {
        let n = self.len;
        let dt_per_quantum = self.dt_per_quantum;
        let shift = self.drift_shift;
        let max_move = self.max_move;
        let h = self.half_dt_over_mass;
        let (mu, tray) = self.friction();
        let mut spread = Spread::EMPTY;
        // The box of this step's moves per axis, in quanta, and the sum of their lengths,
        // which stays finite only if every move is finite.
        // (The lower end is kept negated: a max compiles to one instruction, this min not.)
        let mut move_lo_neg = [f64::NEG_INFINITY; D];
        let mut move_hi = [f64::NEG_INFINITY; D];
        let mut total = [0.0; D];
        let (vel, force) = (&mut self.vel[..n], &mut self.force[..n]);
        let (pos, species) = (&mut self.pos[..n], &self.species[..n]);
        let reference = &self.nbr.references()[..n];
        for i in 0..n {
            let s = (species[i] & 1) as usize;
            let h = h[s];
            for a in 0..D {
                let mut va = vel[i][a];
                let mut fa = force[i][a];
                if CLOSE {
                    fa = with_friction(fa, mu[s], va, tray[a]);
                }
                // Used up: the next force evaluation accumulates into a cleared array.
                force[i][a] = 0.0;
                let kick = h * fa;
                if CLOSE {
                    va = flush_tiny(va + kick);
                }
                va = flush_tiny(va + kick);
                vel[i][a] = va;
                let x = va * dt_per_quantum;
                total[a] += libm::fabs(x);
                move_lo_neg[a] = if move_lo_neg[a] > -x {
                    move_lo_neg[a]
                } else {
                    -x
                };
                move_hi[a] = if move_hi[a] > x { move_hi[a] } else { x };
                let q = Torus::shift(pos[i][a], drift_units(x) << shift);
                pos[i][a] = q;
                spread.include(a, Torus::offset(q, reference[i][a]));
            }
        }
        let mut moved_sq = 0.0;
        let mut longest = 0.0f64;
        for a in 0..D {
            longest = longest.max(move_lo_neg[a]).max(move_hi[a]);
            // Rounding moves each particle by at most half a quantum more.
            let width = move_hi[a] + move_lo_neg[a] + 1.0;
            moved_sq += width * width;
        }
        let finite = total.iter().fold(0.0, |t, a| t + a).is_finite();
        if !(finite && longest <= max_move) {
            if CLOSE && self.vel[..n].iter().flatten().any(|v| !v.is_finite()) {
                // The closing kick of the step just computed went wrong.
                return Err(self.non_finite());
            }
            // A longer move could carry a pair through each other between two steps.
            let particle = (0..n)
                .find(|&i| {
                    (0..D).any(|a| !(libm::fabs(self.vel[i][a] * dt_per_quantum) <= max_move))
                })
                .unwrap_or(0);
            return Err(Error::RunawayStep {
                step: self.step.wrapping_add(1),
                particle,
            });
        }
        // No pair distance changed by more than the diagonal of the moves' box.
        Ok((spread, libm::sqrt(moved_sq) * self.quantum_cm))
    }

    /// The tray friction and the closing half kick of the last step of a call.
    pub(crate) fn close_kick(&mut self) -> Result<(), Error> {
        let n = self.len;
        let h = self.half_dt_over_mass;
        let (mu, tray) = self.friction();
        let mut finite = true;
        let (vel, force, species) = (&mut self.vel[..n], &mut self.force[..n], &self.species[..n]);
        for i in 0..n {
            let s = (species[i] & 1) as usize;
            for a in 0..D {
                let fa = with_friction(force[i][a], mu[s], vel[i][a], tray[a]);
                force[i][a] = fa;
                let va = flush_tiny(vel[i][a] + h[s] * fa);
                vel[i][a] = va;
                finite &= va.is_finite();
            }
        }
        if !finite {
            return Err(self.non_finite());
        }
        Ok(())
    }

    /// Add the tray friction of Eq. 2, -mu_i (v_i - v_tray), to the contact forces (the
    /// pass the integrator otherwise shares with the closing half kick).
    pub(crate) fn add_friction(&mut self) {
        let n = self.len;
        let (mu, tray) = self.friction();
        let (vel, force, species) = (&self.vel[..n], &mut self.force[..n], &self.species[..n]);
        for i in 0..n {
            let s = (species[i] & 1) as usize;
            for a in 0..D {
                force[i][a] = with_friction(force[i][a], mu[s], vel[i][a], tray[a]);
            }
        }
    }

    /// The tray friction coefficients mu_L, mu_S and the tray velocity at the current step.
    #[inline(always)]
    pub(crate) fn friction(&self) -> ([f64; 2], [f64; D]) {
        let p = &self.params;
        let mut tray = [0.0; D];
        tray[0] = tray_velocity(p.amplitude, p.frequency, p.dt, self.step);
        (
            [p.species[0].tray_friction, p.species[1].tray_friction],
            tray,
        )
    }

    /// The error for a step whose half kick left a non-finite velocity: the first such
    /// particle.
    pub(crate) fn non_finite(&self) -> Error {
        let particle = (0..self.len)
            .find(|&i| !self.vel[i].iter().all(|v| v.is_finite()))
            .unwrap_or(0);
        Error::NonFinite {
            step: self.step,
            particle,
        }
    }
}

/// What looks at each new state inside the integrator's loop (the 1D meter), reading only
/// positions, species and the step count.
pub(crate) trait Sampler<const D: usize, const N: usize, const G: usize, const P: usize> {
    /// Look at `sys` after a step; the time it takes is [`Phase::Sampling`].
    fn sample<C: Clock>(&mut self, sys: &System<D, N, G, P>, clock: &mut C) -> Result<(), Error>;
}

/// The sampler of a plain step: nothing, at no cost.
pub(crate) struct NoSampler;

impl<const D: usize, const N: usize, const G: usize, const P: usize> Sampler<D, N, G, P>
    for NoSampler
{
    #[inline(always)]
    fn sample<C: Clock>(&mut self, _: &System<D, N, G, P>, _: &mut C) -> Result<(), Error> {
        Ok(())
    }
}

/// Eq. 2's tray friction added to the contact force `f` along one axis:
/// f - mu (v - v_tray). The one definition the three passes that add it share.
#[inline(always)]
fn with_friction(f: f64, mu: f64, v: f64, tray: f64) -> f64 {
    f - mu * (v - tray)
}
