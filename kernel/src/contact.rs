//! The contact law: pair damping (Eq. 1) and the contact force (Eqs. 3, 4).
//!
//! One routine, [`contact_force`], serves 1D and 2D.

use core::f64::consts::PI;

/// Pair damping gamma_ij of Eq. 1:
/// gamma = -2 ln(e) sqrt(k m_ij) / sqrt(pi^2 + ln(e)^2). `e = 1` gives 0.
pub fn damping(restitution: f64, stiffness: f64, reduced_mass: f64) -> f64 {
    let ln_e = libm::log(restitution);
    -2.0 * ln_e * libm::sqrt(stiffness * reduced_mass) / libm::sqrt(PI * PI + ln_e * ln_e)
}

/// Duration of a head-on binary contact with the damping of Eq. 1:
/// pi / omega_d with omega_d = sqrt(k/m_ij - (gamma/2m_ij)^2) = omega_0 pi / sqrt(pi^2 + ln^2 e).
pub fn contact_time(restitution: f64, stiffness: f64, reduced_mass: f64) -> f64 {
    let ln_e = libm::log(restitution);
    libm::sqrt(PI * PI + ln_e * ln_e) * libm::sqrt(reduced_mass / stiffness)
}

/// Constants of one pair of species, computed once at construction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairLaw {
    /// Contact distance (D_i + D_j)/2, cm.
    pub reach: f64,
    /// reach^2, cm^2: the contact test is `d^2 <= reach^2`.
    pub reach_sq: f64,
    /// gamma_ij, g/s.
    pub damping: f64,
    /// The deepest overlap allowed, cm: the overlap limit (a fraction of the contact
    /// distance, `Settings`) times `reach`; a deeper one is an error.
    pub max_overlap: f64,
}

/// Outcome of testing one pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Contact<const D: usize> {
    /// Not touching.
    Apart,
    /// Touching: the force on i (the force on j is its exact negation) and the overlap.
    Force([f64; D], f64),
    /// Overlapping deeper than the pair's limit, or coincident centres.
    TooDeep(f64),
}

/// Contact force f_ij on particle i (Eq. 3): `dr = r_i - r_j` (minimum image), `dv = v_i - v_j`
/// (asked for only when the pair touches).
///
/// f_ij = k (dr/d) (reach - d) - gamma (v_i - v_j) for d <= reach. The damping acts on the
/// whole relative velocity (MODEL.md section 2). Antisymmetric to the bit: `dr -> -dr`,
/// `dv -> -dv` negates every operation, so f_ji = -f_ij exactly.
#[inline(always)]
pub fn contact_force<const D: usize>(
    dr: [f64; D],
    dv: impl FnOnce() -> [f64; D],
    law: &PairLaw,
    stiffness: f64,
) -> Contact<D> {
    contact_force_at(dr, squared_length(dr), dv, law, stiffness)
}

/// |dr|^2, summed over the axes in order.
#[inline(always)]
pub fn squared_length<const D: usize>(dr: [f64; D]) -> f64 {
    let mut d_sq = 0.0;
    for a in 0..D {
        d_sq += dr[a] * dr[a];
    }
    d_sq
}

/// [`contact_force`] with `d_sq = squared_length(dr)` already at hand.
#[inline(always)]
pub fn contact_force_at<const D: usize>(
    dr: [f64; D],
    d_sq: f64,
    dv: impl FnOnce() -> [f64; D],
    law: &PairLaw,
    stiffness: f64,
) -> Contact<D> {
    if d_sq > law.reach_sq {
        return Contact::Apart;
    }
    let d = libm::sqrt(d_sq);
    let overlap = law.reach - d;
    if !(overlap <= law.max_overlap) || d == 0.0 {
        return Contact::TooDeep(overlap);
    }
    let spring = stiffness * overlap / d;
    let dv = dv();
    let mut f = [0.0; D];
    for a in 0..D {
        f[a] = spring * dr[a] - law.damping * dv[a];
    }
    Contact::Force(f, overlap)
}
