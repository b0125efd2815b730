//! Phi (Eq. 7) against a plain evaluation of the triple sum, and its limits.

mod common;
use common::Paper2D;
use shaketray_kernel::{
    order_parameter_of_field, order_parameter_scratch, rng::SplitMix64, Error, ExplicitState,
    Field, Params, Species, System, Torus,
};

/// Eq. 7 written out as the paper prints it: sums over j, k, i with periodic indices.
fn phi_triple_sum(sigma: &[f64], m: usize) -> f64 {
    let s = |i: usize, j: usize| sigma[(i % m) + m * (j % m)];
    let m2 = (m * m) as f64;
    let mut first = 0.0;
    for j in 0..m {
        let norm: f64 = (0..m).map(|i| s(i, j) * s(i, j)).sum();
        if norm == 0.0 {
            continue;
        }
        for k in 0..m {
            let corr: f64 = (0..m).map(|i| s(i, j) * s(i + k, j)).sum();
            first += corr / (m2 * norm);
        }
    }
    let mut second = 0.0;
    for i in 0..m {
        let norm: f64 = (0..m).map(|j| s(i, j) * s(i, j)).sum();
        if norm == 0.0 {
            continue;
        }
        for k in 0..m {
            let corr: f64 = (0..m).map(|j| s(i, j) * s(i, j + k)).sum();
            second += corr / (m2 * norm);
        }
    }
    first - second
}

#[test]
fn matches_the_triple_sum_on_random_fields() {
    let mut rng = SplitMix64::new(7);
    for &m in &[1usize, 2, 5, 16, 40] {
        for _ in 0..20 {
            // Fields like the real ones: sigma = N_L D_L^2 - N_S D_S^2 from small counts,
            // with some empty cells and rows.
            let sigma: Vec<f64> = (0..m * m)
                .map(|_| {
                    let nl = (rng.next_u64() % 3) as f64;
                    let ns = (rng.next_u64() % 5) as f64;
                    if rng.next_unit() < 0.2 {
                        0.0
                    } else {
                        nl - 0.25 * ns
                    }
                })
                .collect();
            let fast = order_parameter_of_field(&sigma, m).unwrap();
            let plain = phi_triple_sum(&sigma, m);
            assert!((fast - plain).abs() < 1e-12, "M = {m}: {fast} vs {plain}");
            assert!((-1.0..=1.0).contains(&fast));
        }
    }
}

/// A system whose particles fill alternating 1 cm stripes, `along_x` = stripes parallel
/// to x. An L cell holds one L (sigma = +1), an S cell four S in a 2 x 2 square
/// (sigma = -4 D_S^2 = -1), so every band across the stripes sums to zero: the ideal case.
fn striped(along_x: bool) -> f64 {
    let params = Params::paper_2d();
    let m = 40;
    let mut species = Vec::new();
    let mut positions = Vec::new();
    for j in 0..m {
        for i in 0..m {
            let band = if along_x { j } else { i };
            let (x, y) = (i as f64, j as f64);
            if band % 2 == 0 {
                species.push(Species::Large);
                positions.push([x + 0.5, y + 0.5]);
            } else {
                for (dx, dy) in [(0.25, 0.25), (0.75, 0.25), (0.25, 0.75), (0.75, 0.75)] {
                    species.push(Species::Small);
                    positions.push([x + dx, y + dy]);
                }
            }
        }
    }
    let velocities = vec![[0.0; 2]; positions.len()];
    let mut sys = Paper2D::new_boxed();
    sys.init_explicit(
        &params,
        &ExplicitState {
            species: &species.iter().map(|s| s.code()).collect::<Vec<u8>>(),
            positions: &positions,
            velocities: &velocities,
            step: 0,
        },
    )
    .unwrap();
    phi(&sys, m)
}

/// Phi of `sys` on M x M cells, with the scratch size that bins fastest.
fn phi<const N: usize, const G: usize, const P: usize>(sys: &System<2, N, G, P>, m: usize) -> f64 {
    let mut scratch = vec![0; order_parameter_scratch(m)];
    sys.order_parameter(m, &mut scratch).unwrap()
}

#[test]
fn ideal_stripes_give_plus_and_minus_one() {
    // Equal to +-1 up to the rounding of 80 band terms.
    assert!((striped(true) - 1.0).abs() < 1e-12, "{}", striped(true));
    assert!((striped(false) + 1.0).abs() < 1e-12, "{}", striped(false));
}

#[test]
fn binned_phi_equals_the_field_phi() {
    // The system's binning from fixed-point coordinates against binning real positions.
    let sys = common::paper_default(3);
    let m = 40;
    let phi = phi(&sys, m);
    let mut sigma = vec![0.0; m * m];
    for i in 0..sys.len() {
        let [x, y] = sys.position(i).unwrap();
        let (ci, cj) = (
            (x / 40.0 * m as f64) as usize,
            (y / 40.0 * m as f64) as usize,
        );
        sigma[ci.min(m - 1) + m * cj.min(m - 1)] += if sys.species(i).unwrap() == Species::Large {
            1.0
        } else {
            -0.25
        };
    }
    assert!((phi - phi_triple_sum(&sigma, m)).abs() < 1e-12);
}

#[test]
fn binned_phi_has_the_bits_of_the_field_phi_on_both_counting_paths() {
    // A scratch of 4 M^2 words counts in packed, interleaved words; one of 2 M^2 counts one
    // word per species and cell. Both must give the bits of Eq. 7 on the exactly binned
    // field, whatever the scratch held before.
    let mut sys = common::paper_default(2);
    sys.step(300).unwrap();
    let (dl, ds) = (1.0f64, 0.5f64);
    for m in [40, 60, 7] {
        let mut counts = vec![[0u32; 2]; m * m];
        for (q, &s) in sys.coordinates().iter().zip(sys.species_codes()) {
            let c = Torus::bin(q[0], m) + m * Torus::bin(q[1], m);
            counts[c][s as usize] += 1;
        }
        let sigma: Vec<f64> = counts
            .iter()
            .map(|[l, s]| *l as f64 * (dl * dl) - *s as f64 * (ds * ds))
            .collect();
        let field = order_parameter_of_field(&sigma, m).unwrap().to_bits();
        for words in [order_parameter_scratch(m), 2 * m * m, 3 * m * m + 1] {
            let mut scratch = vec![0xdead_beef; words];
            let phi = sys.order_parameter(m, &mut scratch).unwrap();
            assert_eq!(phi.to_bits(), field, "M = {m}, {words} words: {phi:e}");
        }
    }
}

#[test]
fn scratch_size_cell_count_and_dimension_are_checked() {
    let sys = common::paper_default(1);
    let mut scratch = vec![0; order_parameter_scratch(65)];
    assert!(matches!(
        sys.order_parameter(0, &mut scratch),
        Err(Error::NotPositive {
            field: Field::Cells,
            ..
        })
    ));
    // At least 2 M^2 words: 8450 for M = 65 (more than the grid's G = 8192, which no
    // longer limits M).
    assert_eq!(
        sys.order_parameter(65, &mut scratch[..8449]),
        Err(Error::BufferTooSmall {
            needed: 8450,
            have: 8449
        })
    );
    assert!(sys.order_parameter(65, &mut scratch[..8450]).is_ok());
    assert_eq!(
        order_parameter_of_field(&[0.0; 24], 5),
        Err(Error::BufferTooSmall {
            needed: 25,
            have: 24
        })
    );
    assert!(order_parameter_of_field(&[], 0).is_err());
}
