//! Space: fixed-point torus coordinates, minimum-image displacement and wrapping.
//!
//! A coordinate is a `u64` that covers [0, W) exactly: the real position is
//! `q * W / 2^64`. Leaving the box is integer wrap-around, and the minimum-image
//! displacement of two coordinates is their wrapping difference read as an `i64`, so every
//! pair displacement is exact in fixed point and is rounded once, to f64, when read. The
//! resolution is W / 2^64 (2.2e-18 cm at W = 40).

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

#[cfg(test)]
mod tests {
    use super::*;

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
