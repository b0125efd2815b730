//! Typed errors. Every fallible kernel call returns one of these; none of them panics.

use core::fmt;

/// Which quantity a parameter error is about (used in messages and by the C ABI).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Field {
    BoxSize,
    TimeStep,
    Stiffness,
    Amplitude,
    Frequency,
    MassLarge,
    MassSmall,
    DiameterLarge,
    DiameterSmall,
    TrayFrictionLarge,
    TrayFrictionSmall,
    RestitutionLL,
    RestitutionLS,
    RestitutionSS,
    AreaFractionLarge,
    AreaFractionSmall,
    PlacementTolerance,
    Skin,
    OverlapLimit,
    Position,
    Velocity,
    Cells,
    Window,
}

impl Field {
    /// The name a user knows the field by (as in `MODEL.md`).
    pub const fn name(self) -> &'static str {
        match self {
            Field::BoxSize => "box size W",
            Field::TimeStep => "time step dt",
            Field::Stiffness => "elastic constant k",
            Field::Amplitude => "tray amplitude A",
            Field::Frequency => "tray frequency nu",
            Field::MassLarge => "mass m_L",
            Field::MassSmall => "mass m_S",
            Field::DiameterLarge => "diameter D_L",
            Field::DiameterSmall => "diameter D_S",
            Field::TrayFrictionLarge => "tray friction mu_L",
            Field::TrayFrictionSmall => "tray friction mu_S",
            Field::RestitutionLL => "restitution e_LL",
            Field::RestitutionLS => "restitution e_LS",
            Field::RestitutionSS => "restitution e_SS",
            Field::AreaFractionLarge => "area fraction rho_L",
            Field::AreaFractionSmall => "area fraction rho_S",
            Field::PlacementTolerance => "placement overlap tolerance",
            Field::Skin => "neighbour skin",
            Field::OverlapLimit => "overlap limit",
            Field::Position => "position",
            Field::Velocity => "velocity",
            Field::Cells => "cell count M",
            Field::Window => "averaging window",
        }
    }
}

/// Everything that can go wrong, as a value. New kinds of failure may be added in any
/// release, so a `match` needs a `_` arm.
#[derive(Clone, Copy, Debug, PartialEq)]
#[non_exhaustive]
pub enum Error {
    /// A parameter is NaN or infinite.
    NotFinite { field: Field, value: f64 },
    /// A parameter that must be > 0 is not.
    NotPositive { field: Field, value: f64 },
    /// A parameter that must be >= 0 is negative.
    Negative { field: Field, value: f64 },
    /// A coefficient of restitution outside (0, 1].
    RestitutionOutOfRange { field: Field, value: f64 },
    /// e_LS and e_SL differ.
    RestitutionAsymmetric { e_ls: f64, e_sl: f64 },
    /// The box is too small for the minimum-image convention (W must exceed 2 D_max).
    BoxTooSmall { box_size: f64, min: f64 },
    /// dt resolves the shortest contact with fewer than `MIN_STEPS_PER_CONTACT` steps.
    TimeStepTooCoarse {
        dt: f64,
        contact_time: f64,
        steps_per_contact: f64,
    },
    /// More particles requested than the compile-time capacity holds.
    CapacityExceeded { requested: usize, capacity: usize },
    /// The M x M grid needs more cells than the system's grid capacity.
    GridCapacityExceeded { requested: usize, capacity: usize },
    /// An area fraction outside [0, 1).
    AreaFraction { field: Field, value: f64 },
    /// Area fractions whose sum rho_L + rho_S reaches the hexagonal packing `limit`: no
    /// placement can reach it without overlap.
    AreaFractionSum {
        rho_large: f64,
        rho_small: f64,
        limit: f64,
    },
    /// A setting outside its allowed range, written as an interval (e.g. "(0, 1)").
    OutOfRange {
        field: Field,
        value: f64,
        allowed: &'static str,
    },
    /// A neighbour skin so large that a cutoff would reach W/2, where the minimum image
    /// stops being unique: at most `max` cm in this box.
    SkinTooLarge { skin: f64, max: f64 },
    /// The 1D averaging window [tau, T] is not 0 <= tau <= T with both finite.
    Window { start: f64, end: f64 },
    /// A step count n + steps past `u64::MAX`: t = n dt would wrap back to 0.
    StepCountOverflow { step: u64, steps: u64 },
    /// The L particles of a 1D state are not numbered in their order along the line (by
    /// index, starting anywhere, once around), which x_ave^L (Eq. 8) needs: particle
    /// `index` (an L) does not follow the L before it.
    LineOrder { index: usize },
    /// The particles would cover more of the box than any placement reaches (the
    /// hexagonal packing 0.9069 in 2D, the whole line in 1D).
    TooDense { filled: f64, limit: f64 },
    /// The placement could not bring the largest overlap under the tolerance (both as
    /// fractions of the pair's smaller diameter).
    PlacementFailed {
        max_overlap: f64,
        tolerance: f64,
        iterations: u32,
    },
    /// The 1D block state does not fit on the line.
    BlockDoesNotFit { needed: f64, box_size: f64 },
    /// Explicit-state slices have different lengths.
    LengthMismatch {
        species: usize,
        positions: usize,
        velocities: usize,
    },
    /// An explicit-state species code is neither 0 (L) nor 1 (S).
    SpeciesCode { index: usize, code: u8 },
    /// An explicit-state value is NaN or infinite.
    StateNotFinite { field: Field, index: usize },
    /// A step produced a non-finite velocity or force.
    NonFinite { step: u64, particle: usize },
    /// Two particles overlap by more than the overlap limit (default: 0.9 of their contact distance).
    DeepOverlap {
        step: u64,
        i: usize,
        j: usize,
        overlap: f64,
        limit: f64,
    },
    /// A particle moved more than a tenth of the shortest contact distance in one step.
    RunawayStep { step: u64, particle: usize },
    /// The touching pairs alone overflow the neighbour-pair capacity.
    Crowded { step: u64, particle: usize },
    /// The system was never initialised, or an earlier step failed.
    NotReady,
    /// An observable that exists only in the other dimension.
    WrongDimension { needs: usize, have: usize },
    /// A quantity needs more particles of a species than the state has.
    TooFewParticles { needed: usize, have: usize },
    /// A caller buffer is too small.
    BufferTooSmall { needed: usize, have: usize },
    /// A snapshot could not be decoded.
    Snapshot(SnapshotError),
}

/// Why a snapshot was refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SnapshotError {
    /// Shorter than its header says.
    Truncated,
    /// Does not start with the shaketray magic.
    BadMagic,
    /// Written by another format version.
    Version { found: u32, expected: u32 },
    /// Written for the other dimension.
    Dimension { found: u32, expected: u32 },
    /// Holds more particles than this system's capacity.
    Capacity { found: u64, capacity: u64 },
    /// The checksum does not match the contents (bit flip, corruption).
    Checksum,
    /// The contents decode to an invalid state (bad species, invalid params...).
    Invalid,
    /// A restored 1D meter follows another number of L particles than the system it
    /// samples.
    Population { found: u64, expected: u64 },
    /// A restored 1D meter has taken another number of samples than a meter that
    /// continues the system's step (it was saved at another step, or for another window).
    Samples {
        found: u64,
        expected: u64,
        step: u64,
    },
}

impl fmt::Display for SnapshotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            SnapshotError::Truncated => write!(f, "snapshot is truncated"),
            SnapshotError::BadMagic => write!(f, "not a shaketray snapshot (bad magic)"),
            SnapshotError::Version { found, expected } => {
                write!(
                    f,
                    "snapshot format version {found}, this build reads version {expected}"
                )
            }
            SnapshotError::Dimension { found, expected } => {
                write!(
                    f,
                    "snapshot is of a {found}D system, this system is {expected}D"
                )
            }
            SnapshotError::Capacity { found, capacity } => write!(
                f,
                "snapshot holds {found} particles, more than this system's capacity of {capacity}"
            ),
            SnapshotError::Checksum => write!(f, "snapshot checksum mismatch (corrupted)"),
            SnapshotError::Invalid => write!(f, "snapshot decodes to an invalid state"),
            SnapshotError::Population { found, expected } => write!(
                f,
                "the restored 1D meter follows {found} large particles, the system has {expected}"
            ),
            SnapshotError::Samples {
                found,
                expected,
                step,
            } => write!(
                f,
                "the restored 1D meter holds {found} samples, a meter that continues step \
                 {step} holds {expected} (it was saved at another step)"
            ),
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Error::NotFinite { field, value } => {
                write!(f, "{} = {value} is not finite; it must be a finite number", field.name())
            }
            Error::NotPositive { field, value } => {
                write!(f, "{} = {value} must be positive (> 0)", field.name())
            }
            Error::Negative { field, value } => {
                write!(f, "{} = {value} must not be negative (>= 0)", field.name())
            }
            Error::RestitutionOutOfRange { field, value } => {
                write!(f, "{} = {value} is outside (0, 1]", field.name())
            }
            Error::RestitutionAsymmetric { e_ls, e_sl } => {
                write!(f, "restitution matrix is not symmetric: e_LS = {e_ls}, e_SL = {e_sl}")
            }
            Error::BoxTooSmall { box_size, min } => write!(
                f,
                "box size W = {box_size} cm is too small: it must exceed twice the largest diameter ({min} cm)"
            ),
            Error::TimeStepTooCoarse { dt, contact_time, steps_per_contact } => write!(
                f,
                "time step dt = {dt} s resolves the shortest contact ({contact_time} s) with only \
                 {steps_per_contact:.1} steps; at least 10 are needed"
            ),
            Error::CapacityExceeded { requested, capacity } => write!(
                f,
                "{requested} particles requested, but this system's capacity is {capacity}"
            ),
            Error::GridCapacityExceeded { requested, capacity } => write!(
                f,
                "{requested} cells requested, but this system's grid capacity is {capacity}"
            ),
            Error::AreaFraction { field, value } => {
                write!(f, "{} = {value} is outside [0, 1)", field.name())
            }
            Error::AreaFractionSum { rho_large, rho_small, limit } => write!(
                f,
                "rho_L + rho_S = {rho_large} + {rho_small} = {} is denser than the initializer \
                 can place without overlap: the sum must stay below {limit:.4} (the hexagonal \
                 packing)",
                rho_large + rho_small
            ),
            Error::OutOfRange { field, value, allowed } => {
                write!(f, "{} = {value} is outside {allowed}", field.name())
            }
            Error::SkinTooLarge { skin, max } => write!(
                f,
                "neighbour skin = {skin} cm is too large for this box: it must be at most {max} cm \
                 ((W/2 - D_max)/2, so that every cutoff stays below W/2)"
            ),
            Error::Window { start, end } => write!(
                f,
                "averaging window [tau, T] = [{start}, {end}] s: it needs 0 <= tau <= T, both \
                 finite"
            ),
            Error::StepCountOverflow { step, steps } => write!(
                f,
                "step count n = {step} plus {steps} steps would pass the largest step count \
                 {}; refused, nothing was stepped (t = n dt would wrap back to 0)",
                u64::MAX
            ),
            Error::LineOrder { index } => write!(
                f,
                "the large particles are not numbered in their order along the line: particle \
                 {index} does not follow the one before it; x_ave^L (Eq. 8) needs them numbered \
                 along the line (as the block and random 1D states are)"
            ),
            Error::TooDense { filled, limit } => write!(
                f,
                "the particles would cover {filled:.4} of the box (or line), more than any \
                 placement can reach ({limit:.4}); refused without trying"
            ),
            Error::PlacementFailed { max_overlap, tolerance, iterations } => write!(
                f,
                "placement failed: after {iterations} relaxation iterations the largest overlap is \
                 {max_overlap:.4} of the smaller diameter, above the tolerance {tolerance} (the \
                 density is past what the initializer can place without overlap)"
            ),
            Error::BlockDoesNotFit { needed, box_size } => write!(
                f,
                "the 1D block state needs {needed} cm of line but W = {box_size} cm"
            ),
            Error::LengthMismatch { species, positions, velocities } => write!(
                f,
                "explicit state has {species} species, {positions} positions and {velocities} velocities; \
                 they must be equal"
            ),
            Error::SpeciesCode { index, code } => {
                write!(f, "species[{index}] = {code}: the codes are 0 (L) and 1 (S)")
            }
            Error::StateNotFinite { field, index } => {
                write!(f, "explicit state: {} of particle {index} is not finite", field.name())
            }
            Error::NonFinite { step, particle } => write!(
                f,
                "step {step}: particle {particle} got a non-finite velocity or force (dt too coarse?)"
            ),
            Error::DeepOverlap { step, i, j, overlap, limit } => write!(
                f,
                "step {step}: particles {i} and {j} overlap by {overlap} cm, deeper than the limit of \
                 {limit} cm (dt too coarse, or an overlapping state)"
            ),
            Error::RunawayStep { step, particle } => write!(
                f,
                "step {step}: particle {particle} moved more than a tenth of the shortest contact \
                 distance in one step (dt too coarse or a blow-up)"
            ),
            Error::Crowded { step, particle } => write!(
                f,
                "step {step}: the pairs in contact overflow the neighbour-pair capacity at particle \
                 {particle} (a state overlapped far outside the model, or a capacity too small)"
            ),
            Error::NotReady => write!(f, "system is not initialised, or an earlier step failed"),
            Error::WrongDimension { needs, have } => {
                write!(f, "this quantity needs a {needs}D system, this one is {have}D")
            }
            Error::TooFewParticles { needed, have } => {
                write!(f, "needs at least {needed} large particles, the system has {have}")
            }
            Error::BufferTooSmall { needed, have } => {
                write!(f, "buffer too small: {needed} needed, {have} given")
            }
            Error::Snapshot(e) => write!(f, "{e}"),
        }
    }
}

impl core::error::Error for SnapshotError {}

impl core::error::Error for Error {
    fn source(&self) -> Option<&(dyn core::error::Error + 'static)> {
        match self {
            Error::Snapshot(e) => Some(e),
            _ => None,
        }
    }
}

impl From<SnapshotError> for Error {
    fn from(e: SnapshotError) -> Self {
        Error::Snapshot(e)
    }
}

#[cfg(test)]
mod tests;
