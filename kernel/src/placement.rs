//! The random initial state (MODEL.md section 4): uniform random positions, then FIRE
//! minimisation of the harmonic overlap energy until every overlap is under the tolerance.
//!
//! Random sequential addition jams near 0.55 total area fraction; relaxing a fully random
//! start reaches the paper's densest grid points (0.85). FIRE is the minimiser of Bitzek et
//! al., PRL 97, 170201 (2006), with unit masses and unit stiffness; every operation is a
//! fixed sequence of IEEE-754 operations, so a seed gives the same state everywhere.

use crate::contact::{contact_force, Contact, PairLaw};
use crate::error::Error;
use crate::params::{Counts, Params, Species, HEXAGONAL_PACKING};
use crate::rng::SplitMix64;
use crate::settings::Settings;
use crate::system::System;
use crate::torus::Spread;
use crate::torus::Torus;

// `PlacementOptions` is one of the run's settings, so it is defined beside `Settings`.
pub use crate::settings::PlacementOptions;

/// What the placement did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlacementReport {
    /// FIRE iterations run.
    pub iterations: u32,
    /// Largest pair overlap left, cm.
    pub max_overlap: f64,
    /// Largest pair overlap left relative to the pair's smaller diameter (what the
    /// tolerance bounds).
    pub max_overlap_fraction: f64,
}

// Inflation schedule: diameters from 92% back to 100% in 20 stages.
const INFLATION_START: f64 = 0.92;
const INFLATION_STAGES: u32 = 20;
const JIGGLE: f64 = 0.5;

// FIRE constants (Bitzek et al. 2006), in units where k = 1 and m = 1.
const FIRE_DT_START: f64 = 0.05;
const FIRE_DT_MAX: f64 = 0.5;
const FIRE_N_MIN: u32 = 5;
const FIRE_F_INC: f64 = 1.1;
const FIRE_F_DEC: f64 = 0.5;
const FIRE_ALPHA_START: f64 = 0.1;
const FIRE_F_ALPHA: f64 = 0.99;

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// Random, non-overlapping (to the tolerance) state at rest, deterministic from `seed`.
    /// In 2D the particles are then numbered in the order of a row-major scan of the box
    /// (rows of cells about one L diameter high, ascending y, then ascending x), so that
    /// neighbours in space are near in memory; in 1D the L particles come first, then the
    /// S particles, each numbered along the line from x = 0.
    ///
    /// A refusal of the arguments (a tolerance that is not positive, parameters that do
    /// not validate, more particles than N, more disc area than the densest packing or more
    /// diameter than the line: [`Error::TooDense`]) changes nothing. A density the
    /// relaxation cannot bring under the tolerance is [`Error::PlacementFailed`]; the
    /// system is then left empty, never overlapping.
    pub fn init_random(
        &mut self,
        params: &Params,
        counts: Counts,
        seed: u64,
        options: &PlacementOptions,
    ) -> Result<PlacementReport, Error> {
        Settings::check_placement(options)?;
        let frac = options.tolerance_fraction;
        self.admit(params, counts.total())?;
        // Refuse at once what no relaxation can reach: more disc area than the hexagonal
        // packing covers (2D), more total diameter than the line (1D).
        let filled = packing_fraction::<D>(params, counts);
        let limit = if D == 1 { 1.0 } else { HEXAGONAL_PACKING };
        if !(filled < limit) {
            return Err(Error::TooDense { filled, limit });
        }
        // Everything is checked: from here on the system is overwritten.
        self.configure(params, counts.total());
        let d_min = libm::fmin(params.species[0].diameter, params.species[1].diameter);
        let mut rng = SplitMix64::new(seed);
        for i in 0..self.len {
            self.species[i] = if i < counts.large {
                Species::Large
            } else {
                Species::Small
            } as u8;
            for a in 0..D {
                self.pos[i][a] = rng.next_u64();
            }
        }
        match self.relax_with_inflation(&mut rng, frac, 0.05 * d_min, options.max_iterations) {
            Ok(report) => {
                for v in self.vel[..self.len].iter_mut() {
                    *v = [0.0; D];
                }
                if D == 2 {
                    let side = libm::floor(params.box_size / self.max_reach) as usize;
                    self.nbr.number_spatially(
                        &mut self.pos[..self.len],
                        &mut self.species[..self.len],
                        side,
                    );
                } else {
                    // L first, then S, each numbered along the line from x = 0: the L order
                    // that x_ave^L (Eq. 8) reads (`large_spacing`). All are at rest, so the
                    // coordinates are the whole state to permute.
                    self.pos[..counts.large].sort_unstable();
                    self.pos[counts.large..self.len].sort_unstable();
                }
                self.start()?;
                Ok(report)
            }
            Err(e) => {
                self.len = 0;
                Err(e)
            }
        }
    }

    /// FIRE on E = sum over touching pairs of overlap^2 / 2, using `vel` and `force` as
    /// the minimiser's velocity and force; no particle moves more than `max_move` (cm) in
    /// one iteration.
    fn relax(
        &mut self,
        scale: f64,
        tolerance: f64,
        max_move: f64,
        max_iterations: u32,
    ) -> Result<PlacementReport, Error> {
        let n = self.len;
        // Overlap-only pair law at diameters scaled by `scale`: unit stiffness, no damping,
        // no depth limit.
        let mut laws = self.laws;
        let mut inv_smaller = [[0.0; 2]; 2];
        for (a, row) in laws.iter_mut().enumerate() {
            for (b, law) in row.iter_mut().enumerate() {
                let (da, db) = (
                    self.params.species[a].diameter,
                    self.params.species[b].diameter,
                );
                inv_smaller[a][b] = 1.0 / (scale * libm::fmin(da, db));
                law.reach *= scale;
                law.reach_sq = law.reach * law.reach;
                law.damping = 0.0;
                law.max_overlap = f64::INFINITY;
            }
        }
        for v in self.vel[..n].iter_mut() {
            *v = [0.0; D];
        }
        let mut dt = FIRE_DT_START;
        let mut alpha = FIRE_ALPHA_START;
        let mut since_negative = 0u32;
        self.nbr.invalidate();
        let mut spread = Spread::EMPTY;
        // Ends by returning: a placement within tolerance, or the failure at the last
        // iteration.
        let mut iteration = 0;
        loop {
            if !self.nbr.covers(&spread, self.torus.unit, &self.pos[..n]) {
                if let Err(particle) = self.nbr.build(
                    &self.pos,
                    &self.species[..n],
                    &self.torus,
                    &laws,
                    self.max_reach,
                    self.skin,
                ) {
                    return Err(Error::Crowded { step: 0, particle });
                }
            }
            let (max_overlap, max_fraction) = self.overlap_forces(&laws, &inv_smaller);
            if max_fraction <= tolerance {
                return Ok(PlacementReport {
                    iterations: iteration,
                    max_overlap,
                    max_overlap_fraction: max_fraction,
                });
            }
            if iteration == max_iterations {
                return Err(Error::PlacementFailed {
                    max_overlap: max_fraction,
                    tolerance,
                    iterations: iteration,
                });
            }
            // FIRE mixing: steer v towards F, then adapt dt and alpha.
            let (mut power, mut v_sq, mut f_sq) = (0.0, 0.0, 0.0);
            for i in 0..n {
                for a in 0..D {
                    power += self.force[i][a] * self.vel[i][a];
                    v_sq += self.vel[i][a] * self.vel[i][a];
                    f_sq += self.force[i][a] * self.force[i][a];
                }
            }
            if power > 0.0 {
                let scale = alpha * libm::sqrt(v_sq) / libm::sqrt(f_sq);
                for i in 0..n {
                    for a in 0..D {
                        self.vel[i][a] = (1.0 - alpha) * self.vel[i][a] + scale * self.force[i][a];
                    }
                }
                since_negative += 1;
                if since_negative > FIRE_N_MIN {
                    dt = libm::fmin(dt * FIRE_F_INC, FIRE_DT_MAX);
                    alpha *= FIRE_F_ALPHA;
                }
            } else {
                since_negative = 0;
                dt *= FIRE_F_DEC;
                alpha = FIRE_ALPHA_START;
                for v in self.vel[..n].iter_mut() {
                    *v = [0.0; D];
                }
            }
            // Semi-implicit Euler, with each move capped at `max_move`.
            spread = Spread::EMPTY;
            for i in 0..n {
                let mut step_sq = 0.0;
                for a in 0..D {
                    self.vel[i][a] += dt * self.force[i][a];
                    step_sq += dt * self.vel[i][a] * dt * self.vel[i][a];
                }
                let shrink = if step_sq > max_move * max_move {
                    max_move / libm::sqrt(step_sq)
                } else {
                    1.0
                };
                for a in 0..D {
                    let q = self.torus.units(dt * self.vel[i][a] * shrink).unwrap_or(0);
                    self.pos[i][a] = Torus::shift(self.pos[i][a], q);
                }
                let off = self.nbr.moved(i, &self.pos[i]);
                for a in 0..D {
                    spread.include(a, off[a]);
                }
            }
            iteration += 1;
        }
    }

    /// Relax the random start; where a direct quench jams above the tolerance (dense,
    /// nearly monodisperse mixtures), shrink the particles and grow them back in small
    /// steps, relaxing at each size: slow growth lets the packing order locally and reach
    /// densities a quench cannot. Where that growth jams too, it is repeated from the
    /// jammed packing, [`PlacementOptions::PASSES`] passes at most, each with a budget of
    /// `max_iterations` (the first pass's includes the direct quench). The report and the
    /// failure count every iteration.
    fn relax_with_inflation(
        &mut self,
        rng: &mut SplitMix64,
        tolerance: f64,
        max_move: f64,
        max_iterations: u32,
    ) -> Result<PlacementReport, Error> {
        let direct = self.relax(1.0, tolerance, max_move, max_iterations / 5);
        let mut spent = match (&direct, iterations(&direct)) {
            (Err(_), Some(n)) => n,
            _ => return direct,
        };
        let mut budget = max_iterations - spent;
        let mut pass = 1;
        loop {
            let result = self.grow(rng, tolerance, max_move, budget);
            let Some(n) = iterations(&result) else {
                return result;
            };
            spent += n;
            if result.is_ok() || pass == PlacementOptions::PASSES {
                return with_iterations(result, spent);
            }
            pass += 1;
            budget = max_iterations;
        }
    }

    /// One pass of the inflation schedule within `budget` iterations: its outcome is that
    /// of the last stage, at full size; the iterations counted are the whole pass's.
    fn grow(
        &mut self,
        rng: &mut SplitMix64,
        tolerance: f64,
        max_move: f64,
        budget: u32,
    ) -> Result<PlacementReport, Error> {
        let mut used = 0;
        let mut stage = 0;
        loop {
            let scale =
                INFLATION_START + (1.0 - INFLATION_START) * stage as f64 / INFLATION_STAGES as f64;
            let stage_budget = if stage == INFLATION_STAGES {
                budget - used
            } else {
                (budget - used) / (INFLATION_STAGES + 1 - stage)
            };
            // Shake: a random kick of up to JIGGLE of the smaller radius unjams the packing.
            let kick = JIGGLE * max_move * 10.0;
            for i in 0..self.len {
                for a in 0..D {
                    let u = rng.next_unit();
                    let q = self.torus.units((2.0 * u - 1.0) * kick).unwrap_or(0);
                    self.pos[i][a] = Torus::shift(self.pos[i][a], q);
                }
            }
            self.nbr.invalidate();
            let result = self.relax(scale, tolerance, max_move, stage_budget);
            let Some(n) = iterations(&result) else {
                return result;
            };
            used += n;
            if stage == INFLATION_STAGES {
                return with_iterations(result, used);
            }
            stage += 1;
        }
    }

    /// Harmonic overlap forces into `force`; returns the largest overlap (cm) and the
    /// largest overlap relative to the pair's smaller diameter.
    fn overlap_forces(
        &mut self,
        laws: &[[PairLaw; 2]; 2],
        inv_smaller: &[[f64; 2]; 2],
    ) -> (f64, f64) {
        let n = self.len;
        for f in self.force[..n].iter_mut() {
            *f = [0.0; D];
        }
        let mut max_overlap = 0.0;
        let mut max_fraction = 0.0;
        for i in 0..n {
            let si = self.species[i] as usize;
            let mut fi = self.force[i];
            for &j in self.nbr.row(i) {
                let j = j as usize;
                let mut dr = [0.0; D];
                for a in 0..D {
                    dr[a] = self.torus.displacement(self.pos[i][a], self.pos[j][a]);
                }
                let sj = self.species[j] as usize;
                let law = &laws[si][sj];
                let push = match contact_force(dr, || [0.0; D], law, 1.0) {
                    Contact::Apart => continue,
                    Contact::Force(f, overlap) => {
                        max_overlap = libm::fmax(max_overlap, overlap);
                        max_fraction = libm::fmax(max_fraction, overlap * inv_smaller[si][sj]);
                        f
                    }
                    // Coincident centres: push apart along x by a fixed, tiny amount.
                    Contact::TooDeep(_) => {
                        max_overlap = f64::INFINITY;
                        max_fraction = f64::INFINITY;
                        let mut f = [0.0; D];
                        f[0] = 1e-3;
                        f
                    }
                };
                for a in 0..D {
                    fi[a] += push[a];
                    self.force[j][a] -= push[a];
                }
            }
            self.force[i] = fi;
        }
        (max_overlap, max_fraction)
    }
}

/// The iterations a relaxation ran, where it ended in a placement or in a placement's
/// failure; None for any other error.
fn iterations(result: &Result<PlacementReport, Error>) -> Option<u32> {
    match result {
        Ok(report) => Some(report.iterations),
        Err(Error::PlacementFailed { iterations, .. }) => Some(*iterations),
        Err(_) => None,
    }
}

/// `result` with `iterations` as the count of iterations it reports.
fn with_iterations(
    result: Result<PlacementReport, Error>,
    iterations: u32,
) -> Result<PlacementReport, Error> {
    match result {
        Ok(report) => Ok(PlacementReport {
            iterations,
            ..report
        }),
        Err(Error::PlacementFailed {
            max_overlap,
            tolerance,
            ..
        }) => Err(Error::PlacementFailed {
            max_overlap,
            tolerance,
            iterations,
        }),
        Err(e) => Err(e),
    }
}

/// Fraction of the box the particles would cover: disc area over W^2 in 2D, total diameter
/// over W in 1D.
fn packing_fraction<const D: usize>(params: &Params, counts: Counts) -> f64 {
    let [l, s] = params.species;
    let w = params.box_size;
    if D == 1 {
        (counts.large as f64 * l.diameter + counts.small as f64 * s.diameter) / w
    } else {
        let disc = |d: f64| 0.25 * core::f64::consts::PI * d * d;
        (counts.large as f64 * disc(l.diameter) + counts.small as f64 * disc(s.diameter)) / (w * w)
    }
}
