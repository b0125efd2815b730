//! The model flags every simulating command shares (`run`, `sweep`, `export`): every
//! parameter of MODEL.md and the run protocol; unset flags take the paper's value.

use clap::Args;

use crate::failure::Failure;
use crate::setup::Setup;

/// Every model parameter of MODEL.md and the run protocol; unset flags take the paper's
/// value for the chosen dimension.
#[derive(Args, Debug, Clone, Default)]
pub struct ModelArgs {
    /// Dimension: 2 (the W x W tray) or 1 (the line of the paper's Fig. 5)
    #[arg(long, value_parser = clap::value_parser!(u8).range(1..=2))]
    pub dim: Option<u8>,
    /// Box side (2D) or line length (1D) W, cm [default: 40 in 2D, 20 in 1D]
    #[arg(long, allow_negative_numbers = true)]
    pub w: Option<f64>,
    /// Time step dt, s [default: 1e-4]
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Elastic constant k, dyn/cm [default: 1e4]
    #[arg(long, allow_negative_numbers = true)]
    pub k: Option<f64>,
    /// Tray amplitude A, cm [default: 10]
    #[arg(long, allow_negative_numbers = true)]
    pub amplitude: Option<f64>,
    /// Tray frequency nu, Hz [default: 2]
    #[arg(long, allow_negative_numbers = true)]
    pub frequency: Option<f64>,
    /// Mass of an L particle m_L, g [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub m_l: Option<f64>,
    /// Mass of an S particle m_S, g [default: 0.025]
    #[arg(long, allow_negative_numbers = true)]
    pub m_s: Option<f64>,
    /// Diameter D_L, cm [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub d_l: Option<f64>,
    /// Diameter D_S, cm [default: 0.5]
    #[arg(long, allow_negative_numbers = true)]
    pub d_s: Option<f64>,
    /// Tray friction mu_L, g/s [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub mu_l: Option<f64>,
    /// Tray friction mu_S, g/s [default: 1]
    #[arg(long, allow_negative_numbers = true)]
    pub mu_s: Option<f64>,
    /// Restitution e_LL [default: 0.2]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ll: Option<f64>,
    /// Restitution e_LS = e_SL [default: 0.5]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ls: Option<f64>,
    /// Restitution e_SS [default: 0.9]
    #[arg(long, allow_negative_numbers = true)]
    pub e_ss: Option<f64>,
    /// Area fraction of L, 2D [default: 0.30]
    #[arg(long, allow_negative_numbers = true)]
    pub rho_l: Option<f64>,
    /// Area fraction of S, 2D [default: 0.25]
    #[arg(long, allow_negative_numbers = true)]
    pub rho_s: Option<f64>,
    /// Number of L particles (overrides --rho-l) [1D default: 6]
    #[arg(long)]
    pub n_l: Option<usize>,
    /// Number of S particles (overrides --rho-s) [1D default: 10]
    #[arg(long)]
    pub n_s: Option<usize>,
    /// Seed of the random initial state (2D); in a sweep, the base of the derived seeds
    /// [default: 1]
    #[arg(long)]
    pub seed: Option<u64>,
    /// Run length T, s [default: 200]
    #[arg(long, allow_negative_numbers = true)]
    pub t_end: Option<f64>,
    /// Sampling interval of Phi (2D) or of the L span (1D), s [default: 0.05]
    #[arg(long, allow_negative_numbers = true)]
    pub sample_every: Option<f64>,
    /// Phi_av averages the samples of the last this many seconds [default: 20 periods]
    #[arg(long, allow_negative_numbers = true)]
    pub average_over: Option<f64>,
    /// Start tau of the 1D window [tau, T] of x_ave^L and the MSD, s [default: 100, or T/2
    /// when T < 100 s]
    #[arg(long, allow_negative_numbers = true)]
    pub tau: Option<f64>,
    /// Cells per side M of the Phi grid [default: 40]
    #[arg(long)]
    pub cells: Option<usize>,
}

impl ModelArgs {
    /// The setup these flags describe, on top of the paper's defaults for `dim`.
    pub fn setup(&self, default_dim: u8) -> Result<Setup, Failure> {
        let dim = self.dim.unwrap_or(default_dim);
        let mut s = Setup::paper(dim);
        let set = |slot: &mut f64, v: Option<f64>| {
            if let Some(v) = v {
                *slot = v;
            }
        };
        set(&mut s.w, self.w);
        set(&mut s.dt, self.dt);
        set(&mut s.k, self.k);
        set(&mut s.amplitude, self.amplitude);
        set(&mut s.m_l, self.m_l);
        set(&mut s.m_s, self.m_s);
        set(&mut s.d_l, self.d_l);
        set(&mut s.d_s, self.d_s);
        set(&mut s.mu_l, self.mu_l);
        set(&mut s.mu_s, self.mu_s);
        set(&mut s.e_ll, self.e_ll);
        set(&mut s.e_ls, self.e_ls);
        set(&mut s.e_ss, self.e_ss);
        set(&mut s.t_end, self.t_end);
        set(&mut s.sample_every, self.sample_every);
        if let Some(f) = self.frequency {
            s.frequency = f;
            if f > 0.0 {
                s.average_over = 20.0 / f;
            }
        }
        set(&mut s.average_over, self.average_over);
        if s.tau > s.t_end {
            s.tau = s.t_end / 2.0;
        }
        set(&mut s.tau, self.tau);
        if let Some(c) = self.cells {
            s.cells = c;
        }
        if let Some(seed) = self.seed {
            s.seed = seed;
        }
        if dim == 1 && (self.rho_l.is_some() || self.rho_s.is_some()) {
            return Err(Failure::Usage(
                "area fractions are 2D; a 1D run takes --n-l and --n-s".into(),
            ));
        }
        if let Some(r) = self.rho_l {
            s.rho_l = Some(r);
        }
        if let Some(r) = self.rho_s {
            s.rho_s = Some(r);
        }
        if let Some(n) = self.n_l {
            s.n_l = Some(n);
            s.rho_l = None;
        }
        if let Some(n) = self.n_s {
            s.n_s = Some(n);
            s.rho_s = None;
        }
        Ok(s)
    }
}
