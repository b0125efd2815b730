//! The 1D agglutination measure x_ave^L (Eq. 8) and its MSD, accumulated step by step over
//! the window [tau, T].

use crate::error::{Error, Field};
use crate::params::Species;
use crate::system::System;

/// Running averages over the window [tau, T] for the 1D system: x_ave^L (Eq. 8) and the MSD.
///
/// Sampled once per step for every step n from round(tau/dt) to round(T/dt) (both ends
/// included), so the integral of Eq. 8 over (T - tau) is the mean of the samples
/// (rectangle rule, error O(dt)).
///
/// **MSD**, as shaketray defines it (the paper does not): with o_i(t) = (x^L_i - x^L_1) mod W
/// the offset of the i-th L particle from the first along the line, c(t) their mean (the L
/// block's centre of mass relative to L_1) and p_i(t) = o_i(t) - c(t), the squared
/// displacement at t is (1/N_L) sum_i (p_i(t) - p_i(tau))^2, and the MSD is its mean over
/// the window: how far the L particles wander relative to the block's centre of mass.
/// It holds at most `L` L particles.
#[derive(Clone, Debug)]
pub struct AgglutinationMeter<const L: usize> {
    start_step: u64,
    end_step: u64,
    samples: u64,
    spacing_sum: f64,
    msd_sum: f64,
    reference: heapless::Vec<f64, L>,
}

impl<const L: usize> AgglutinationMeter<L> {
    /// A meter for the window [tau, end] in seconds, for time step dt.
    pub fn new(tau: f64, end: f64, dt: f64) -> Result<Self, Error> {
        if !(tau.is_finite() && end.is_finite() && tau >= 0.0 && end >= tau && dt > 0.0) {
            return Err(Error::NotPositive {
                field: Field::Window,
                value: end - tau,
            });
        }
        Ok(AgglutinationMeter {
            start_step: libm::round(tau / dt) as u64,
            end_step: libm::round(end / dt) as u64,
            samples: 0,
            spacing_sum: 0.0,
            msd_sum: 0.0,
            reference: heapless::Vec::new(),
        })
    }

    /// Add the current state if its step lies in the window.
    pub fn sample<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
    ) -> Result<(), Error> {
        let n = sys.step_count();
        if n < self.start_step || n > self.end_step {
            return Ok(());
        }
        let spacing = sys.large_spacing()?;
        // Offsets from L_1 and their mean.
        let coords = sys.coordinates();
        let species = sys.species_codes();
        let unit = sys.torus().unit;
        let mut first = None;
        let mut count = 0usize;
        let mut mean = 0.0;
        for (q, &s) in coords.iter().zip(species) {
            if s == Species::Large as u8 {
                let f = *first.get_or_insert(q[0]);
                mean += q[0].wrapping_sub(f) as f64 * unit;
                count += 1;
            }
        }
        if count > L {
            return Err(Error::CapacityExceeded {
                requested: count,
                capacity: L,
            });
        }
        mean /= count as f64;
        let first = first.unwrap_or(0);
        let fill = self.reference.is_empty();
        let mut sq = 0.0;
        let mut k = 0;
        for (q, &s) in coords.iter().zip(species) {
            if s == Species::Large as u8 {
                let p = q[0].wrapping_sub(first) as f64 * unit - mean;
                if fill {
                    // Cannot fail: count <= L was checked.
                    let _ = self.reference.push(p);
                }
                let d = p - self.reference[k];
                sq += d * d;
                k += 1;
            }
        }
        self.samples += 1;
        self.spacing_sum += spacing;
        self.msd_sum += sq / count as f64;
        Ok(())
    }

    /// Samples taken so far.
    pub fn samples(&self) -> u64 {
        self.samples
    }

    /// x_ave^L: the mean of the L spacing over the window so far (None before any sample).
    pub fn mean_spacing(&self) -> Option<f64> {
        (self.samples > 0).then(|| self.spacing_sum / self.samples as f64)
    }

    /// The MSD defined above, cm^2 (None before any sample).
    pub fn msd(&self) -> Option<f64> {
        (self.samples > 0).then(|| self.msd_sum / self.samples as f64)
    }
}
