//! Snapshots restore bit-exactly; damaged ones are refused and change nothing.

mod common;
use common::{paper_default, Line, Paper2D, Small2D};
use shaketray_kernel::{Counts, Error, Params, PlacementOptions, SnapshotError};

fn snapshot_of(sys: &Paper2D) -> Vec<u8> {
    let mut buf = vec![0; sys.snapshot_size()];
    assert_eq!(sys.write_snapshot(&mut buf).unwrap(), buf.len());
    buf
}

#[test]
fn n_plus_n_steps_equal_2n_steps() {
    let mut straight = paper_default(5);
    let mut split = paper_default(5);
    split.step(300).unwrap();
    let buf = snapshot_of(&split);
    let mut restored = Paper2D::new_boxed();
    restored.restore_snapshot(&buf).unwrap();
    assert_eq!(restored.state_hash(), split.state_hash());
    restored.step(300).unwrap();
    straight.step(600).unwrap();
    assert_eq!(restored.state_hash(), straight.state_hash());
    assert_eq!(restored.step_count(), 600);
}

#[test]
fn damaged_snapshots_are_refused_and_nothing_is_loaded() {
    let mut sys = paper_default(2);
    sys.step(10).unwrap();
    let good = snapshot_of(&sys);
    let mut target = paper_default(9);
    let before = target.state_hash();
    let refuse = |target: &mut Paper2D, buf: &[u8]| target.restore_snapshot(buf).unwrap_err();

    assert_eq!(
        refuse(&mut target, &good[..good.len() - 1]),
        Error::Snapshot(SnapshotError::Truncated)
    );
    assert_eq!(
        refuse(&mut target, &good[..100]),
        Error::Snapshot(SnapshotError::Truncated)
    );
    let mut flipped = good.clone();
    flipped[5000] ^= 0x10;
    assert_eq!(
        refuse(&mut target, &flipped),
        Error::Snapshot(SnapshotError::Checksum)
    );
    let mut magic = good.clone();
    magic[0] = b'X';
    assert_eq!(
        refuse(&mut target, &magic),
        Error::Snapshot(SnapshotError::BadMagic)
    );
    let mut version = good.clone();
    version[8] = 2;
    assert!(matches!(
        refuse(&mut target, &version),
        Error::Snapshot(SnapshotError::Version {
            found: 2,
            expected: 1
        })
    ));
    assert_eq!(
        target.state_hash(),
        before,
        "a refused snapshot changed the target"
    );
    assert!(target.step(1).is_ok(), "the target still steps");

    // Another dimension, and a capacity too small for the snapshot.
    let mut line = Line::new_boxed();
    assert!(matches!(
        line.restore_snapshot(&good),
        Err(Error::Snapshot(SnapshotError::Dimension {
            found: 2,
            expected: 1
        }))
    ));
    let mut small = Small2D::new_boxed();
    assert!(matches!(
        small.restore_snapshot(&good),
        Err(Error::Snapshot(SnapshotError::Capacity {
            found: 2648,
            capacity: 512
        }))
    ));
    // A short buffer for writing.
    let mut short = vec![0; 10];
    assert!(matches!(
        sys.write_snapshot(&mut short),
        Err(Error::BufferTooSmall { .. })
    ));
}

#[test]
fn line_snapshot_round_trip() {
    let mut a = Line::new_boxed();
    a.init_block(
        &Params::paper_1d(),
        Counts {
            large: 6,
            small: 12,
        },
    )
    .unwrap();
    a.step(500).unwrap();
    let mut buf = vec![0; a.snapshot_size()];
    a.write_snapshot(&mut buf).unwrap();
    let mut b = Line::new_boxed();
    b.restore_snapshot(&buf).unwrap();
    a.step(500).unwrap();
    b.step(500).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
}

/// A restored system rebuilt at the saved neighbour reference holds the list the writer
/// held, so it rebuilds at the same steps and ends with the writer's counters; without it
/// the restore's own build shifts the later ones (which the test checks happens, so that
/// it can fail).
#[test]
fn a_restore_rebuilt_at_the_saved_reference_keeps_the_rebuild_schedule() {
    let mut params = Params::paper_2d();
    params.box_size = 10.0;
    let counts = params.counts_for_area_fractions(0.30, 0.25).unwrap();
    let fresh = || {
        let mut sys = Small2D::new_boxed();
        sys.init_random(&params, counts, 3, &PlacementOptions::default())
            .unwrap();
        sys
    };
    let total = 4000;
    let mut straight = fresh();
    straight.step(total).unwrap();
    let end = straight.counters();
    let mut shifted = 0;
    for cut in (150..total).step_by(350) {
        let mut first = fresh();
        first.step(cut).unwrap();
        let before = first.counters();
        let mut buf = vec![0; first.snapshot_size()];
        first.write_snapshot(&mut buf).unwrap();
        let mut reference = first.neighbour_reference().to_vec();
        let saved = reference.clone();

        let mut exact = Small2D::new_boxed();
        exact.restore_snapshot(&buf).unwrap();
        exact.rebuild_neighbours_at(&mut reference).unwrap();
        assert_eq!(reference, saved, "the reference comes back as it went");
        assert_eq!(exact.neighbour_reference(), &saved[..]);
        assert_eq!(exact.counters().listed_pairs, before.listed_pairs);
        exact.step(total - cut).unwrap();
        let c = exact.counters();
        assert_eq!(exact.state_hash(), straight.state_hash(), "cut at {cut}");
        assert_eq!(
            (
                before.neighbour_builds + c.neighbour_builds,
                before.neighbour_fallbacks + c.neighbour_fallbacks,
                c.listed_pairs
            ),
            (
                end.neighbour_builds,
                end.neighbour_fallbacks,
                end.listed_pairs
            ),
            "cut at {cut}"
        );

        let mut plain = Small2D::new_boxed();
        plain.restore_snapshot(&buf).unwrap();
        plain.step(total - cut).unwrap();
        assert_eq!(plain.state_hash(), straight.state_hash(), "cut at {cut}");
        if before.neighbour_builds + plain.counters().neighbour_builds != end.neighbour_builds {
            shifted += 1;
        }
    }
    assert!(shifted > 0, "a plain restore never moved a rebuild");

    // Refusals: a reference of another length, a system that is not ready.
    let mut sys = fresh();
    let mut short = vec![[0u64; 2]; 3];
    assert!(matches!(
        sys.rebuild_neighbours_at(&mut short),
        Err(Error::LengthMismatch { positions: 3, .. })
    ));
    let mut empty = Small2D::new_boxed();
    assert_eq!(empty.rebuild_neighbours_at(&mut []), Err(Error::NotReady));
    // Any reference is safe: a far one only makes the next step rebuild.
    let mut far: Vec<[u64; 2]> = sys
        .coordinates()
        .iter()
        .map(|q| [q[0] ^ (1 << 63), q[1]])
        .collect();
    let mut twin = fresh();
    sys.rebuild_neighbours_at(&mut far).unwrap();
    sys.step(500).unwrap();
    twin.step(500).unwrap();
    assert_eq!(sys.state_hash(), twin.state_hash());
}
