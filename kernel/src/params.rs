//! Parameters of the model (MODEL.md section 1, the paper's Table 1) and their validation.
//!
//! This is the one place that knows the paper's defaults and the one validation that Rust,
//! C and Python callers all go through.

use crate::contact::{contact_time, damping};
use crate::error::{Error, Field};

/// Index of the large, heavy species in per-species arrays.
pub const LARGE: usize = 0;
/// Index of the small, light species in per-species arrays.
pub const SMALL: usize = 1;

/// A validated time step must resolve the shortest contact with at least this many steps.
pub const MIN_STEPS_PER_CONTACT: f64 = 10.0;

/// The two particle species of the mixture.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum Species {
    /// L: large and heavy (1 cm, 1 g by default).
    Large = 0,
    /// S: small and light (0.5 cm, 0.025 g by default).
    Small = 1,
}

impl Species {
    /// The species stored as `code` (0 = L, 1 = S), or `None`.
    pub const fn from_code(code: u8) -> Option<Species> {
        match code {
            0 => Some(Species::Large),
            1 => Some(Species::Small),
            _ => None,
        }
    }
    /// The code stored for this species (0 = L, 1 = S): the inverse of [`Species::from_code`],
    /// as [`ExplicitState::species`](crate::ExplicitState) and the C ABI take it.
    pub const fn code(self) -> u8 {
        self as u8
    }
    /// Index into per-species arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Per-species properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SpeciesParams {
    /// Mass m, g.
    pub mass: f64,
    /// Diameter D, cm.
    pub diameter: f64,
    /// Viscous tray friction mu, g/s (Eq. 2).
    pub tray_friction: f64,
}

/// Every parameter of the model. Fields are public; [`Params::validate`] says what is allowed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Params {
    /// Box side W, cm (2D: a W x W torus; 1D: a ring of length W).
    pub box_size: f64,
    /// Time step dt, s.
    pub dt: f64,
    /// Elastic constant k, dyn/cm, the same for every pair.
    pub stiffness: f64,
    /// Tray amplitude A, cm (Eq. 5).
    pub amplitude: f64,
    /// Tray frequency nu, Hz (Eq. 5).
    pub frequency: f64,
    /// `[L, S]` properties.
    pub species: [SpeciesParams; 2],
    /// Restitution matrix e, indexed `[species_i][species_j]`; must be symmetric.
    pub restitution: [[f64; 2]; 2],
}

impl Params {
    /// The paper's Table 1 for the 2D tray: W = 40 cm, dt = 1e-4 s.
    pub const fn paper_2d() -> Params {
        Params {
            box_size: 40.0,
            dt: 1.0e-4,
            stiffness: 1.0e4,
            amplitude: 10.0,
            frequency: 2.0,
            species: [
                SpeciesParams {
                    mass: 1.0,
                    diameter: 1.0,
                    tray_friction: 1.0,
                },
                SpeciesParams {
                    mass: 0.025,
                    diameter: 0.5,
                    tray_friction: 1.0,
                },
            ],
            restitution: [[0.2, 0.5], [0.5, 0.9]],
        }
    }

    /// The paper's 1D line (Fig. 5): Table 1 with W = 20 cm.
    pub const fn paper_1d() -> Params {
        let mut p = Params::paper_2d();
        p.box_size = 20.0;
        p
    }

    /// Check every field; the first problem found is returned.
    pub fn validate(&self) -> Result<(), Error> {
        positive(Field::BoxSize, self.box_size)?;
        positive(Field::TimeStep, self.dt)?;
        positive(Field::Stiffness, self.stiffness)?;
        non_negative(Field::Amplitude, self.amplitude)?;
        non_negative(Field::Frequency, self.frequency)?;
        let fields = [
            (
                Field::MassLarge,
                Field::DiameterLarge,
                Field::TrayFrictionLarge,
            ),
            (
                Field::MassSmall,
                Field::DiameterSmall,
                Field::TrayFrictionSmall,
            ),
        ];
        for (s, (m, d, mu)) in self.species.iter().zip(fields) {
            positive(m, s.mass)?;
            positive(d, s.diameter)?;
            non_negative(mu, s.tray_friction)?;
        }
        let e = &self.restitution;
        let cells = [
            (Field::RestitutionLL, e[0][0]),
            (Field::RestitutionLS, e[0][1]),
            (Field::RestitutionLS, e[1][0]),
            (Field::RestitutionSS, e[1][1]),
        ];
        for (field, value) in cells {
            if !value.is_finite() {
                return Err(Error::NotFinite { field, value });
            }
            if !(value > 0.0 && value <= 1.0) {
                return Err(Error::RestitutionOutOfRange { field, value });
            }
        }
        if e[0][1].to_bits() != e[1][0].to_bits() {
            return Err(Error::RestitutionAsymmetric {
                e_ls: e[0][1],
                e_sl: e[1][0],
            });
        }
        let d_max = self.max_diameter();
        if !(self.box_size > 2.0 * d_max) {
            return Err(Error::BoxTooSmall {
                box_size: self.box_size,
                min: 2.0 * d_max,
            });
        }
        let t_c = self.shortest_contact_time();
        let steps = t_c / self.dt;
        if !(steps >= MIN_STEPS_PER_CONTACT) {
            return Err(Error::TimeStepTooCoarse {
                dt: self.dt,
                contact_time: t_c,
                steps_per_contact: steps,
            });
        }
        Ok(())
    }

    /// The larger of the two diameters, cm.
    pub fn max_diameter(&self) -> f64 {
        let [l, s] = self.species;
        if l.diameter > s.diameter {
            l.diameter
        } else {
            s.diameter
        }
    }

    /// The largest neighbour skin this box allows, cm: (W/2 - D_max)/2, so that every
    /// cutoff (D_max + skin) stays below W/2, where the minimum image is unique.
    pub fn max_neighbour_skin(&self) -> f64 {
        0.5 * (0.5 * self.box_size - self.max_diameter())
    }

    /// Reduced mass m_ij = m_i m_j / (m_i + m_j) of a pair of species.
    pub fn reduced_mass(&self, a: Species, b: Species) -> f64 {
        self.reduced_mass_of(a.index(), b.index())
    }

    fn reduced_mass_of(&self, a: usize, b: usize) -> f64 {
        let (mi, mj) = (self.species[a].mass, self.species[b].mass);
        mi * mj / (mi + mj)
    }

    /// The pair damping gamma_ij of Eq. 1 for every pair of species.
    pub fn damping_matrix(&self) -> [[f64; 2]; 2] {
        let mut g = [[0.0; 2]; 2];
        for (a, row) in g.iter_mut().enumerate() {
            for (b, cell) in row.iter_mut().enumerate() {
                *cell = damping(
                    self.restitution[a][b],
                    self.stiffness,
                    self.reduced_mass_of(a, b),
                );
            }
        }
        g
    }

    /// Duration of the shortest binary contact over the three pair types, s.
    pub fn shortest_contact_time(&self) -> f64 {
        let mut t = f64::INFINITY;
        for a in 0..2 {
            for b in 0..2 {
                let tc = contact_time(
                    self.restitution[a][b],
                    self.stiffness,
                    self.reduced_mass_of(a, b),
                );
                if tc < t {
                    t = tc;
                }
            }
        }
        t
    }

    /// Number of particles of each species for area fractions (rho_L, rho_S) in 2D:
    /// N = round(rho 4 W^2 / (pi D^2)) (MODEL.md section 3).
    pub fn counts_for_area_fractions(
        &self,
        rho_large: f64,
        rho_small: f64,
    ) -> Result<Counts, Error> {
        let check = |field, rho: f64| {
            if !rho.is_finite() {
                Err(Error::NotFinite { field, value: rho })
            } else if !(0.0..1.0).contains(&rho) {
                Err(Error::AreaFraction { field, value: rho })
            } else {
                Ok(())
            }
        };
        check(Field::AreaFractionLarge, rho_large)?;
        check(Field::AreaFractionSmall, rho_small)?;
        // Past the hexagonal packing limit no placement can succeed.
        if rho_large + rho_small >= HEXAGONAL_PACKING {
            return Err(Error::AreaFractionSum {
                rho_large,
                rho_small,
                limit: HEXAGONAL_PACKING,
            });
        }
        let w2 = self.box_size * self.box_size;
        let n = |rho: f64, d: f64| {
            libm::round(rho * 4.0 * w2 / (core::f64::consts::PI * d * d)) as usize
        };
        Ok(Counts {
            large: n(rho_large, self.species[LARGE].diameter),
            small: n(rho_small, self.species[SMALL].diameter),
        })
    }
}

/// pi / (2 sqrt 3): no arrangement of discs covers more of the plane.
pub const HEXAGONAL_PACKING: f64 = 0.906_899_682_117_108_9;

impl Default for Params {
    fn default() -> Self {
        Params::paper_2d()
    }
}

/// How many particles of each species.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Counts {
    pub large: usize,
    pub small: usize,
}

impl Counts {
    /// The sum, saturating: counts from huge area fractions or boxes do not overflow (they
    /// exceed every capacity instead).
    pub const fn total(&self) -> usize {
        self.large.saturating_add(self.small)
    }
}

fn positive(field: Field, value: f64) -> Result<(), Error> {
    if !value.is_finite() {
        Err(Error::NotFinite { field, value })
    } else if !(value > 0.0) {
        Err(Error::NotPositive { field, value })
    } else {
        Ok(())
    }
}

fn non_negative(field: Field, value: f64) -> Result<(), Error> {
    if !value.is_finite() {
        Err(Error::NotFinite { field, value })
    } else if value < 0.0 {
        Err(Error::Negative { field, value })
    } else {
        Ok(())
    }
}

/// The parameters as the canonical sequence of 14 numbers used by the hash and snapshots.
pub(crate) fn params_words(p: &Params) -> [f64; 14] {
    let [l, s] = p.species;
    [
        p.box_size,
        p.dt,
        p.stiffness,
        p.amplitude,
        p.frequency,
        l.mass,
        l.diameter,
        l.tray_friction,
        s.mass,
        s.diameter,
        s.tray_friction,
        p.restitution[0][0],
        p.restitution[0][1],
        p.restitution[1][1],
    ]
}
