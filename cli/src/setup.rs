//! What defines one simulation: every parameter of MODEL.md, the population, the seed and
//! the protocol (run length, sampling). A `run` builds one from its flags; a `sweep` builds
//! one per grid point by overriding named fields of a base setup.

use serde::{Deserialize, Serialize};
use shaketray_kernel::{Counts, Params, Settings, SpeciesParams};

use crate::failure::Failure;

/// One simulation, fully specified. Serialised into every summary and point file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Setup {
    /// 2 (the W x W torus) or 1 (the ring of Fig. 5).
    pub dimension: u8,
    /// Box side (2D) or ring length (1D) W, cm.
    pub w: f64,
    /// Time step dt, s.
    pub dt: f64,
    /// Elastic constant k, dyn/cm.
    pub k: f64,
    /// Tray amplitude A, cm.
    pub amplitude: f64,
    /// Tray frequency nu, Hz.
    pub frequency: f64,
    /// Masses m_L, m_S, g.
    pub m_l: f64,
    pub m_s: f64,
    /// Diameters D_L, D_S, cm.
    pub d_l: f64,
    pub d_s: f64,
    /// Tray friction mu_L, mu_S, g/s.
    pub mu_l: f64,
    pub mu_s: f64,
    /// Restitution e_LL, e_LS (= e_SL), e_SS.
    pub e_ll: f64,
    pub e_ls: f64,
    pub e_ss: f64,
    /// Area fractions (2D); a count given as `n_l` / `n_s` takes precedence.
    pub rho_l: Option<f64>,
    pub rho_s: Option<f64>,
    /// Particle counts; in 1D these are the population.
    pub n_l: Option<usize>,
    pub n_s: Option<usize>,
    /// Seed of the random initial state (2D; the 1D block state is not random).
    pub seed: u64,
    /// Run length T, s.
    pub t_end: f64,
    /// Interval between samples of Phi (2D) or of the L span (1D), s.
    pub sample_every: f64,
    /// Phi_av is the mean of the samples in (T - average_over, T], s (20 periods).
    pub average_over: f64,
    /// Start tau of the 1D window [tau, T] for x_ave^L and the MSD, s.
    pub tau: f64,
    /// Cells per side M of the Phi grid.
    pub cells: usize,
}

impl Setup {
    /// The paper's defaults for a dimension: Table 1, (rho_L, rho_S) = (0.30, 0.25) in 2D,
    /// (N_L, N_S) = (6, 10) on the W = 20 line in 1D; T = 200 s, Phi every 0.05 s, Phi_av
    /// over the last 20 periods, tau = 100 s, M = 40.
    pub fn paper(dimension: u8) -> Setup {
        let p = if dimension == 1 {
            Params::paper_1d()
        } else {
            Params::paper_2d()
        };
        let [l, s] = p.species;
        let two_d = dimension != 1;
        // The paper's window [tau, T] = [100, 200] s; its T is also the run length.
        let window = Settings::default();
        Setup {
            dimension: if two_d { 2 } else { 1 },
            w: p.box_size,
            dt: p.dt,
            k: p.stiffness,
            amplitude: p.amplitude,
            frequency: p.frequency,
            m_l: l.mass,
            m_s: s.mass,
            d_l: l.diameter,
            d_s: s.diameter,
            mu_l: l.tray_friction,
            mu_s: s.tray_friction,
            e_ll: p.restitution[0][0],
            e_ls: p.restitution[0][1],
            e_ss: p.restitution[1][1],
            rho_l: two_d.then_some(0.30),
            rho_s: two_d.then_some(0.25),
            n_l: (!two_d).then_some(6),
            n_s: (!two_d).then_some(10),
            seed: 1,
            t_end: window.meter_end,
            sample_every: 0.05,
            average_over: 20.0 / p.frequency,
            tau: window.meter_start,
            cells: 40,
        }
    }

    /// The kernel's parameters (validated).
    pub fn params(&self) -> Result<Params, Failure> {
        let p = Params {
            box_size: self.w,
            dt: self.dt,
            stiffness: self.k,
            amplitude: self.amplitude,
            frequency: self.frequency,
            species: [
                SpeciesParams {
                    mass: self.m_l,
                    diameter: self.d_l,
                    tray_friction: self.mu_l,
                },
                SpeciesParams {
                    mass: self.m_s,
                    diameter: self.d_s,
                    tray_friction: self.mu_s,
                },
            ],
            restitution: [[self.e_ll, self.e_ls], [self.e_ls, self.e_ss]],
        };
        p.validate().map_err(Failure::Kernel)?;
        Ok(p)
    }

    /// How many particles of each species: a count where given, else from the area
    /// fraction (2D, MODEL.md section 3).
    pub fn counts(&self, params: &Params) -> Result<Counts, Failure> {
        let from_rho = if self.dimension == 2 {
            let need = |rho: Option<f64>, n: Option<usize>, name: &str| match (rho, n) {
                (_, Some(_)) => Ok(0.0),
                (Some(r), None) => Ok(r),
                (None, None) => Err(Failure::Usage(format!(
                    "give either --rho-{name} or --n-{name}"
                ))),
            };
            let rl = need(self.rho_l, self.n_l, "l")?;
            let rs = need(self.rho_s, self.n_s, "s")?;
            params
                .counts_for_area_fractions(rl, rs)
                .map_err(Failure::Kernel)?
        } else {
            if self.n_l.is_none() || self.n_s.is_none() {
                return Err(Failure::Usage(
                    "a 1D run needs --n-l and --n-s (area fractions are 2D)".into(),
                ));
            }
            Counts { large: 0, small: 0 }
        };
        Ok(Counts {
            large: self.n_l.unwrap_or(from_rho.large),
            small: self.n_s.unwrap_or(from_rho.small),
        })
    }

    /// Check the protocol (the model parameters are checked by the kernel).
    pub fn check(&self) -> Result<(), Failure> {
        let bad = |what: &str, v: f64| {
            Failure::Usage(format!("{what} = {v} must be a positive, finite number"))
        };
        if !(self.t_end.is_finite() && self.t_end >= 0.0) {
            return Err(bad("--t-end", self.t_end));
        }
        if !(self.sample_every.is_finite() && self.sample_every > 0.0) {
            return Err(bad("--sample-every", self.sample_every));
        }
        if !(self.average_over.is_finite() && self.average_over > 0.0) {
            return Err(bad("--average-over", self.average_over));
        }
        // tau only defines the 1D window, checked as the kernel checks every window.
        if self.dimension == 1 {
            Settings::check_window(self.tau, self.t_end)
                .map_err(|e| Failure::Usage(format!("--tau and --t-end: {e}")))?;
        }
        if self.cells == 0 {
            return Err(Failure::Usage("--cells must be at least 1".into()));
        }
        if self.dimension != 1 && self.dimension != 2 {
            return Err(Failure::Usage(format!(
                "--dim must be 1 or 2, not {}",
                self.dimension
            )));
        }
        Ok(())
    }

    /// The kernel's settings of this run: the 1D window [tau, T] and the defaults of the
    /// rest (automatic skin, overlap limit 0.9, the placement's tolerance and iterations).
    pub fn settings(&self) -> Settings {
        Settings {
            meter_start: self.tau,
            meter_end: self.t_end,
            ..Settings::default()
        }
    }

    /// Steps of the run: round(T / dt).
    pub fn end_step(&self) -> u64 {
        (self.t_end / self.dt).round() as u64
    }

    /// Set a field by the name a sweep axis uses (`rho_l`, `mu_s`, `n_l`, ...).
    pub fn set(&mut self, name: &str, v: f64) -> Result<(), Failure> {
        let count = |v: f64| -> Result<usize, Failure> {
            if v >= 0.0 && v.fract() == 0.0 && v < 1e9 {
                Ok(v as usize)
            } else {
                Err(Failure::Usage(format!(
                    "{name} = {v}: a particle count must be a whole number"
                )))
            }
        };
        match name {
            "w" => self.w = v,
            "dt" => self.dt = v,
            "k" => self.k = v,
            "amplitude" => self.amplitude = v,
            "frequency" => self.frequency = v,
            "m_l" => self.m_l = v,
            "m_s" => self.m_s = v,
            "d_l" => self.d_l = v,
            "d_s" => self.d_s = v,
            "mu_l" => self.mu_l = v,
            "mu_s" => self.mu_s = v,
            "e_ll" => self.e_ll = v,
            "e_ls" => self.e_ls = v,
            "e_ss" => self.e_ss = v,
            "rho_l" => {
                self.rho_l = Some(v);
                self.n_l = None;
            }
            "rho_s" => {
                self.rho_s = Some(v);
                self.n_s = None;
            }
            "n_l" => self.n_l = Some(count(v)?),
            "n_s" => self.n_s = Some(count(v)?),
            "t_end" => self.t_end = v,
            "tau" => self.tau = v,
            // Replicates: only enters the derived seed.
            "replicate" => {}
            _ => {
                return Err(Failure::Usage(format!(
                    "unknown sweep axis '{name}'; axes: {}",
                    AXES.join(", ")
                )))
            }
        }
        Ok(())
    }
}

/// The names a sweep axis may vary.
pub const AXES: &[&str] = &[
    "rho_l",
    "rho_s",
    "n_l",
    "n_s",
    "mu_l",
    "mu_s",
    "m_l",
    "m_s",
    "d_l",
    "d_s",
    "e_ll",
    "e_ls",
    "e_ss",
    "k",
    "amplitude",
    "frequency",
    "w",
    "dt",
    "t_end",
    "tau",
    "replicate",
];

/// A readable label for an axis, as on the paper's figures.
pub fn axis_label(name: &str) -> String {
    match name {
        "rho_l" => "ρ_L".into(),
        "rho_s" => "ρ_S".into(),
        "n_l" => "N_L".into(),
        "n_s" => "N_S".into(),
        "mu_l" => "μ_L (g/s)".into(),
        "mu_s" => "μ_S (g/s)".into(),
        "m_l" => "m_L (g)".into(),
        "m_s" => "m_S (g)".into(),
        "d_l" => "D_L (cm)".into(),
        "d_s" => "D_S (cm)".into(),
        "amplitude" => "A (cm)".into(),
        "frequency" => "ν (Hz)".into(),
        "w" => "W (cm)".into(),
        other => other.into(),
    }
}
