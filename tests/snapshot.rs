//! Snapshots restore bit-exactly; damaged ones are refused and change nothing.

mod common;
use common::{boxed, paper_default, Line, Paper2D, Small2D};
use shaketray_kernel::{Counts, Error, Params, SnapshotError};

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
    let mut restored = boxed::<Paper2D>();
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
    let mut line = boxed::<Line>();
    assert!(matches!(
        line.restore_snapshot(&good),
        Err(Error::Snapshot(SnapshotError::Dimension {
            found: 2,
            expected: 1
        }))
    ));
    let mut small = boxed::<Small2D>();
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
    let mut a = boxed::<Line>();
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
    let mut b = boxed::<Line>();
    b.restore_snapshot(&buf).unwrap();
    a.step(500).unwrap();
    b.step(500).unwrap();
    assert_eq!(a.state_hash(), b.state_hash());
}
