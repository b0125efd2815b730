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
mod tests {
    extern crate std;
    use super::*;
    use std::string::ToString;

    #[test]
    fn errors_are_core_errors_and_a_snapshot_error_is_the_source() {
        use core::error::Error as _;
        let e = Error::Snapshot(SnapshotError::Checksum);
        let source = e.source().expect("a snapshot error is the source");
        assert_eq!(source.to_string(), SnapshotError::Checksum.to_string());
        assert!(Error::NotReady.source().is_none());
        let boxed: std::boxed::Box<dyn core::error::Error> = std::boxed::Box::new(Error::NotReady);
        assert_eq!(boxed.to_string(), Error::NotReady.to_string());
    }

    /// One value of every variant, with what its message must say: the field or sum that
    /// is wrong, its value, and the allowed range (or the limit it passed).
    fn table() -> std::vec::Vec<(Error, &'static [&'static str])> {
        let snapshot = |e| Error::Snapshot(e);
        let cases: std::vec::Vec<(Error, &'static [&'static str])> = std::vec![
            (
                Error::NotFinite {
                    field: Field::TimeStep,
                    value: f64::NAN
                },
                &["time step dt", "NaN", "finite"],
            ),
            (
                Error::NotPositive {
                    field: Field::MassSmall,
                    value: -2.0
                },
                &["mass m_S", "-2", "> 0"],
            ),
            (
                Error::Negative {
                    field: Field::TrayFrictionLarge,
                    value: -1.5
                },
                &["tray friction mu_L", "-1.5", ">= 0"],
            ),
            (
                Error::RestitutionOutOfRange {
                    field: Field::RestitutionSS,
                    value: 1.5
                },
                &["restitution e_SS", "1.5", "(0, 1]"],
            ),
            (
                Error::RestitutionAsymmetric {
                    e_ls: 0.5,
                    e_sl: 0.4
                },
                &["e_LS = 0.5", "e_SL = 0.4", "symmetric"],
            ),
            (
                Error::BoxTooSmall {
                    box_size: 1.5,
                    min: 2.0
                },
                &["box size W = 1.5", "2 cm", "exceed"],
            ),
            (
                Error::TimeStepTooCoarse {
                    dt: 0.01,
                    contact_time: 0.02,
                    steps_per_contact: 2.0
                },
                &["dt = 0.01", "0.02 s", "2.0 steps", "at least 10"],
            ),
            (
                Error::CapacityExceeded {
                    requested: 9000,
                    capacity: 8192
                },
                &["9000 particles", "capacity is 8192"],
            ),
            (
                Error::GridCapacityExceeded {
                    requested: 12800,
                    capacity: 8192
                },
                &["12800 cells", "grid capacity is 8192"],
            ),
            (
                Error::AreaFraction {
                    field: Field::AreaFractionLarge,
                    value: 1.2
                },
                &["area fraction rho_L", "1.2", "[0, 1)"],
            ),
            (
                Error::AreaFractionSum {
                    rho_large: 0.9,
                    rho_small: 0.5,
                    limit: 0.9069
                },
                &["rho_L + rho_S", "0.9 + 0.5 = 1.4", "below 0.9069"],
            ),
            (
                Error::OutOfRange {
                    field: Field::OverlapLimit,
                    value: 1.5,
                    allowed: "(0, 1)"
                },
                &["overlap limit", "1.5", "outside (0, 1)"],
            ),
            (
                Error::SkinTooLarge {
                    skin: 30.0,
                    max: 9.5
                },
                &["neighbour skin = 30 cm", "at most 9.5 cm"],
            ),
            (
                Error::Window {
                    start: 200.0,
                    end: 100.0
                },
                &["averaging window [tau, T] = [200, 100] s", "0 <= tau <= T"],
            ),
            (
                Error::StepCountOverflow {
                    step: u64::MAX - 1,
                    steps: 5
                },
                &[
                    "n = 18446744073709551614",
                    "5 steps",
                    "18446744073709551615"
                ],
            ),
            (
                Error::LineOrder { index: 7 },
                &["particle 7", "order along the line"],
            ),
            (
                Error::TooDense {
                    filled: 0.95,
                    limit: 0.9069
                },
                &["0.9500", "0.9069"],
            ),
            (
                Error::PlacementFailed {
                    max_overlap: 0.2,
                    tolerance: 0.01,
                    iterations: 100
                },
                &["100 relaxation", "0.2000", "tolerance 0.01"],
            ),
            (
                Error::BlockDoesNotFit {
                    needed: 30.0,
                    box_size: 20.0
                },
                &["30 cm", "W = 20 cm"],
            ),
            (
                Error::LengthMismatch {
                    species: 3,
                    positions: 2,
                    velocities: 3
                },
                &["3 species", "2 positions", "3 velocities", "equal"],
            ),
            (
                Error::SpeciesCode { index: 7, code: 2 },
                &["species[7] = 2", "0 (L) and 1 (S)"],
            ),
            (
                Error::StateNotFinite {
                    field: Field::Velocity,
                    index: 4
                },
                &["velocity of particle 4", "not finite"],
            ),
            (
                Error::NonFinite {
                    step: 12,
                    particle: 3
                },
                &["step 12", "particle 3", "non-finite"],
            ),
            (
                Error::DeepOverlap {
                    step: 5,
                    i: 1,
                    j: 2,
                    overlap: 0.95,
                    limit: 0.9
                },
                &["step 5", "particles 1 and 2", "0.95 cm", "limit of 0.9 cm"],
            ),
            (
                Error::RunawayStep {
                    step: 9,
                    particle: 0
                },
                &["step 9", "particle 0", "tenth of the shortest contact"],
            ),
            (
                Error::Crowded {
                    step: 3,
                    particle: 6
                },
                &["step 3", "particle 6", "neighbour-pair capacity"],
            ),
            (Error::NotReady, &["not initialised", "failed"]),
            (
                Error::WrongDimension { needs: 1, have: 2 },
                &["needs a 1D system", "this one is 2D"],
            ),
            (
                Error::TooFewParticles { needed: 2, have: 1 },
                &["at least 2 large", "has 1"],
            ),
            (
                Error::BufferTooSmall {
                    needed: 100,
                    have: 10
                },
                &["100 needed", "10 given"],
            ),
            (snapshot(SnapshotError::Truncated), &["truncated"]),
            (snapshot(SnapshotError::BadMagic), &["bad magic"]),
            (
                snapshot(SnapshotError::Version {
                    found: 2,
                    expected: 1
                }),
                &["version 2", "reads version 1"],
            ),
            (
                snapshot(SnapshotError::Dimension {
                    found: 1,
                    expected: 2
                }),
                &["1D system", "this system is 2D"],
            ),
            (
                snapshot(SnapshotError::Capacity {
                    found: 9000,
                    capacity: 8192
                }),
                &["9000 particles", "capacity of 8192"],
            ),
            (snapshot(SnapshotError::Checksum), &["checksum"]),
            (snapshot(SnapshotError::Invalid), &["invalid state"]),
            (
                snapshot(SnapshotError::Population {
                    found: 5,
                    expected: 6
                }),
                &["follows 5 large", "has 6"],
            ),
            (
                snapshot(SnapshotError::Samples {
                    found: 3,
                    expected: 4,
                    step: 10
                }),
                &["holds 3 samples", "step 10 holds 4"],
            ),
        ];
        cases
    }

    /// Which variant a value is; no wildcard, so a new variant does not compile until it
    /// has a name here (and then a row in the table, which the test counts).
    fn variant(e: &Error) -> &'static str {
        match e {
            Error::NotFinite { .. } => "NotFinite",
            Error::NotPositive { .. } => "NotPositive",
            Error::Negative { .. } => "Negative",
            Error::RestitutionOutOfRange { .. } => "RestitutionOutOfRange",
            Error::RestitutionAsymmetric { .. } => "RestitutionAsymmetric",
            Error::BoxTooSmall { .. } => "BoxTooSmall",
            Error::TimeStepTooCoarse { .. } => "TimeStepTooCoarse",
            Error::CapacityExceeded { .. } => "CapacityExceeded",
            Error::GridCapacityExceeded { .. } => "GridCapacityExceeded",
            Error::AreaFraction { .. } => "AreaFraction",
            Error::AreaFractionSum { .. } => "AreaFractionSum",
            Error::OutOfRange { .. } => "OutOfRange",
            Error::SkinTooLarge { .. } => "SkinTooLarge",
            Error::Window { .. } => "Window",
            Error::StepCountOverflow { .. } => "StepCountOverflow",
            Error::LineOrder { .. } => "LineOrder",
            Error::TooDense { .. } => "TooDense",
            Error::PlacementFailed { .. } => "PlacementFailed",
            Error::BlockDoesNotFit { .. } => "BlockDoesNotFit",
            Error::LengthMismatch { .. } => "LengthMismatch",
            Error::SpeciesCode { .. } => "SpeciesCode",
            Error::StateNotFinite { .. } => "StateNotFinite",
            Error::NonFinite { .. } => "NonFinite",
            Error::DeepOverlap { .. } => "DeepOverlap",
            Error::RunawayStep { .. } => "RunawayStep",
            Error::Crowded { .. } => "Crowded",
            Error::NotReady => "NotReady",
            Error::WrongDimension { .. } => "WrongDimension",
            Error::TooFewParticles { .. } => "TooFewParticles",
            Error::BufferTooSmall { .. } => "BufferTooSmall",
            Error::Snapshot(s) => match s {
                SnapshotError::Truncated => "Snapshot::Truncated",
                SnapshotError::BadMagic => "Snapshot::BadMagic",
                SnapshotError::Version { .. } => "Snapshot::Version",
                SnapshotError::Dimension { .. } => "Snapshot::Dimension",
                SnapshotError::Capacity { .. } => "Snapshot::Capacity",
                SnapshotError::Checksum => "Snapshot::Checksum",
                SnapshotError::Invalid => "Snapshot::Invalid",
                SnapshotError::Population { .. } => "Snapshot::Population",
                SnapshotError::Samples { .. } => "Snapshot::Samples",
            },
        }
    }

    /// The number of names in [`variant`]: keep it equal to that match's arms.
    const VARIANTS: usize = 39;

    #[test]
    fn every_message_names_what_is_wrong_its_value_and_the_allowed_range() {
        let table = table();
        let mut seen: std::vec::Vec<&str> = table.iter().map(|(e, _)| variant(e)).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen.len(), VARIANTS, "one row per variant: {seen:?}");
        assert_eq!(table.len(), VARIANTS, "one row per variant");
        for (e, parts) in &table {
            let text = e.to_string();
            for part in *parts {
                assert!(
                    text.contains(part),
                    "{}: {text:?} lacks {part:?}",
                    variant(e)
                );
            }
        }
    }

    #[test]
    fn the_messages_of_the_reported_mistakes() {
        // The three: each names the real field or sum.
        let params = crate::Params::paper_2d();
        let sum = params.counts_for_area_fractions(0.9, 0.5).unwrap_err();
        assert!(
            sum.to_string()
                .starts_with("rho_L + rho_S = 0.9 + 0.5 = 1.4"),
            "{sum}"
        );
        let mut sys = crate::System::<2, 8, 8, 48>::new();
        let limit = sys.set_overlap_limit(1.5).unwrap_err().to_string();
        assert_eq!(limit, "overlap limit = 1.5 is outside (0, 1)");
        let dt = crate::AgglutinationMeter::<4>::new(100.0, 200.0, -1e-4).unwrap_err();
        assert_eq!(
            dt.to_string(),
            "time step dt = -0.0001 must be positive (> 0)"
        );
        let window = crate::AgglutinationMeter::<4>::new(200.0, 100.0, 1e-4).unwrap_err();
        assert!(window.to_string().contains("[200, 100]"), "{window}");
    }
}
