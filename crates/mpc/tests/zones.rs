//! Zone (range) control of the DMC (`MimoDmc::step_in_zones`): a zone of zero width is the
//! set-point law (proptest over plants, tunings, estimators, limits and DVs); a CV inside
//! a wide zone leaves the MVs still; a disturbance that pushes a CV out is brought back
//! into the zone and held there; the replay reproduces a zone loop's moves; bad zones
//! are errors.

mod common;

use common::{first_order, small_mimo_config};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteSs, DiscreteTfm};
use nomsens_mpc::{Bounds, Error, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator};
use proptest::prelude::*;

fn config(p: usize, m: usize, estimator: MimoEstimator, lambda: f64) -> MimoDmcConfig {
    small_mimo_config(p, m, estimator, lambda)
}

fn model(gains: [f64; 4], poles: [f64; 4], delays: [usize; 4]) -> DiscreteTfm {
    DiscreteTfm::new(vec![
        vec![
            first_order(gains[0], poles[0], delays[0]),
            first_order(gains[1], poles[1], delays[1]),
        ],
        vec![
            first_order(gains[2], poles[2], delays[2]),
            first_order(gains[3], poles[3], delays[3]),
        ],
    ])
    .unwrap()
}

/// The zone loop of `dmc` on `plant` (state space, the MVs' columns then the DVs'), output
/// disturbance `v` and DVs `d` (rows samples), each CV's zone `zones(k)`: (u, y).
fn run_in_zones(
    dmc: &MimoDmc,
    plant: &DiscreteSs,
    v: &DMatrix<f64>,
    d: &DMatrix<f64>,
    zones: impl Fn(usize) -> Vec<Bounds>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, p) = v.shape();
    let (m, q) = (dmc.n_inputs(), dmc.n_disturbances());
    let mut state = dmc.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let (mut us, mut ys) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
    for k in 0..n {
        let y: Vec<f64> = (0..p).map(|i| (plant.c() * &x)[i] + v[(k, i)]).collect();
        let dk: Vec<f64> = (0..q).map(|j| d[(k, j)]).collect();
        let u = dmc
            .step_in_zones(&mut state, &y, &dk, &zones(k))
            .unwrap()
            .to_vec();
        let input = DVector::from_iterator(m + q, u.iter().copied().chain(dk));
        x = plant.a() * &x + plant.b() * input;
        for i in 0..p {
            ys[(k, i)] = y[i];
        }
        for j in 0..m {
            us[(k, j)] = u[j];
        }
    }
    (us, ys)
}

/// The set-point loop of `dmc` on the same terms.
fn run_at_setpoints(
    dmc: &MimoDmc,
    plant: &DiscreteSs,
    v: &DMatrix<f64>,
    d: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> DMatrix<f64> {
    let (n, p) = v.shape();
    let (m, q) = (dmc.n_inputs(), dmc.n_disturbances());
    let mut state = dmc.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let mut us = DMatrix::zeros(n, m);
    for k in 0..n {
        let y: Vec<f64> = (0..p).map(|i| (plant.c() * &x)[i] + v[(k, i)]).collect();
        let dk: Vec<f64> = (0..q).map(|j| d[(k, j)]).collect();
        let rk: Vec<f64> = (0..p).map(|i| r[(k, i)]).collect();
        let u = dmc
            .step_measured(&mut state, &y, &dk, &rk)
            .unwrap()
            .to_vec();
        let input = DVector::from_iterator(m + q, u.iter().copied().chain(dk));
        x = plant.a() * &x + plant.b() * input;
        for j in 0..m {
            us[(k, j)] = u[j];
        }
    }
    us
}

/// A deterministic, bounded, coloured signal.
fn wave(k: usize, phase: f64, amplitude: f64) -> f64 {
    amplitude * ((k as f64 * 0.07 + phase).sin() + 0.5 * (k as f64 * 0.23 + 2.0 * phase).cos())
}

fn joint(g: &DiscreteTfm, gd: Option<&DiscreteTfm>) -> DiscreteSs {
    let (p, m) = g.shape();
    let q = gd.map_or(0, |gd| gd.shape().1);
    DiscreteTfm::new(
        (0..p)
            .map(|i| {
                (0..m)
                    .map(|j| g.element(i, j).clone())
                    .chain((0..q).map(|v| gd.unwrap().element(i, v).clone()))
                    .collect()
            })
            .collect(),
    )
    .unwrap()
    .to_ss()
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// A zone [r, r] is the set-point r: the zone step's moves equal the set-point step's
    /// (the closed form, or the QP when limited) to 1e-9 relative, over 2 × 2 plants,
    /// tunings, both estimators, MV limits that bind, and a DV.
    #[test]
    fn a_zone_of_zero_width_is_the_set_point_law(
        gains in prop::array::uniform4(-1.5f64..1.5),
        poles in prop::array::uniform4(0.3f64..0.9),
        delays in prop::array::uniform4(0usize..3),
        lambda in 0.1f64..3.0,
        filtered in any::<bool>(),
        limited in any::<bool>(),
        with_dv in any::<bool>(),
        phase in 0.0f64..6.0,
    ) {
        // Keep the model's DC gain away from singular.
        let det = (gains[0] * gains[3] - gains[1] * gains[2]).abs();
        prop_assume!(det > 0.2);
        let g = model(gains, poles, delays);
        let estimator = if filtered {
            MimoEstimator::FilteredBias { gains: vec![0.4, 0.7] }
        } else {
            MimoEstimator::Bias
        };
        let mut cfg = config(2, 2, estimator, lambda);
        if limited {
            cfg.constraints = Some(MimoConstraints::inputs_only(
                vec![Bounds::new(-0.6, 0.6); 2],
                vec![Bounds::symmetric(0.2); 2],
                2,
            ));
        }
        let gd = model([0.6, 0.0, -0.4, 0.3], [0.8, 0.5, 0.7, 0.6], [1, 0, 0, 2]);
        let dmc = match with_dv {
            true => MimoDmc::with_measured_disturbances(cfg, &g, &gd).unwrap(),
            false => MimoDmc::new(cfg, &g).unwrap(),
        };
        let plant = joint(&g, with_dv.then_some(&gd));
        let n = 160;
        let v = DMatrix::from_fn(n, 2, |k, i| wave(k, phase + i as f64, 0.2));
        let d = DMatrix::from_fn(n, if with_dv { 2 } else { 0 }, |k, j| {
            if k >= 30 + 20 * j { 0.5 } else { 0.0 }
        });
        let r = DMatrix::from_fn(n, 2, |k, i| {
            if k >= 10 + 40 * i { 1.0 - 0.5 * i as f64 } else { 0.0 }
        });
        let (zoned, _) = run_in_zones(&dmc, &plant, &v, &d, |k| {
            (0..2).map(|i| Bounds::new(r[(k, i)], r[(k, i)])).collect()
        });
        let tracked = run_at_setpoints(&dmc, &plant, &v, &d, &r);
        let scale = tracked.amax().max(1.0);
        let gap = (&zoned - &tracked).amax() / scale;
        prop_assert!(gap < 1e-9, "zone [r, r] vs set-point: {gap:e}");
    }
}

fn siso_dmc(lambda: f64) -> (MimoDmc, DiscreteSs) {
    let g = DiscreteTfm::from(first_order(2.0, 0.8, 1));
    let dmc = MimoDmc::new(config(1, 1, MimoEstimator::Bias, lambda), &g).unwrap();
    let plant = g.to_ss().unwrap();
    (dmc, plant)
}

#[test]
fn a_cv_inside_its_zone_leaves_the_mv_still() {
    let (dmc, plant) = siso_dmc(0.5);
    let n = 300;
    // A disturbance of ±0.3 inside a zone [−1, 1]: the CV never leaves it.
    let v = DMatrix::from_fn(n, 1, |k, _| wave(k, 0.4, 0.2));
    let none = DMatrix::zeros(n, 0);
    let (u, y) = run_in_zones(&dmc, &plant, &v, &none, |_| vec![Bounds::new(-1.0, 1.0)]);
    assert!(y.iter().all(|y| y.abs() < 1.0));
    assert!(u.amax() < 1e-12, "the MV moved: {}", u.amax());
}

#[test]
fn a_cv_pushed_out_of_its_zone_is_brought_back_into_it_and_held_there() {
    let (dmc, plant) = siso_dmc(0.5);
    let n = 400;
    // A step disturbance of +2 at k = 50 against a zone [−1, 1].
    let v = DMatrix::from_fn(n, 1, |k, _| if k >= 50 { 2.0 } else { 0.0 });
    let none = DMatrix::zeros(n, 0);
    let (u, y) = run_in_zones(&dmc, &plant, &v, &none, |_| vec![Bounds::new(-1.0, 1.0)]);
    // While inside, before the step, nothing moves.
    assert!(u.rows(0, 50).amax() < 1e-12);
    // Out of the zone only while the loop reacts: back within a settling time.
    let outside = y
        .iter()
        .filter(|&&y| !(-1.0 - 1e-9..=1.0 + 1e-9).contains(&y))
        .count();
    assert!((1..=25).contains(&outside), "{outside} samples outside");
    // Settled inside, the MV still: a CV inside its zone costs nothing, so the loop rests
    // where the moves that brought it back leave it.
    let last = y[(n - 1, 0)];
    assert!((-1.0..=1.0).contains(&last), "settled at {last}");
    assert!((u[(n - 1, 0)] - u[(n - 60, 0)]).abs() < 1e-9);
    // The set-point law at the limit (a zone [1, 1]) settles at the limit itself.
    let (_, y_at) = run_in_zones(&dmc, &plant, &v, &none, |_| vec![Bounds::new(1.0, 1.0)]);
    assert!((y_at[(n - 1, 0)] - 1.0).abs() < 1e-6);
    // An open side: a zone (−∞, 1] acts the same on this disturbance.
    let (_, y_open) = run_in_zones(&dmc, &plant, &v, &none, |_| {
        vec![Bounds::new(f64::NEG_INFINITY, 1.0)]
    });
    assert!((&y_open - &y).amax() < 1e-12);
    // A zone (−∞, ∞) leaves the CV uncontrolled.
    let (u_free, _) = run_in_zones(&dmc, &plant, &v, &none, |_| vec![Bounds::UNBOUNDED]);
    assert_eq!(u_free.amax(), 0.0);
}

#[test]
fn the_replay_reproduces_a_zone_loop() {
    let g = model([1.0, 0.4, -0.3, 1.2], [0.8, 0.7, 0.6, 0.85], [0, 1, 2, 0]);
    let mut cfg = config(
        2,
        2,
        MimoEstimator::FilteredBias {
            gains: vec![0.5, 0.8],
        },
        0.4,
    );
    cfg.constraints = Some(MimoConstraints::inputs_only(
        vec![Bounds::new(-0.8, 0.8); 2],
        vec![Bounds::UNBOUNDED; 2],
        2,
    ));
    let dmc = MimoDmc::new(cfg, &g).unwrap();
    let plant = g.to_ss().unwrap();
    let n = 300;
    let v = DMatrix::from_fn(n, 2, |k, i| wave(k, 1.0 + i as f64, 0.6));
    let none = DMatrix::zeros(n, 0);
    // CV 0 in a zone that moves, CV 1 at a set-point.
    let zone = |k: usize| {
        vec![
            Bounds::new(-0.2, 0.3 + 0.2 * (k / 100) as f64),
            Bounds::new(0.4, 0.4),
        ]
    };
    let (u, y) = run_in_zones(&dmc, &plant, &v, &none, zone);
    let low = DMatrix::from_fn(n, 2, |k, i| zone(k)[i].min);
    let high = DMatrix::from_fn(n, 2, |k, i| zone(k)[i].max);
    let replayed = dmc.replay_in_zones((&low, &high), &y, &u, &none).unwrap();
    assert!((&replayed - &u).amax() < 1e-12);
    // The loop did leave the zone, and was brought back.
    assert!(y.column(0).iter().any(|&y| y > 0.3));
}

#[test]
fn bad_zones_are_errors() {
    let (dmc, _) = siso_dmc(0.5);
    let mut state = dmc.new_state().unwrap();
    let bad = [
        Bounds::new(1.0, 0.0),
        Bounds::new(f64::NAN, 1.0),
        Bounds::new(f64::INFINITY, f64::INFINITY),
    ];
    for zone in bad {
        assert!(matches!(
            dmc.step_in_zones(&mut state, &[0.0], &[], &[zone]),
            Err(Error::InvalidZone {
                output: 0,
                step_idx: 0,
                ..
            })
        ));
    }
    assert!(matches!(
        dmc.step_in_zones(&mut state, &[0.0], &[], &[]),
        Err(Error::LengthMismatch { field: "zones", .. })
    ));
    let g = DiscreteTfm::from(first_order(2.0, 0.8, 1));
    let mut cfg = config(1, 1, MimoEstimator::Bias, 0.5);
    cfg.preview = true;
    let previewing = MimoDmc::new(cfg, &g).unwrap();
    let mut state = previewing.new_state().unwrap();
    assert!(matches!(
        previewing.step_in_zones(&mut state, &[0.0], &[], &[Bounds::new(0.0, 1.0)]),
        Err(Error::ZonesWithPreview)
    ));
    // A replay names the limit with a NaN, and its shape.
    let y = DMatrix::zeros(5, 1);
    let mut low = DMatrix::zeros(5, 1);
    low[(3, 0)] = f64::NAN;
    let high = DMatrix::from_element(5, 1, 1.0);
    let none = DMatrix::zeros(5, 0);
    assert!(matches!(
        dmc.replay_in_zones((&low, &high), &y, &y, &none),
        Err(Error::NonFiniteSample {
            field: "low",
            sample_idx: 3,
            ..
        })
    ));
    assert!(matches!(
        dmc.replay_in_zones((&high.rows(0, 4).into_owned(), &high), &y, &y, &none),
        Err(Error::ShapeMismatch { field: "low", .. })
    ));
}
