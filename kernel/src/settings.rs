//! The run's settings beside the model's [`Params`]: what changes no physics (the neighbour
//! skin), only what a run refuses (the overlap limit), how the random state is placed, and
//! the 1D averaging window. One [`Default`] and one validation, which the setters
//! ([`System::set_neighbour_skin`](crate::System::set_neighbour_skin),
//! [`System::set_overlap_limit`](crate::System::set_overlap_limit)), the snapshot reader,
//! the random placement, the 1D meter, the C ABI's params struct, the CLI and Python (through
//! the C ABI) all go through.

use crate::error::{Error, Field};
use crate::params::Params;

/// How hard the placement tries.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlacementOptions {
    /// Largest overlap allowed in the result, as a fraction of the pair's smaller
    /// diameter (MODEL.md: 1%, i.e. 5e-3 cm for pairs with an S particle, 1e-2 cm for L-L
    /// pairs).
    pub tolerance_fraction: f64,
    /// Relaxation iterations of one pass (see [`PlacementOptions::PASSES`]).
    pub max_iterations: u32,
}

impl PlacementOptions {
    /// Passes the placement makes before it gives up, each with `max_iterations`
    /// iterations. The first is a direct quench and, where that jams, a slow growth of the
    /// particles from 92% of their size; each later pass repeats the growth from the
    /// jammed packing. A placement that succeeds in a pass is the one it would be with
    /// fewer passes, so the passes after the first change only what used to fail. Near
    /// rho_L + rho_S = 0.85 with few S particles (the grid's (0.80, 0.05) and (0.75,
    /// 0.10)), one pass jammed just above the tolerance (overlap 0.0108-0.0109) for 46 of
    /// 400 seeds at W = 20, and 6 passes placed all 400 (at W = 10 they leave 4 of 40
    /// failing, against 18 of 40 with one pass).
    pub const PASSES: u32 = 6;
}

impl Default for PlacementOptions {
    fn default() -> Self {
        PlacementOptions {
            tolerance_fraction: 0.01,
            max_iterations: 100_000,
        }
    }
}

/// Default overlap limit, as a fraction of the pair's contact distance. The paper's soft
/// contacts (k = 1e4) overlap deeply: measured maxima over the first 20-30 s, as fractions
/// of the contact distance, are L-L 0.39-0.55, L-S 0.39-0.45, S-S 0.50-0.55 in 2D at
/// (0.30, 0.25), (0.30, 0.55), (0.05, 0.80) and (0.60, 0.25), and up to 0.54 in 1D — past
/// the smaller radius (0.5 for equal sizes). So the check only catches what the model
/// cannot mean: centres closer than a tenth of their contact distance.
pub const DEFAULT_OVERLAP_LIMIT: f64 = 0.9;

/// Default neighbour skin as a fraction of the largest diameter. With the near list the
/// cost is flat from 0.35 to 0.6 (cachegrind at (0.30, 0.25) and (0.30, 0.55)); 0.35 keeps
/// the two lists small: 3.8 + 2.7 pairs per particle at the paper's densest point
/// (0.05, 0.80), 6,621 particles, within the 49,152 pairs of an 8,192-particle system.
pub const DEFAULT_SKIN_FRACTION: f64 = 0.35;

/// Everything a run sets besides the model's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Neighbour-list skin, cm; 0 is automatic: [`DEFAULT_SKIN_FRACTION`] of the larger
    /// diameter, at most [`Params::max_neighbour_skin`]. Changes speed only, never results.
    pub neighbour_skin: f64,
    /// Deepest pair overlap a step accepts, as a fraction of the pair's contact distance,
    /// in (0, 1).
    pub overlap_limit: f64,
    /// How the random initial state is placed.
    pub placement: PlacementOptions,
    /// The 1D averaging window [tau, T] of x_ave^L (Eq. 8) and the MSD, s.
    pub meter_start: f64,
    pub meter_end: f64,
}

impl Default for Settings {
    /// Automatic skin, overlap limit 0.9, the placement's defaults (tolerance 0.01 of the
    /// smaller diameter, 100,000 iterations), and the paper's window [100, 200] s.
    fn default() -> Self {
        Settings {
            neighbour_skin: 0.0,
            overlap_limit: DEFAULT_OVERLAP_LIMIT,
            placement: PlacementOptions::default(),
            meter_start: 100.0,
            meter_end: 200.0,
        }
    }
}

impl Settings {
    /// Check every setting for `params` (the skin's bound depends on the box); the first
    /// problem found is returned.
    pub fn validate(&self, params: &Params) -> Result<(), Error> {
        Self::check_skin(self.neighbour_skin, Some(params))?;
        Self::check_overlap_limit(self.overlap_limit)?;
        Self::check_placement(&self.placement)?;
        Self::check_window(self.meter_start, self.meter_end)
    }

    /// A skin is 0 (automatic) or a finite length, at most `params`'
    /// [`max_neighbour_skin`](Params::max_neighbour_skin) when the params are known.
    pub fn check_skin(skin: f64, params: Option<&Params>) -> Result<(), Error> {
        if !skin.is_finite() {
            return Err(Error::NotFinite {
                field: Field::Skin,
                value: skin,
            });
        }
        if skin < 0.0 {
            return Err(Error::Negative {
                field: Field::Skin,
                value: skin,
            });
        }
        if let Some(params) = params {
            let max = params.max_neighbour_skin();
            if skin > max {
                return Err(Error::SkinTooLarge { skin, max });
            }
        }
        Ok(())
    }

    /// The overlap limit lies in (0, 1).
    pub fn check_overlap_limit(limit: f64) -> Result<(), Error> {
        if !limit.is_finite() {
            return Err(Error::NotFinite {
                field: Field::OverlapLimit,
                value: limit,
            });
        }
        if !(limit > 0.0 && limit < 1.0) {
            return Err(Error::OutOfRange {
                field: Field::OverlapLimit,
                value: limit,
                allowed: "(0, 1)",
            });
        }
        Ok(())
    }

    /// The placement tolerance is positive and finite (any iteration count is allowed).
    pub fn check_placement(options: &PlacementOptions) -> Result<(), Error> {
        let tolerance = options.tolerance_fraction;
        if !tolerance.is_finite() {
            return Err(Error::NotFinite {
                field: Field::PlacementTolerance,
                value: tolerance,
            });
        }
        if !(tolerance > 0.0) {
            return Err(Error::NotPositive {
                field: Field::PlacementTolerance,
                value: tolerance,
            });
        }
        Ok(())
    }

    /// The window [tau, T] has 0 <= tau <= T, both finite.
    pub fn check_window(start: f64, end: f64) -> Result<(), Error> {
        if !(start.is_finite() && end.is_finite() && start >= 0.0 && end >= start) {
            return Err(Error::Window { start, end });
        }
        Ok(())
    }

    /// The skin in use for `params`: the setting, or the automatic one.
    pub fn skin_for(&self, params: &Params) -> f64 {
        if self.neighbour_skin > 0.0 {
            self.neighbour_skin
        } else {
            libm::fmin(
                DEFAULT_SKIN_FRACTION * params.max_diameter(),
                params.max_neighbour_skin(),
            )
        }
    }
}

#[cfg(test)]
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    #[test]
    fn the_defaults_validate_and_each_field_is_checked() {
        let p = Params::paper_2d();
        Settings::default().validate(&p).unwrap();
        assert_eq!(Settings::default().skin_for(&p), 0.35);
        let bad = [
            Settings {
                neighbour_skin: -1.0,
                ..Settings::default()
            },
            Settings {
                neighbour_skin: 30.0,
                ..Settings::default()
            },
            Settings {
                overlap_limit: 1.0,
                ..Settings::default()
            },
            Settings {
                placement: PlacementOptions {
                    tolerance_fraction: 0.0,
                    max_iterations: 1,
                },
                ..Settings::default()
            },
            Settings {
                meter_start: 300.0,
                ..Settings::default()
            },
        ];
        let fields = [
            "neighbour skin",
            "at most",
            "overlap limit",
            "placement",
            "window",
        ];
        for (s, field) in bad.iter().zip(fields) {
            let e = s.validate(&p).unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
    }
}
