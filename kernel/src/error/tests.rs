//! The message table over every `Error` variant (in the crate, so the match stays exhaustive).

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
