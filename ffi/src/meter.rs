//! The per-dimension observer a handle samples after every step: none in 2D, the kernel's
//! `AgglutinationMeter` over [tau, T] in 1D, and what it answers.

use shaketray_kernel::{AgglutinationMeter, Clock, Error, System};

use crate::engine::Config;
use crate::message::{fail, Failure};

/// Most L particles a 1D handle's agglutination meter holds (its reference offsets).
pub(crate) use shaketray_kernel::tiers::METER_CAPACITY;

/// The 1D meter's answer.
pub(crate) enum Reading {
    /// A 2D system has no meter.
    NotLine,
    /// No state yet (or the last one failed to load).
    NoState,
    /// Fewer than two L particles: x_ave^L is undefined.
    TooFew(usize),
    /// More L particles than the meter holds.
    TooMany(usize),
    /// The L particles are not numbered along the line: particle `.0` is out of order.
    LineOrder(usize),
    Meter {
        samples: u64,
        mean_spacing: Option<f64>,
        msd: Option<f64>,
    },
}

/// The per-dimension observer sampled after every step.
pub(crate) trait Meter<const D: usize> {
    fn off() -> Self;
    /// Start over on a new state (and sample it if it lies in the window).
    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
        cfg: &Config,
    ) -> Result<(), Error>;
    /// Step `sys`, sampling the meter after every step when it runs.
    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<D, N, G, P>,
        steps: u64,
        clock: &mut C,
    ) -> Result<(), Error>;
    fn reading(&self) -> Reading;
    /// Bytes of the saved state (0 when no meter runs).
    fn saved_size(&self) -> usize;
    fn save(&self, buf: &mut [u8]) -> Result<usize, Error>;
    /// Take over the saved state in `buf` if it continues `sys`; otherwise change nothing.
    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<D, N, G, P>,
        buf: &[u8],
    ) -> Result<(), Failure>;
}

/// 2D: no meter.
pub(crate) struct NoMeter;

impl Meter<2> for NoMeter {
    fn off() -> Self {
        NoMeter
    }
    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        _: &System<2, N, G, P>,
        _: &Config,
    ) -> Result<(), Error> {
        Ok(())
    }
    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<2, N, G, P>,
        steps: u64,
        clock: &mut C,
    ) -> Result<(), Error> {
        sys.step_timed(steps, clock)
    }
    fn reading(&self) -> Reading {
        Reading::NotLine
    }
    fn saved_size(&self) -> usize {
        0
    }
    fn save(&self, _: &mut [u8]) -> Result<usize, Error> {
        Err(Error::WrongDimension { needs: 1, have: 2 })
    }
    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        _: &System<2, N, G, P>,
        _: &[u8],
    ) -> Result<(), Failure> {
        Err(Error::WrongDimension { needs: 1, have: 2 }.into())
    }
}

/// 1D: the kernel's `AgglutinationMeter` over [tau, T], when the state allows one.
// The meter lives in the handle's memory; boxing it would allocate.
#[allow(clippy::large_enum_variant)]
pub(crate) enum LineMeter {
    Off,
    TooFew(usize),
    TooMany(usize),
    /// An explicit state whose L particles are out of line order (particle `.0`).
    LineOrder(usize),
    On(AgglutinationMeter<METER_CAPACITY>),
}

impl Meter<1> for LineMeter {
    fn off() -> Self {
        LineMeter::Off
    }

    fn start<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
        cfg: &Config,
    ) -> Result<(), Error> {
        let large = sys.counts().large;
        *self = if large < 2 {
            LineMeter::TooFew(large)
        } else if large > METER_CAPACITY {
            LineMeter::TooMany(large)
        } else if let Err(Error::LineOrder { index }) = sys.large_spacing() {
            // x_ave^L (Eq. 8) is not defined for it; the state itself steps as any other.
            LineMeter::LineOrder(index)
        } else {
            LineMeter::On(AgglutinationMeter::new(
                cfg.settings.meter_start,
                cfg.settings.meter_end,
                sys.params().dt,
            )?)
        };
        // The initial state, if it lies in the window.
        match self {
            LineMeter::On(m) => m.sample(sys),
            _ => Ok(()),
        }
    }

    fn step<const N: usize, const G: usize, const P: usize, C: Clock>(
        &mut self,
        sys: &mut System<1, N, G, P>,
        steps: u64,
        clock: &mut C,
    ) -> Result<(), Error> {
        match self {
            LineMeter::On(m) => sys.step_with_meter(steps, m, clock),
            _ => sys.step_timed(steps, clock),
        }
    }

    fn reading(&self) -> Reading {
        match self {
            LineMeter::Off => Reading::NoState,
            LineMeter::TooFew(n) => Reading::TooFew(*n),
            LineMeter::TooMany(n) => Reading::TooMany(*n),
            LineMeter::LineOrder(i) => Reading::LineOrder(*i),
            LineMeter::On(m) => Reading::Meter {
                samples: m.samples(),
                mean_spacing: m.mean_spacing(),
                msd: m.msd(),
            },
        }
    }

    fn saved_size(&self) -> usize {
        match self {
            LineMeter::On(m) => m.encoded_size(),
            _ => 0,
        }
    }

    fn save(&self, buf: &mut [u8]) -> Result<usize, Error> {
        match self {
            LineMeter::On(m) => m.encode(buf),
            _ => Err(Error::NotReady),
        }
    }

    fn restore<const N: usize, const G: usize, const P: usize>(
        &mut self,
        sys: &System<1, N, G, P>,
        buf: &[u8],
    ) -> Result<(), Failure> {
        let LineMeter::On(now) = self else {
            return Err(Error::NotReady.into());
        };
        let saved = AgglutinationMeter::<METER_CAPACITY>::decode(buf)?;
        if saved.window_steps() != now.window_steps() {
            let ((a, b), (c, d)) = (saved.window_steps(), now.window_steps());
            return Err(fail!(
                SnapshotIncompatible,
                "the saved meter's window is steps {a}..={b}, this system's {c}..={d} \
                 (another tau, T or dt)"
            ));
        }
        saved.check_continues(sys)?;
        *now = saved;
        Ok(())
    }
}
