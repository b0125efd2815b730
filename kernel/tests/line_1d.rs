//! The 1D line (MODEL.md sections 3-5): block state, agglutination, MSD.

mod common;
use common::Line;
use shaketray_kernel::{AgglutinationMeter, Counts, Error, Params, Species};

#[test]
fn block_state_is_unmixed_and_at_rest() {
    let p = Params::paper_1d();
    let mut line = Line::new_boxed();
    line.init_block(
        &p,
        Counts {
            large: 5,
            small: 10,
        },
    )
    .unwrap();
    assert_eq!(line.len(), 15);
    for i in 0..5 {
        assert_eq!(line.species(i).unwrap(), Species::Large);
        assert!((line.position(i).unwrap()[0] - i as f64).abs() < 1e-12);
    }
    // S spread evenly over [4.5, 19.5]: spacing 1.5, first centre at 5.25.
    for k in 0..10 {
        assert_eq!(line.species(5 + k).unwrap(), Species::Small);
        assert!((line.position(5 + k).unwrap()[0] - (5.25 + 1.5 * k as f64)).abs() < 1e-12);
    }
    assert!(line.velocities().iter().all(|v| v[0] == 0.0));
    assert!((line.large_spacing().unwrap() - 1.0).abs() < 1e-12);
}

#[test]
fn block_that_does_not_fit_is_refused() {
    let mut line = Line::new_boxed();
    let err = line
        .init_block(
            &Params::paper_1d(),
            Counts {
                large: 12,
                small: 20,
            },
        )
        .unwrap_err();
    assert!(matches!(err, Error::BlockDoesNotFit { .. }), "{err}");
    assert!(!line.is_ready());
    // The 2D system has no block state.
    let mut sys = common::Small2D::new_boxed();
    assert!(matches!(
        sys.init_block(&Params::paper_2d(), Counts { large: 1, small: 1 }),
        Err(Error::WrongDimension { .. })
    ));
}

#[test]
fn meter_averages_over_the_window_only() {
    let p = Params::paper_1d();
    let mut line = Line::new_boxed();
    line.init_block(&p, Counts { large: 4, small: 6 }).unwrap();
    // Window [0.5, 0.6] s = steps 5000..=6000: 1001 samples, after the tray has set the
    // S particles colliding with the block.
    let mut meter = AgglutinationMeter::<16>::new(0.5, 0.6, p.dt).unwrap();
    let mut spacings = Vec::new();
    let mut offsets_at_tau = Vec::new();
    let mut msd_sum = 0.0;
    for _ in 0..6100 {
        line.step(1).unwrap();
        meter.sample(&line).unwrap();
        let n = line.step_count();
        if (5000..=6000).contains(&n) {
            spacings.push(line.large_spacing().unwrap());
            // MSD as documented: offsets from L_1, minus their mean, against tau.
            let x1 = line.position(0).unwrap()[0];
            let o: Vec<f64> = (0..4)
                .map(|i| (line.position(i).unwrap()[0] - x1).rem_euclid(20.0))
                .collect();
            let c = o.iter().sum::<f64>() / 4.0;
            let p: Vec<f64> = o.iter().map(|v| v - c).collect();
            if offsets_at_tau.is_empty() {
                offsets_at_tau = p.clone();
            }
            msd_sum += p
                .iter()
                .zip(&offsets_at_tau)
                .map(|(a, b)| (a - b) * (a - b))
                .sum::<f64>()
                / 4.0;
        }
    }
    assert_eq!(meter.samples(), 1001);
    let mean = spacings.iter().sum::<f64>() / spacings.len() as f64;
    assert!((meter.mean_spacing().unwrap() - mean).abs() < 1e-12);
    assert!((meter.msd().unwrap() - msd_sum / 1001.0).abs() < 1e-12);
    assert!(
        meter.msd().unwrap() > 0.0,
        "the L block moved within the window"
    );
}

#[test]
fn observables_refuse_the_wrong_dimension() {
    let mut line = Line::new_boxed();
    line.init_block(&Params::paper_1d(), Counts { large: 1, small: 3 })
        .unwrap();
    assert!(matches!(
        line.order_parameter(40, &mut [0; 6400]),
        Err(Error::WrongDimension { needs: 2, have: 1 })
    ));
    assert!(matches!(
        line.large_spacing(),
        Err(Error::TooFewParticles { needed: 2, have: 1 })
    ));
    let sys = common::paper_default(1);
    assert!(matches!(
        sys.large_spacing(),
        Err(Error::WrongDimension { needs: 1, have: 2 })
    ));
}
