//! Unit tests of the neighbour list (the crate-private parts; `kernel/tests/` holds the rest).

use super::{isqrt, sort_ascending, Neighbours, OWNER_BITS, OWNER_MASK};
use crate::contact::PairLaw;
use crate::rng::SplitMix64;
use crate::torus::Spread;
use crate::torus::Torus;

const N: usize = 64;
type Small = Neighbours<2, N, 256, 1024>;

/// Both species of diameter 1 cm: every pair's reach is 1 cm.
fn laws() -> [[PairLaw; 2]; 2] {
    let law = PairLaw {
        reach: 1.0,
        reach_sq: 1.0,
        damping: 0.0,
        max_overlap: 0.5,
    };
    [[law; 2]; 2]
}

/// `n` random points on a torus of side 10 cm, species alternating.
fn scatter(n: usize, seed: u64) -> (Torus, [[u64; 2]; N], [u8; N]) {
    let torus = Torus::new(10.0);
    let mut rng = SplitMix64::new(seed);
    let mut pos = [[0u64; 2]; N];
    let mut species = [0u8; N];
    for i in 0..n {
        pos[i] = [rng.next_u64(), rng.next_u64()];
        species[i] = (i % 2) as u8;
    }
    (torus, pos, species)
}

fn distance(torus: &Torus, a: &[u64; 2], b: &[u64; 2]) -> f64 {
    let dx = torus.displacement(a[0], b[0]);
    let dy = torus.displacement(a[1], b[1]);
    libm::sqrt(dx * dx + dy * dy)
}

#[test]
fn rows_hold_every_pair_within_reach_plus_skin_ascending() {
    let n = 60;
    let skin = 0.3;
    let (torus, pos, species) = scatter(n, 7);
    let mut nbr = Small::new();
    let pairs = nbr
        .build(&pos, &species[..n], &torus, &laws(), 1.0, skin)
        .unwrap();
    assert_eq!(pairs, nbr.pair_count(n));
    assert_eq!(nbr.held_skin(), skin);
    let mut listed = 0;
    for i in 0..n {
        let row = nbr.row(i);
        assert!(row.windows(2).all(|w| w[0] < w[1]), "row {i} not ascending");
        assert!(row.iter().all(|&j| j as usize > i && (j as usize) < n));
        for j in i + 1..n {
            let d = distance(&torus, &pos[i], &pos[j]);
            let in_row = row.contains(&(j as u32));
            // Every pair within the cutoff is listed; a listed one lies within it, up
            // to the block test's slack (a few 1e-8 cm here).
            if d < 1.0 + skin {
                assert!(in_row, "pair ({i}, {j}) at {d} cm missing");
            }
            if in_row {
                assert!(d < 1.0 + skin + 1e-6, "pair ({i}, {j}) at {d} cm listed");
            }
        }
        listed += row.len();
    }
    assert_eq!(listed, pairs);
    // The flat walk names each pair's row and species combination.
    for k in 0..pairs {
        let owner = nbr.owners[k];
        let (i, j) = ((owner & OWNER_MASK) as usize, nbr.partners[k] as usize);
        assert!(nbr.row(i).contains(&(j as u32)));
        let kind = 2 * species[i] as u32 + species[j] as u32;
        assert_eq!(owner >> OWNER_BITS, kind);
    }
    assert!(
        pairs > 0,
        "the scatter must list some pairs for the test to mean anything"
    );
}

#[test]
fn the_list_covers_until_a_particle_moves_half_the_skin() {
    let n = 40;
    let skin = 0.4;
    let (torus, mut pos, species) = scatter(n, 3);
    let mut nbr = Small::new();
    nbr.build(&pos, &species[..n], &torus, &laws(), 1.0, skin)
        .unwrap();
    let spread_of = |nbr: &Small, pos: &[[u64; 2]; N]| {
        let mut spread = Spread::<2>::EMPTY;
        for i in 0..n {
            let moved = nbr.moved(i, &pos[i]);
            for a in 0..2 {
                spread.include(a, moved[a]);
            }
        }
        spread
    };
    assert!(nbr.covers(&spread_of(&nbr, &pos), torus.unit, &pos[..n]));
    // Everyone moving together does not count.
    let common = torus.units(1.0).unwrap();
    for q in pos.iter_mut().take(n) {
        q[0] = Torus::shift(q[0], common);
    }
    assert!(nbr.covers(&spread_of(&nbr, &pos), torus.unit, &pos[..n]));
    // One particle a whole skin off the others does.
    pos[5][1] = Torus::shift(pos[5][1], torus.units(skin).unwrap());
    assert!(!nbr.covers(&spread_of(&nbr, &pos), torus.unit, &pos[..n]));
    // An invalidated list covers nothing.
    nbr.invalidate();
    assert!(!nbr.covers(&Spread::<2>::EMPTY, torus.unit, &pos[..n]));
}

#[test]
fn an_overflow_falls_back_to_skin_zero_then_leaves_empty_rows() {
    // Everyone within 0.1 cm: every pair touches, 10 * 9 / 2 = 45 pairs.
    let n = 10;
    let torus = Torus::new(10.0);
    let mut pos = [[0u64; 2]; 16];
    for (i, q) in pos.iter_mut().enumerate().take(n) {
        *q = [
            torus.coordinate(5.0 + 0.01 * i as f64),
            torus.coordinate(5.0),
        ];
    }
    let species = [0u8; 16];
    // Room for 45 pairs at skin 0 but not for the far ones a 1 cm skin would add.
    let far = |nbr: &mut Neighbours<2, 16, 64, 64>, pos: &mut [[u64; 2]; 16]| {
        for (k, q) in pos.iter_mut().enumerate().skip(n).take(4) {
            *q = [
                torus.coordinate(5.0 + 1.2 + 0.01 * k as f64),
                torus.coordinate(5.0),
            ];
        }
        nbr.build(pos, &species[..n + 4], &torus, &laws(), 1.0, 1.0)
    };
    let mut nbr = Neighbours::<2, 16, 64, 64>::new();
    let pairs = far(&mut nbr, &mut pos).unwrap();
    assert_eq!(nbr.fallbacks, 1);
    assert_eq!(nbr.held_skin(), 0.0);
    assert_eq!(
        pairs,
        45 + 6,
        "the 45 close pairs and the 6 among the far four"
    );
    // Too small even for the touching pairs: an error, and every row empty and safe.
    let mut tiny = Neighbours::<2, 16, 64, 32>::new();
    let err = tiny
        .build(&pos, &species[..n], &torus, &laws(), 1.0, 0.0)
        .unwrap_err();
    assert!(err < n);
    assert_eq!(tiny.fallbacks, 1);
    assert_eq!(tiny.pair_count(n), 0);
    assert!((0..n).all(|i| tiny.row(i).is_empty()));
    assert!(tiny.held_skin() < 0.0);
}

#[test]
fn isqrt_and_sort_are_exact() {
    for n in 0..2000 {
        let r = isqrt(n);
        assert!(r * r <= n && (r + 1) * (r + 1) > n, "isqrt({n}) = {r}");
    }
    let mut row = [9, 3, 7, 3, 0, 12, 1];
    sort_ascending(&mut row);
    assert_eq!(row, [0, 1, 3, 3, 7, 9, 12]);
}
