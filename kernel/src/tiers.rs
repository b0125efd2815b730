//! The capacity tiers: the few fixed `System` sizes that the C ABI and the CLI choose from,
//! defined once. A front end picks the smallest tier that holds its particles
//! ([`Tier::smallest`]) and matches on it to name the concrete type (the capacities are
//! type parameters). Results never depend on the tier: the neighbour search is exact at any
//! cell or pair capacity.
//!
//! The paper's grid (up to about 6,600 particles at W = 40) fits the small 2D tier (1.2 MB);
//! the large tiers hold 262,144 particles (37 MB in 2D, 29 MB in 1D, zeroed pages that cost
//! nothing until touched). G = N (Phi needs 2 M^2 <= G: M <= 64 in the small 2D tier),
//! P = 8 N (about 6 N is needed at the densest grid point; the margin costs only untouched
//! pages).

use crate::system::System;

/// The capacities of one tier: particles N, cells G, listed pairs P.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Capacity {
    pub particles: usize,
    pub cells: usize,
    pub pairs: usize,
}

/// 2D up to 8,192 particles (the paper's grid).
pub const FLAT_2D: Capacity = Capacity {
    particles: 8192,
    cells: 8192,
    pairs: 65_536,
};
/// 2D up to 262,144 particles.
pub const HUGE_2D: Capacity = Capacity {
    particles: 262_144,
    cells: 262_144,
    pairs: 2_097_152,
};
/// 1D up to 4,096 particles (the paper's lines).
pub const LINE_1D: Capacity = Capacity {
    particles: 4096,
    cells: 4096,
    pairs: 32_768,
};
/// 1D up to 262,144 particles.
pub const HUGE_1D: Capacity = Capacity {
    particles: 262_144,
    cells: 262_144,
    pairs: 2_097_152,
};

/// The system types of the tiers.
pub type Flat2D = System<2, { FLAT_2D.particles }, { FLAT_2D.cells }, { FLAT_2D.pairs }>;
pub type Huge2D = System<2, { HUGE_2D.particles }, { HUGE_2D.cells }, { HUGE_2D.pairs }>;
pub type Line1D = System<1, { LINE_1D.particles }, { LINE_1D.cells }, { LINE_1D.pairs }>;
pub type Huge1D = System<1, { HUGE_1D.particles }, { HUGE_1D.cells }, { HUGE_1D.pairs }>;

/// Most particles any tier holds, in 1D and in 2D.
pub const MAX_PARTICLES: usize = 262_144;

/// Most L particles a front end's 1D agglutination meter follows
/// (`AgglutinationMeter<METER_CAPACITY>`: 32 KiB of reference offsets).
pub const METER_CAPACITY: usize = 4096;

/// One capacity tier. The discriminants are stable (the C ABI stores them in a handle).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u32)]
pub enum Tier {
    Flat2D = 1,
    Huge2D = 2,
    Line1D = 3,
    Huge1D = 4,
}

impl Tier {
    /// Every tier, the smallest first within each dimension.
    pub const ALL: [Tier; 4] = [Tier::Flat2D, Tier::Huge2D, Tier::Line1D, Tier::Huge1D];

    pub const fn dimension(self) -> usize {
        match self {
            Tier::Flat2D | Tier::Huge2D => 2,
            Tier::Line1D | Tier::Huge1D => 1,
        }
    }

    pub const fn capacity(self) -> Capacity {
        match self {
            Tier::Flat2D => FLAT_2D,
            Tier::Huge2D => HUGE_2D,
            Tier::Line1D => LINE_1D,
            Tier::Huge1D => HUGE_1D,
        }
    }

    /// The smallest tier of `dimension` that holds `particles` (None past every tier, or
    /// for a dimension other than 1 or 2).
    pub fn smallest(dimension: usize, particles: usize) -> Option<Tier> {
        Tier::ALL
            .into_iter()
            .find(|t| t.dimension() == dimension && t.capacity().particles >= particles)
    }

    /// The tier whose discriminant is `id`.
    pub fn from_id(id: u32) -> Option<Tier> {
        Tier::ALL.into_iter().find(|&t| t as u32 == id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smallest_tier_that_holds_the_particles() {
        assert_eq!(Tier::smallest(2, 2648), Some(Tier::Flat2D));
        assert_eq!(Tier::smallest(2, 8193), Some(Tier::Huge2D));
        assert_eq!(Tier::smallest(1, 24), Some(Tier::Line1D));
        assert_eq!(Tier::smallest(1, 4097), Some(Tier::Huge1D));
        assert_eq!(Tier::smallest(2, MAX_PARTICLES + 1), None);
        assert_eq!(Tier::smallest(3, 1), None);
        for t in Tier::ALL {
            assert_eq!(Tier::from_id(t as u32), Some(t));
            assert!(t.capacity().particles <= MAX_PARTICLES);
        }
        assert_eq!(Flat2D::CAPACITY, FLAT_2D.particles);
        assert_eq!(Huge1D::PAIR_CAPACITY, HUGE_1D.pairs);
    }
}
