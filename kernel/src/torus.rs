//! Space: fixed-point torus coordinates, minimum-image displacement and wrapping.
//!
//! A coordinate is a `u64` that covers [0, W) exactly: the real position is
//! `q * W / 2^64`. Leaving the box is integer wrap-around, and the minimum-image
//! displacement of two coordinates is their wrapping difference read as an `i64`, so every
//! pair displacement is exact in fixed point and is rounded once, to f64, when read. The
//! resolution is W / 2^64 (2.2e-18 cm at W = 40).
//!
//! Also here: the displacement bound of the neighbour check ([`Spread`], in blocks of 2^32
//! units) and the two roundings of a real length to fixed point. Positions and placement
//! moves ([`Torus::coordinate`], [`Torus::units`]) round to nearest, ties away from zero,
//! over the whole range up to W/8 of a move. The integrator's drift (`drift_units`) rounds
//! ties to even with one f64 add (the 1.5 * 2^52 trick), which is exact only below 2^51
//! drift quanta, the step's bound, and costs one add per axis in the fused loop. Both are
//! symmetric, so mirroring stays exact. They stay two: either rule in the other's place
//! changes the bits at exact ties (of placements or of steps), and so could change the
//! golden values, which this module promises not to.

/// 2^64 as f64 (exact).
const TWO_POW_64: f64 = 18_446_744_073_709_551_616.0;
/// 2^-64 as f64 (exact).
const TWO_POW_NEG_64: f64 = 1.0 / TWO_POW_64;
/// A single step may move a particle at most W/8 (in fixed point, 2^61).
pub const MAX_STEP: f64 = 2_305_843_009_213_693_952.0;

/// The periodic box of side W in each of D dimensions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Torus {
    /// W, cm.
    pub side: f64,
    /// Length of one fixed-point unit, W / 2^64 (exact: a power-of-two scaling of W).
    pub unit: f64,
    /// Units per cm, 2^64 / W (rounded once).
    pub per_cm: f64,
}

impl Torus {
    pub fn new(side: f64) -> Torus {
        Torus {
            side,
            unit: side * TWO_POW_NEG_64,
            per_cm: TWO_POW_64 / side,
        }
    }

    /// Fixed-point coordinate of a real position; any finite x is wrapped into [0, W).
    pub fn coordinate(&self, x: f64) -> u64 {
        let mut r = libm::fmod(x, self.side);
        if r < 0.0 {
            r += self.side;
        }
        let q = libm::round(r * self.per_cm);
        // r * per_cm can round up to 2^64, which is 0 on the torus.
        if q >= TWO_POW_64 {
            0
        } else {
            q as u64
        }
    }

    /// Real position in [0, W) of a coordinate.
    pub fn position(&self, q: u64) -> f64 {
        let x = q as f64 * self.unit;
        if x >= self.side {
            0.0
        } else {
            x
        }
    }

    /// Minimum-image displacement a - b in fixed-point units (exact).
    #[inline(always)]
    pub fn offset(a: u64, b: u64) -> i64 {
        a.wrapping_sub(b) as i64
    }

    /// [`offset`](Self::offset) along each axis: the minimum-image displacement a - b.
    #[inline(always)]
    pub fn offsets<const D: usize>(a: &[u64; D], b: &[u64; D]) -> [i64; D] {
        let mut off = [0; D];
        for k in 0..D {
            off[k] = Self::offset(a[k], b[k]);
        }
        off
    }

    /// Minimum-image displacement a - b, cm (one rounding).
    #[inline(always)]
    pub fn displacement(&self, a: u64, b: u64) -> f64 {
        Torus::offset(a, b) as f64 * self.unit
    }

    /// A displacement of `dx` cm in fixed-point units, rounded to nearest (ties away from
    /// zero, so that mirroring is exact). `None` if not finite or larger than W/8.
    #[inline(always)]
    pub fn units(&self, dx: f64) -> Option<i64> {
        let q = dx * self.per_cm;
        if libm::fabs(q) <= MAX_STEP {
            Some(round_half_away(q))
        } else {
            None
        }
    }

    /// Shift a coordinate by a fixed-point displacement, wrapping.
    #[inline(always)]
    pub fn shift(q: u64, by: i64) -> u64 {
        q.wrapping_add(by as u64)
    }

    /// Index (0..m) of the one of m equal bins along an axis that holds coordinate q (exact).
    #[inline(always)]
    pub fn bin(q: u64, m: usize) -> usize {
        ((q as u128 * m as u128) >> 64) as usize
    }
}

/// `libm::round(x) as i64` for finite |x| < 2^63, without the library call: truncate, then
/// correct by the fractional part, which x - trunc(x) gives exactly.
#[inline(always)]
pub(crate) fn round_half_away(x: f64) -> i64 {
    let t = x as i64;
    let frac = x - t as f64;
    // Branch-free: the fraction is as likely above a half as below. Wrapping, so that a
    // saturated (runaway) value cannot overflow; callers check the range.
    t.wrapping_add((frac >= 0.5) as i64)
        .wrapping_sub((frac <= -0.5) as i64)
}

/// The per-axis range of the particles' fixed-point displacements since the list was built,
/// kept in whole blocks of 2^32 units (the offset's high half, which the integrator can
/// track in f64 lanes). An offset o lies in [block(o), block(o) + 1) blocks, so the range
/// is a bound, and a tight one: a block is 9e-9 cm at W = 40.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Spread<const D: usize> {
    pub(crate) lo: [f64; D],
    pub(crate) hi: [f64; D],
}

impl<const D: usize> Spread<D> {
    /// Units per block, halved.
    pub(crate) const HALF_BLOCK: f64 = 2_147_483_648.0; // 2^31

    /// No displacement seen yet.
    pub const EMPTY: Spread<D> = Spread {
        lo: [f64::INFINITY; D],
        hi: [f64::NEG_INFINITY; D],
    };

    /// The block of a fixed-point offset: floor(o / 2^32), exact in f64.
    #[inline(always)]
    pub fn block(offset: i64) -> f64 {
        (offset >> 32) as i32 as f64
    }

    /// The squared length, in blocks, of a fixed-point displacement (each axis by its
    /// block; exact in f64 up to the sum's rounding).
    #[inline(always)]
    pub fn block_length_sq(offset: &[i64; D]) -> f64 {
        let mut d_sq = 0.0;
        for &o in offset {
            let d = Self::block(o);
            d_sq += d * d;
        }
        d_sq
    }

    /// The bound for [`block_length_sq`](Self::block_length_sq) that keeps every pair
    /// closer than `distance` cm on a torus of `per_cm` units per cm: the distance in
    /// blocks widened by two (each axis's block is off by less than one), squared. It
    /// keeps, now and then, a pair a few 1e-8 cm further (at W = 40), which the exact
    /// tests that follow it sort out.
    #[inline(always)]
    pub fn within_sq(distance: f64, per_cm: f64) -> f64 {
        let r = distance * (per_cm * (1.0 / 4_294_967_296.0)) + 2.0;
        r * r
    }

    /// Widen the range along axis `a` to hold `offset`.
    #[inline(always)]
    pub fn include(&mut self, a: usize, offset: i64) {
        let b = Self::block(offset);
        self.lo[a] = if b < self.lo[a] { b } else { self.lo[a] };
        self.hi[a] = if b > self.hi[a] { b } else { self.hi[a] };
    }
}

/// `x` rounded to the nearest integer, ties to even (symmetric, so mirroring stays exact),
/// for |x| < 2^51: adding 1.5 * 2^52 rounds x to an integer in the binade where one ulp is 1,
/// and the bits of that sum then differ from the constant's by exactly that integer. No
/// library call, no range checks (the caller checks |x| <= the largest move), and the same
/// plain f64 add on every machine. Out of range or not finite, the result is meaningless
/// but harmless (wrapping).
#[inline(always)]
pub(crate) fn drift_units(x: f64) -> i64 {
    const MAGIC: f64 = 6_755_399_441_055_744.0; // 1.5 * 2^52
    ((x + MAGIC).to_bits() as i64).wrapping_sub(MAGIC.to_bits() as i64)
}

/// Moves stay below this many drift quanta, so [`drift_units`] is exact.
pub(crate) const DRIFT_LIMIT: f64 = 2_251_799_813_685_248.0; // 2^51

#[cfg(test)]
mod tests {
    use super::*;

    /// Round half to even by plain comparisons, for |x| < 2^52.
    fn reference_round_even(x: f64) -> i64 {
        let f = libm::floor(x);
        let frac = x - f;
        let f = f as i64;
        if frac > 0.5 || (frac == 0.5 && f % 2 != 0) {
            f + 1
        } else {
            f
        }
    }

    #[test]
    fn drift_rounding_is_round_half_even_and_symmetric() {
        let mut r = crate::rng::SplitMix64::new(11);
        let specials = [
            0.0,
            -0.0,
            0.5,
            1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            DRIFT_LIMIT - 1.0,
            DRIFT_LIMIT - 0.5,
        ];
        let mut cases = specials.to_vec();
        for _ in 0..200_000 {
            let e = (r.next_u64() % 62) as i32 - 10; // 2^-10 .. 2^51
            let m = r.next_unit() + 1.0;
            let mut x = libm::ldexp(m, e);
            if x >= DRIFT_LIMIT {
                x = DRIFT_LIMIT - 1.0;
            }
            if r.next_u64() & 1 == 1 {
                x = libm::floor(x) + 0.5;
            }
            cases.push(x);
        }
        for x in cases {
            assert_eq!(drift_units(x), reference_round_even(x), "{x}");
            assert_eq!(drift_units(-x), -drift_units(x), "mirror {x}");
        }
    }

    #[test]
    fn fast_rounding_matches_libm() {
        let mut r = crate::rng::SplitMix64::new(3);
        let specials = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            0.49999999999999994,
            -0.49999999999999994,
            4503599627370495.5,
            9.0e15,
            -9.0e15,
            2.0e18,
        ];
        for &x in &specials {
            assert_eq!(round_half_away(x), libm::round(x) as i64, "{x}");
        }
        for _ in 0..100_000 {
            let bits = r.next_u64();
            // Random magnitudes from 2^-10 to 2^62, both signs, plus exact halves.
            let e = (bits % 72) as i32 - 10;
            let m = r.next_unit() + 1.0;
            let mut x = libm::ldexp(m, e);
            if bits & 1 == 1 {
                x = -x;
            }
            if bits & 2 == 2 {
                x = libm::floor(x) + 0.5;
            }
            assert_eq!(round_half_away(x), libm::round(x) as i64, "{x}");
        }
    }

    #[test]
    fn coordinates_round_trip_and_wrap() {
        let t = Torus::new(40.0);
        for &x in &[0.0, 1.25, 39.999_999, 20.0] {
            let back = t.position(t.coordinate(x));
            assert!((back - x).abs() < 1e-14, "{x} -> {back}");
        }
        assert_eq!(t.coordinate(41.0), t.coordinate(1.0));
        assert_eq!(t.coordinate(-1.0), t.coordinate(39.0));
        assert_eq!(t.coordinate(40.0), 0);
    }

    #[test]
    fn displacement_is_minimum_image() {
        let t = Torus::new(40.0);
        let a = t.coordinate(39.5);
        let b = t.coordinate(0.5);
        assert!((t.displacement(a, b) + 1.0).abs() < 1e-14);
        assert!((t.displacement(b, a) - 1.0).abs() < 1e-14);
        assert_eq!(Torus::offset(a, b), -Torus::offset(b, a));
    }

    #[test]
    fn bins_cover_the_box() {
        assert_eq!(Torus::bin(0, 40), 0);
        assert_eq!(Torus::bin(u64::MAX, 40), 39);
        let t = Torus::new(40.0);
        assert_eq!(Torus::bin(t.coordinate(1.5), 40), 1);
    }

    #[test]
    fn units_refuse_runaway() {
        let t = Torus::new(40.0);
        assert!(t.units(f64::NAN).is_none());
        assert!(t.units(6.0).is_none());
        assert_eq!(t.units(-1e-3), t.units(1e-3).map(|q| -q));
    }
}
