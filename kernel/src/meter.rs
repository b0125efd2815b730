//! The 1D agglutination measure x_ave^L (Eq. 8) and its MSD, accumulated step by step over
//! the window [tau, T], and the meter's saved state, so a 1D run can be checkpointed.
//!
//! # Saved state
//!
//! [`AgglutinationMeter::encode`] writes the meter into a caller buffer and
//! [`AgglutinationMeter::decode`] reads it back bit-exactly (no allocation; a meter sampled
//! on after a decode gives the same bits as one that never stopped). Format version 1, all
//! integers and f64 bit patterns little-endian, r the number of L particles in the
//! reference (0 before the first sample):
//!
//! | offset | size | content |
//! |---|---|---|
//! | 0 | 8 | magic `SHKMETER` |
//! | 8 | 4 | format version (u32, 1) |
//! | 12 | 8 | first step of the window, round(tau / dt) (u64) |
//! | 20 | 8 | last step of the window, round(T / dt) (u64) |
//! | 28 | 8 | samples taken (u64) |
//! | 36 | 8 | sum of the L spacings sampled (f64) |
//! | 44 | 8 | sum of the squared displacements sampled (f64) |
//! | 52 | 8 | r (u64) |
//! | 60 | 8 r | the reference offsets p_i(tau), cm (f64) |
//! | end - 8 | 8 | FNV-1a 64 of every byte before it (u64, as in [`crate::snapshot`]) |
//!
//! A decode checks, in this order, and answers the first failure as
//! [`Error::Snapshot`]: length and magic ([`SnapshotError::Truncated`],
//! [`SnapshotError::BadMagic`]), version ([`SnapshotError::Version`]), r against the
//! meter's capacity L ([`SnapshotError::Capacity`]), the exact length, the checksum
//! ([`SnapshotError::Checksum`]), and the contents ([`SnapshotError::Invalid`]: a window
//! that ends before it starts, more samples than the window has steps, non-finite sums or
//! offsets, a reference without samples or samples without one). A meter that follows
//! another number of L particles than the system it samples answers
//! [`SnapshotError::Population`] from [`AgglutinationMeter::sample`];
//! [`AgglutinationMeter::check_continues`] finds that, and a meter saved at another step
//! than the system's, before any sample.

use crate::clock::{Clock, Phase};
use crate::error::{Error, Field, SnapshotError};
use crate::integrator::Sampler;
use crate::params::Species;
use crate::settings::Settings;
use crate::snapshot::{check_seal, open_frame, Writer};
use crate::system::System;

/// Magic of a saved meter state.
pub const METER_MAGIC: &[u8; 8] = b"SHKMETER";
/// Version of the saved meter format.
pub const METER_FORMAT_VERSION: u32 = 1;
/// Bytes before the reference offsets.
const HEADER: usize = 60;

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
#[derive(Clone, Debug, PartialEq)]
pub struct AgglutinationMeter<const L: usize> {
    start_step: u64,
    end_step: u64,
    samples: u64,
    spacing_sum: f64,
    msd_sum: f64,
    reference: heapless::Vec<f64, L>,
}

/// The 1D driver, a line and its meter stepped together: the meter samples each step's
/// state inside the integrator's loop, so the steps keep the fused pass (shared by the
/// closing and the next opening half kick) that stepping one step at a time between samples
/// loses. The C ABI's 1D handles and the CLI's 1D runs both step this way.
impl<const N: usize, const G: usize, const P: usize> System<1, N, G, P> {
    /// [`step_timed`](System::step_timed), `meter` sampling the state after every step
    /// (those outside its window are skipped at once): the same bits, for the system and
    /// the meter, as `step(1)` then `meter.sample(self)` `steps` times. A sample that fails
    /// (a meter of another population, more L particles than it holds, L particles out of
    /// line order) stops the system like a failed step.
    pub fn step_with_meter<C: Clock, const L: usize>(
        &mut self,
        steps: u64,
        meter: &mut AgglutinationMeter<L>,
        clock: &mut C,
    ) -> Result<(), Error> {
        self.run(steps, clock, meter)
    }
}

impl<const N: usize, const G: usize, const P: usize, const L: usize> Sampler<1, N, G, P>
    for AgglutinationMeter<L>
{
    #[inline]
    fn sample<C: Clock>(&mut self, sys: &System<1, N, G, P>, clock: &mut C) -> Result<(), Error> {
        AgglutinationMeter::sample(self, sys)?;
        clock.lap(Phase::Sampling);
        Ok(())
    }
}

impl<const L: usize> AgglutinationMeter<L> {
    /// A meter for the window [tau, end] in seconds, for time step dt.
    pub fn new(tau: f64, end: f64, dt: f64) -> Result<Self, Error> {
        if !dt.is_finite() {
            return Err(Error::NotFinite {
                field: Field::TimeStep,
                value: dt,
            });
        }
        if !(dt > 0.0) {
            return Err(Error::NotPositive {
                field: Field::TimeStep,
                value: dt,
            });
        }
        Settings::check_window(tau, end)?;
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
        if !fill && self.reference.len() != count {
            // Only a decoded meter can disagree with the system it samples.
            return Err(SnapshotError::Population {
                found: self.reference.len() as u64,
                expected: count as u64,
            }
            .into());
        }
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

    /// The window in steps: (round(tau / dt), round(T / dt)), both sampled.
    pub fn window_steps(&self) -> (u64, u64) {
        (self.start_step, self.end_step)
    }

    /// Check that this meter (a decoded one, say) continues `sys` as it stands: it has
    /// taken one sample for each step of its window up to the system's step, and, once
    /// sampling, follows as many L particles as the system holds. Otherwise
    /// [`SnapshotError::Samples`] or [`SnapshotError::Population`]: the meter was saved
    /// with another state, and sampling on would mix two runs.
    pub fn check_continues<const N: usize, const G: usize, const P: usize>(
        &self,
        sys: &System<1, N, G, P>,
    ) -> Result<(), Error> {
        let step = sys.step_count();
        let expected = if step < self.start_step {
            0
        } else {
            step.min(self.end_step) - self.start_step + 1
        };
        if self.samples != expected {
            return Err(SnapshotError::Samples {
                found: self.samples,
                expected,
                step,
            }
            .into());
        }
        let large = sys.counts().large;
        if self.samples > 0 && self.reference.len() != large {
            return Err(SnapshotError::Population {
                found: self.reference.len() as u64,
                expected: large as u64,
            }
            .into());
        }
        Ok(())
    }

    /// Bytes of a saved meter whose reference holds `reference` L particles.
    pub const fn encoded_size_for(reference: usize) -> usize {
        HEADER + 8 * reference + 8
    }

    /// The largest saved state of this meter type (a full reference of L particles): a
    /// buffer of this size always suffices for [`encode`](Self::encode).
    pub const fn max_encoded_size() -> usize {
        Self::encoded_size_for(L)
    }

    /// Bytes of this meter's saved state.
    pub fn encoded_size(&self) -> usize {
        Self::encoded_size_for(self.reference.len())
    }

    /// Write the meter's state into `buf` (format in the module docs); returns the bytes
    /// written, [`encoded_size`](Self::encoded_size).
    pub fn encode(&self, buf: &mut [u8]) -> Result<usize, Error> {
        let size = self.encoded_size();
        if buf.len() < size {
            return Err(Error::BufferTooSmall {
                needed: size,
                have: buf.len(),
            });
        }
        let mut w = Writer::new(&mut buf[..size]);
        w.begin(METER_MAGIC, METER_FORMAT_VERSION);
        let words = [
            self.start_step,
            self.end_step,
            self.samples,
            self.spacing_sum.to_bits(),
            self.msd_sum.to_bits(),
            self.reference.len() as u64,
        ]
        .into_iter()
        .chain(self.reference.iter().map(|p| p.to_bits()));
        for word in words {
            w.put_u64(word);
        }
        w.seal()
    }

    /// Read a state written by [`encode`](Self::encode): the meter continues bit-exactly
    /// where the saved one stopped. Refuses, with a [`SnapshotError`], anything but a whole,
    /// intact state of this format version that fits L (see the module docs).
    pub fn decode(buf: &[u8]) -> Result<Self, Error> {
        let mut r = open_frame(buf, METER_MAGIC, METER_FORMAT_VERSION, HEADER)?;
        let mut words = [0; 6];
        for word in words.iter_mut() {
            *word = r.u64()?;
        }
        let [start_step, end_step, samples, spacing_sum, msd_sum, len] = words;
        if len > L as u64 {
            return Err(SnapshotError::Capacity {
                found: len,
                capacity: L as u64,
            }
            .into());
        }
        let len = len as usize;
        check_seal(buf, Self::encoded_size_for(len))?;
        let mut reference = heapless::Vec::new();
        for _ in 0..len {
            // Cannot fail: len <= L was checked.
            let _ = reference.push(r.f64()?);
        }
        let meter = AgglutinationMeter {
            start_step,
            end_step,
            samples,
            spacing_sum: f64::from_bits(spacing_sum),
            msd_sum: f64::from_bits(msd_sum),
            reference,
        };
        let window = meter.end_step.checked_sub(meter.start_step);
        let consistent = window.is_some_and(|w| meter.samples <= w.saturating_add(1))
            && (meter.samples == 0) == meter.reference.is_empty()
            && meter.spacing_sum.is_finite()
            && meter.msd_sum.is_finite()
            && meter.reference.iter().all(|p| p.is_finite());
        if !consistent {
            return Err(SnapshotError::Invalid.into());
        }
        Ok(meter)
    }
}

#[cfg(test)]
mod tests {
    use super::{AgglutinationMeter, METER_FORMAT_VERSION};
    use crate::clock::NoClock;
    use crate::error::{Error, SnapshotError};
    use crate::hash::Fnv1a;
    use crate::params::{Counts, Params};
    use crate::system::System;

    type Line = System<1, 64, 64, 512>;
    type Meter = AgglutinationMeter<16>;

    /// A 1D block of `large` L and 6 S particles, stepped to `steps`.
    fn line(large: usize, steps: u64) -> Line {
        let mut sys = Line::new();
        sys.init_block(&Params::paper_1d(), Counts { large, small: 6 })
            .unwrap();
        sys.step(steps).unwrap();
        sys
    }

    /// Window [0.01, 0.03] s: steps 100..=300.
    fn meter() -> Meter {
        Meter::new(0.01, 0.03, Params::paper_1d().dt).unwrap()
    }

    /// Sample every step up to `to`.
    fn run(sys: &mut Line, meter: &mut Meter, to: u64) {
        while sys.step_count() < to {
            sys.step(1).unwrap();
            meter.sample(sys).unwrap();
        }
    }

    fn bits(m: &Meter) -> (u64, u64, u64) {
        (
            m.samples(),
            m.mean_spacing().map_or(0, f64::to_bits),
            m.msd().map_or(0, f64::to_bits),
        )
    }

    /// Rewrite the checksum after editing a saved state.
    fn reseal(buf: &mut [u8]) {
        let n = buf.len();
        let mut h = Fnv1a::new();
        h.bytes(&buf[..n - 8]);
        buf[n - 8..].copy_from_slice(&h.finish().to_le_bytes());
    }

    #[test]
    fn the_driver_samples_inside_the_fused_loop_with_the_same_bits() {
        // Stepping with the meter (the fused loop) and stepping one step at a time with a
        // sample between give the same system and the same meter, bit for bit, across the
        // window's start (step 100) and end (step 300).
        let (mut one, mut fused) = (line(4, 0), line(4, 0));
        let (mut m1, mut m2) = (meter(), meter());
        m1.sample(&one).unwrap();
        m2.sample(&fused).unwrap();
        for _ in 0..350 {
            one.step(1).unwrap();
            m1.sample(&one).unwrap();
        }
        for chunk in [7, 93, 1, 150, 99] {
            fused.step_with_meter(chunk, &mut m2, &mut NoClock).unwrap();
        }
        assert_eq!(one.state_hash(), fused.state_hash());
        assert_eq!(m1, m2);
        assert_eq!(m2.samples(), 201);
        // A meter that cannot sample (another population) stops the run as a failed step.
        let mut other = line(5, 120);
        assert!(other.step_with_meter(1, &mut m2, &mut NoClock).is_err());
        assert!(!other.is_ready());
    }

    #[test]
    fn a_saved_meter_decodes_to_itself() {
        let mut sys = line(4, 0);
        let mut m = meter();
        let mut buf = [0u8; Meter::max_encoded_size()];
        // Before the window (empty reference), inside it, and after it.
        for to in [50, 180, 400] {
            run(&mut sys, &mut m, to);
            let n = m.encode(&mut buf).unwrap();
            assert_eq!(n, m.encoded_size());
            let back = Meter::decode(&buf[..n]).unwrap();
            assert_eq!(back, m);
            assert_eq!(bits(&back), bits(&m));
            let mut again = [0u8; Meter::max_encoded_size()];
            assert_eq!(back.encode(&mut again).unwrap(), n);
            assert_eq!(again[..n], buf[..n], "the encoding is canonical");
        }
        assert_eq!(m.samples(), 201);
    }

    #[test]
    fn sampling_on_after_a_decode_is_bit_identical() {
        let mut whole_sys = line(4, 0);
        let mut whole = meter();
        run(&mut whole_sys, &mut whole, 400);

        // Stop at step 180 (inside the window): save the system and the meter, restore
        // both into fresh values, and go on.
        let mut sys = line(4, 0);
        let mut m = meter();
        run(&mut sys, &mut m, 180);
        let mut snap = [0u8; 4096];
        let len = sys.write_snapshot(&mut snap).unwrap();
        let mut buf = [0u8; Meter::max_encoded_size()];
        let n = m.encode(&mut buf).unwrap();
        drop((sys, m));
        let mut sys = Line::new();
        sys.restore_snapshot(&snap[..len]).unwrap();
        let mut m = Meter::decode(&buf[..n]).unwrap();
        run(&mut sys, &mut m, 400);

        assert_eq!(bits(&m), bits(&whole));
        assert_eq!(m, whole);
        assert_eq!(sys.state_hash(), whole_sys.state_hash());
    }

    #[test]
    fn damaged_or_foreign_states_are_refused() {
        let mut sys = line(4, 0);
        let mut m = meter();
        run(&mut sys, &mut m, 180);
        let mut buf = [0u8; Meter::max_encoded_size()];
        let n = m.encode(&mut buf).unwrap();
        let good = &buf[..n];
        let refused = |b: &[u8]| match Meter::decode(b) {
            Err(Error::Snapshot(e)) => e,
            other => panic!("accepted or wrong error: {other:?}"),
        };

        // Every truncation.
        for cut in 0..n {
            assert_eq!(
                refused(&good[..cut]),
                SnapshotError::Truncated,
                "cut at {cut}"
            );
        }
        // A byte too many.
        let mut long = [0u8; Meter::max_encoded_size() + 1];
        long[..n].copy_from_slice(good);
        assert_eq!(refused(&long[..n + 1]), SnapshotError::Invalid);
        // Every single bit flip is refused; past the framing, by the checksum.
        for at in 0..n {
            for bit in 0..8 {
                let mut b = buf;
                b[at] ^= 1 << bit;
                let e = refused(&b[..n]);
                if at >= 60 || (12..52).contains(&at) {
                    assert_eq!(e, SnapshotError::Checksum, "byte {at} bit {bit}");
                }
            }
        }
        // Another version, even with a valid checksum.
        let mut b = buf;
        b[8..12].copy_from_slice(&(METER_FORMAT_VERSION + 1).to_le_bytes());
        reseal(&mut b[..n]);
        assert_eq!(
            refused(&b[..n]),
            SnapshotError::Version {
                found: METER_FORMAT_VERSION + 1,
                expected: METER_FORMAT_VERSION
            }
        );
        // Bad magic.
        let mut b = buf;
        b[0] = b'X';
        assert_eq!(refused(&b[..n]), SnapshotError::BadMagic);
        // A reference longer than the reading meter's capacity.
        assert_eq!(
            match AgglutinationMeter::<3>::decode(good) {
                Err(Error::Snapshot(e)) => e,
                other => panic!("{other:?}"),
            },
            SnapshotError::Capacity {
                found: 4,
                capacity: 3
            }
        );
        // Sealed but inconsistent: samples without a reference, a window ending before it
        // starts, a non-finite sum.
        let mut empty = [0u8; Meter::max_encoded_size()];
        let e = meter().encode(&mut empty).unwrap();
        let mut b = empty;
        b[28..36].copy_from_slice(&5u64.to_le_bytes());
        reseal(&mut b[..e]);
        assert_eq!(refused(&b[..e]), SnapshotError::Invalid);
        let mut b = buf;
        b[20..28].copy_from_slice(&10u64.to_le_bytes());
        reseal(&mut b[..n]);
        assert_eq!(refused(&b[..n]), SnapshotError::Invalid);
        let mut b = buf;
        b[36..44].copy_from_slice(&f64::NAN.to_bits().to_le_bytes());
        reseal(&mut b[..n]);
        assert_eq!(refused(&b[..n]), SnapshotError::Invalid);
        // A buffer too small to encode into.
        assert_eq!(
            m.encode(&mut buf[..n - 1]),
            Err(Error::BufferTooSmall {
                needed: n,
                have: n - 1
            })
        );
    }

    #[test]
    fn a_meter_of_another_population_is_refused_when_sampled() {
        let mut sys = line(4, 0);
        let mut m = meter();
        run(&mut sys, &mut m, 180);
        let mut buf = [0u8; Meter::max_encoded_size()];
        let n = m.encode(&mut buf).unwrap();
        let mut other = Meter::decode(&buf[..n]).unwrap();
        let five = line(5, 181);
        assert_eq!(
            other.sample(&five),
            Err(Error::Snapshot(SnapshotError::Population {
                found: 4,
                expected: 5
            }))
        );
        assert_eq!(other, m, "a refused sample changes nothing");
    }

    #[test]
    fn a_meter_continues_only_the_state_it_was_saved_with() {
        // Window 100..=300. Before it, inside it and after it, a meter continues exactly
        // the system at its own step.
        let mut sys = line(4, 0);
        let mut m = meter();
        for to in [50, 180, 400] {
            run(&mut sys, &mut m, to);
            assert_eq!(m.check_continues(&sys), Ok(()), "step {to}");
        }
        assert_eq!(m.window_steps(), (100, 300));
        // Inside the window: one step either way is another number of samples.
        let mut m = meter();
        let mut sys = line(4, 0);
        run(&mut sys, &mut m, 180);
        for (step, expected) in [(179, 80), (181, 82)] {
            assert_eq!(
                m.check_continues(&line(4, step)),
                Err(Error::Snapshot(SnapshotError::Samples {
                    found: 81,
                    expected,
                    step
                }))
            );
        }
        // Another number of L particles at the same step.
        assert_eq!(
            m.check_continues(&line(5, 180)),
            Err(Error::Snapshot(SnapshotError::Population {
                found: 4,
                expected: 5
            }))
        );
        // Before the window nothing is held, so any population continues.
        let early = meter();
        assert_eq!(early.check_continues(&line(5, 60)), Ok(()));
        assert!(early.check_continues(&line(5, 100)).is_err());
    }
}
