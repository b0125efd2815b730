//! Observables (MODEL.md section 5): the order parameter Phi (Eqs. 6, 7) and the 1D
//! agglutination measure x_ave^L (Eq. 8) with its MSD (kept in [`crate::meter`]). They only
//! read the state.

use crate::error::{Error, Field};
use crate::hash::Fnv1a;
use crate::params::{params_words, Species, LARGE, SMALL};
use crate::system::System;
use crate::torus::Torus;

pub use crate::meter::AgglutinationMeter;

/// Phi of Eq. 7 from a field sigma of M x M cells, `sigma[i + M j]` with i along x (the
/// oscillation) and j along y.
///
/// Uses sum_k sum_i s_i s_{i+k} = (sum_i s_i)^2 (k over all M lags, k = 0 included):
/// Phi = sum_j (sum_i s_ij)^2 / (M^2 sum_i s_ij^2) - sum_i (sum_j s_ij)^2 / (M^2 sum_j s_ij^2).
/// A row or column whose sum of squares is zero contributes 0.
///
/// Refused: M = 0 ([`Error::NotPositive`] of the cell count), and a field of fewer than
/// M^2 cells ([`Error::BufferTooSmall`]).
pub fn order_parameter_of_field(sigma: &[f64], m: usize) -> Result<f64, Error> {
    if m == 0 {
        return Err(Error::NotPositive {
            field: Field::Cells,
            value: 0.0,
        });
    }
    let cells = m.saturating_mul(m);
    if sigma.len() < cells {
        return Err(Error::BufferTooSmall {
            needed: cells,
            have: sigma.len(),
        });
    }
    Ok(eq7(&sigma[..cells], m, 1, |w| w[0]))
}

/// The scratch, in u32 words, that [`System::order_parameter`] needs on an M x M grid:
/// at least `2 M^2`; from `4 M^2` on (this value) it bins four particles at a time.
/// Both give the same bits.
pub const fn order_parameter_scratch(m: usize) -> usize {
    4 * m * m
}

/// sigma of one cell stored as two u32 words (low, high) of its f64 bits.
#[inline(always)]
fn sigma_of(w: &[u32]) -> f64 {
    f64::from_bits(w[0] as u64 | (w[1] as u64) << 32)
}

/// Eq. 7 for a field of M x M cells of `per` items each (cell i + M j at items
/// `per (i + M j)..`), read by `sigma`: the correlation along x within each row j, minus
/// the correlation along y within each column i. Four bands are summed side by side
/// (independent sums, so the adds overlap); each band's own sums run in cell order and the
/// band terms are added in band order, as a plain double loop would. The field is walked
/// with slices of known length rather than indexed.
#[inline(always)]
fn eq7<T>(field: &[T], m: usize, per: usize, sigma: impl Fn(&[T]) -> f64) -> f64 {
    const LANES: usize = 4;
    let m2 = (m * m) as f64;
    let term = |sum: f64, sum_sq: f64| {
        if sum_sq > 0.0 {
            sum * sum / (m2 * sum_sq)
        } else {
            0.0
        }
    };
    let row_len = per * m;
    // Along x: band j is row j. Four rows side by side.
    let mut along_x = 0.0;
    let mut rows = field.chunks_exact(LANES * row_len);
    for group in &mut rows {
        let (r0, rest) = group.split_at(row_len);
        let (r1, rest) = rest.split_at(row_len);
        let (r2, r3) = rest.split_at(row_len);
        let (mut sum, mut sum_sq) = ([0.0; LANES], [0.0; LANES]);
        let cells = r0
            .chunks_exact(per)
            .zip(r1.chunks_exact(per))
            .zip(r2.chunks_exact(per))
            .zip(r3.chunks_exact(per));
        for (((a, b), c), d) in cells {
            for (l, w) in [a, b, c, d].into_iter().enumerate() {
                let s = sigma(w);
                sum[l] += s;
                sum_sq[l] += s * s;
            }
        }
        for l in 0..LANES {
            along_x += term(sum[l], sum_sq[l]);
        }
    }
    for row in rows.remainder().chunks_exact(row_len) {
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for w in row.chunks_exact(per) {
            let s = sigma(w);
            sum += s;
            sum_sq += s * s;
        }
        along_x += term(sum, sum_sq);
    }
    // Along y: band i is column i. Four columns side by side.
    let mut along_y = 0.0;
    let mut b = 0;
    while b + LANES <= m {
        let (mut sum, mut sum_sq) = ([0.0; LANES], [0.0; LANES]);
        for row in field.chunks_exact(row_len) {
            let four = &row[per * b..per * (b + LANES)];
            for (l, w) in four.chunks_exact(per).enumerate() {
                let s = sigma(w);
                sum[l] += s;
                sum_sq[l] += s * s;
            }
        }
        for l in 0..LANES {
            along_y += term(sum[l], sum_sq[l]);
        }
        b += LANES;
    }
    while b < m {
        let (mut sum, mut sum_sq) = (0.0, 0.0);
        for row in field.chunks_exact(row_len) {
            let s = sigma(&row[per * b..per * (b + 1)]);
            sum += s;
            sum_sq += s * s;
        }
        along_y += term(sum, sum_sq);
        b += 1;
    }
    along_x - along_y
}

impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// Order parameter Phi (Eq. 7) on an M x M grid (M = 40 in the paper), 2D only.
    /// Particles are binned exactly from their fixed-point coordinates, into the caller's
    /// `scratch` of at least `2 M^2` words ([`order_parameter_scratch`] gives the size that
    /// bins fastest; its contents on entry do not matter and are overwritten). It only
    /// reads the system.
    ///
    /// Refused: a 1D system ([`Error::WrongDimension`]), M = 0 ([`Error::NotPositive`] of the
    /// cell count) and a scratch under `2 M^2` words ([`Error::BufferTooSmall`]).
    pub fn order_parameter(&self, m: usize, scratch: &mut [u32]) -> Result<f64, Error> {
        if D != 2 {
            return Err(Error::WrongDimension { needs: 2, have: D });
        }
        if m == 0 {
            return Err(Error::NotPositive {
                field: Field::Cells,
                value: 0.0,
            });
        }
        let cells = m.saturating_mul(m);
        let needed = cells.saturating_mul(2);
        if scratch.len() < needed {
            return Err(Error::BufferTooSmall {
                needed,
                have: scratch.len(),
            });
        }
        let d_l = self.params.species[LARGE].diameter;
        let d_s = self.params.species[SMALL].diameter;
        let (area_l, area_s) = (d_l * d_l, d_s * d_s);
        let n = self.len;
        let (pos, species) = (&self.pos[..n], &self.species[..n]);
        let words = scratch;
        if n < 1 << 16 && cells.saturating_mul(4) <= words.len() {
            // Counts of both species packed in one word per cell (L in the low half, S in
            // the high half: no cell can hold 2^16), in four copies filled by turns, so
            // that consecutive particles in one cell do not wait on each other's add.
            let (ways, _) = words.split_at_mut(4 * cells);
            ways.fill(0);
            let cell_of = |q: &[u64; D]| Torus::bin(q[0], m) + m * Torus::bin(q[D - 1], m);
            let one = |s: u8| 1u32 << (16 * (s & 1) as u32);
            let (w0, rest) = ways.split_at_mut(cells);
            let (w1, rest) = rest.split_at_mut(cells);
            let (w2, w3) = rest.split_at_mut(cells);
            let mut quads = pos.chunks_exact(4).zip(species.chunks_exact(4));
            for (q, s) in &mut quads {
                w0[cell_of(&q[0])] += one(s[0]);
                w1[cell_of(&q[1])] += one(s[1]);
                w2[cell_of(&q[2])] += one(s[2]);
                w3[cell_of(&q[3])] += one(s[3]);
            }
            for (q, &s) in pos
                .chunks_exact(4)
                .remainder()
                .iter()
                .zip(species.chunks_exact(4).remainder())
            {
                w0[cell_of(q)] += one(s);
            }
            for c in 0..cells {
                w0[c] += w1[c] + w2[c] + w3[c];
            }
            // sigma (Eq. 6) once per cell, as the two words 2c, 2c + 1. Going down, cell
            // c's count (word c) is read before anything is written over it.
            for c in (0..cells).rev() {
                let w = words[c];
                let sigma = (w & 0xffff) as f64 * area_l - (w >> 16) as f64 * area_s;
                let bits = sigma.to_bits();
                words[2 * c] = bits as u32;
                words[2 * c + 1] = (bits >> 32) as u32;
            }
        } else {
            let counts = &mut words[..2 * cells];
            counts.fill(0);
            for (q, &s) in pos.iter().zip(species) {
                let c = Torus::bin(q[0], m) + m * Torus::bin(q[D - 1], m);
                counts[2 * c + (s & 1) as usize] += 1;
            }
            for pair in counts.chunks_exact_mut(2) {
                let sigma = pair[0] as f64 * area_l - pair[1] as f64 * area_s;
                let bits = sigma.to_bits();
                pair[0] = bits as u32;
                pair[1] = (bits >> 32) as u32;
            }
        }
        Ok(eq7(&words[..2 * cells], m, 2, sigma_of))
    }

    /// Span of the L particles along the 1D line divided by N_L - 1:
    /// ([x^L_{N_L} - x^L_1] mod W) / (N_L - 1), the integrand of Eq. 8. It needs the L
    /// particles numbered in their order along the line (by index, from any one of them,
    /// once around the ring), as the block and random 1D states number them and as stepping
    /// keeps them (1D particles cannot pass each other): otherwise [`Error::LineOrder`].
    pub fn large_spacing(&self) -> Result<f64, Error> {
        if D != 1 {
            return Err(Error::WrongDimension { needs: 1, have: D });
        }
        let mut first = None;
        let mut last = 0u64;
        let mut count = 0usize;
        // The forward gaps from each L to the next, summed exactly: in line order they add
        // up to at most one turn of the ring (2^64 units).
        let mut turned = 0u128;
        for i in 0..self.len {
            if self.species[i] == Species::Large as u8 {
                let x = self.pos[i][0];
                if first.is_none() {
                    first = Some(x);
                } else {
                    turned += x.wrapping_sub(last) as u128;
                    if turned > 1 << 64 {
                        return Err(Error::LineOrder { index: i });
                    }
                }
                last = x;
                count += 1;
            }
        }
        match first {
            Some(first) if count >= 2 => {
                let span = last.wrapping_sub(first) as f64 * self.torus.unit;
                Ok(span / (count - 1) as f64)
            }
            _ => Err(Error::TooFewParticles {
                needed: 2,
                have: count,
            }),
        }
    }
}

/// The state's conserved-quantity and bookkeeping reads: energies, momentum, the hash.
impl<const D: usize, const N: usize, const G: usize, const P: usize> System<D, N, G, P> {
    /// Total kinetic energy, erg.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len {
            let m = self.params.species[self.species[i] as usize].mass;
            for a in 0..D {
                e += 0.5 * m * self.vel[i][a] * self.vel[i][a];
            }
        }
        e
    }
    /// Total elastic energy of the contacts, erg: sum over touching pairs of k overlap^2 / 2.
    pub fn elastic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len {
            let si = self.species[i] as usize;
            for &j in self.nbr.row(i) {
                let j = j as usize;
                let law = &self.laws[si][self.species[j] as usize];
                let mut d_sq = 0.0;
                for a in 0..D {
                    let d = self.torus.displacement(self.pos[i][a], self.pos[j][a]);
                    d_sq += d * d;
                }
                if d_sq <= law.reach_sq {
                    let overlap = law.reach - libm::sqrt(d_sq);
                    e += 0.5 * self.params.stiffness * overlap * overlap;
                }
            }
        }
        e
    }
    /// Total momentum, g cm/s.
    pub fn momentum(&self) -> [f64; D] {
        let mut p = [0.0; D];
        for i in 0..self.len {
            let m = self.params.species[self.species[i] as usize].mass;
            for a in 0..D {
                p[a] += m * self.vel[i][a];
            }
        }
        p
    }

    /// 64-bit FNV-1a hash of the canonical state. The byte stream, all integers and f64
    /// bit patterns little-endian:
    /// 1. the ASCII tag `shaketray/state/v1`;
    /// 2. D, the particle count and the step count n, as u64;
    /// 3. W, dt, k, A, nu; m, D, mu of L then of S; e_LL, e_LS, e_SS (f64);
    /// 4. for each particle in index order: its species code (one byte), its fixed-point
    ///    coordinates (u64 per axis), its velocity and its carried force (f64 per axis).
    ///
    /// The carried force is part of the integrator's state (it was computed from the
    /// half-step velocity), so two states that agree in it continue identically.
    /// Capacity, skin, cell grid and counters do not enter.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv1a::new();
        h.bytes(b"shaketray/state/v1");
        h.u64(D as u64);
        h.u64(self.len as u64);
        h.u64(self.step);
        for v in params_words(&self.params) {
            h.f64(v);
        }
        for i in 0..self.len {
            h.bytes(&[self.species[i]]);
            for a in 0..D {
                h.u64(self.pos[i][a]);
            }
            for a in 0..D {
                h.f64(self.vel[i][a]);
            }
            for a in 0..D {
                h.f64(self.force[i][a]);
            }
        }
        h.finish()
    }
}
