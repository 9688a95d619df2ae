//! A DMC with measured disturbances (DVs): its feedforward against closed forms, the
//! plain DMC it reduces to when the DVs rest, its replay, its errors, and the theorem with
//! feedforward: for ŷ = G0·u + G0d·d, y0 = y − S0·(y − ŷ) is the output of the nominal
//! loop (plant G0, G0d) under the same set-points and DVs, without the unmeasured
//! disturbance, whatever the mismatch in either part of the model (proptest).

mod common;

use common::{first_order, small_mimo_config};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteSs, DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    Bounds, Error, MimoConstraints, MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, Replay,
};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};

/// The study's small DMC at move suppression 0.3.
fn config(p: usize, m: usize, estimator: MimoEstimator) -> MimoDmcConfig {
    small_mimo_config(p, m, estimator, 0.3)
}

/// A 2 × 2 model and its two DVs' channels.
fn models() -> (DiscreteTfm, DiscreteTfm) {
    let g = DiscreteTfm::new(vec![
        vec![first_order(1.0, 0.8, 0), first_order(0.4, 0.7, 1)],
        vec![first_order(-0.3, 0.6, 2), first_order(1.2, 0.85, 0)],
    ])
    .unwrap();
    let gd = DiscreteTfm::new(vec![
        vec![first_order(0.7, 0.9, 1), first_order(0.0, 0.5, 0)],
        vec![first_order(-0.5, 0.75, 0), first_order(0.3, 0.6, 3)],
    ])
    .unwrap();
    (g, gd)
}

/// The plant [G Gd] in state space, the MVs' columns first.
fn joint(g: &DiscreteTfm, gd: &DiscreteTfm) -> DiscreteSs {
    let (p, m) = g.shape();
    let q = gd.shape().1;
    DiscreteTfm::new(
        (0..p)
            .map(|i| {
                (0..m)
                    .map(|j| g.element(i, j).clone())
                    .chain((0..q).map(|v| gd.element(i, v).clone()))
                    .collect()
            })
            .collect(),
    )
    .unwrap()
    .to_ss()
    .unwrap()
}

/// The loop of `dmc` on the plant [G Gd] (`plant`), set-points r, DVs d and output noise v
/// (rows samples): (u, y).
fn run(
    dmc: &MimoDmc,
    plant: &DiscreteSs,
    r: &DMatrix<f64>,
    d: &DMatrix<f64>,
    v: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let (n, p) = r.shape();
    let (m, q) = (dmc.n_inputs(), d.ncols());
    let mut x = DVector::zeros(plant.n_states());
    let mut state = dmc.new_state().unwrap();
    let (mut us, mut ys) = (DMatrix::zeros(n, m), DMatrix::zeros(n, p));
    for k in 0..n {
        let y = plant.c() * &x + v.row(k).transpose();
        let dk: Vec<f64> = d.row(k).iter().copied().collect();
        let rk: Vec<f64> = r.row(k).iter().copied().collect();
        let u = dmc
            .step_measured(&mut state, y.as_slice(), &dk, &rk)
            .unwrap()
            .to_vec();
        let inputs = DVector::from_iterator(m + q, u.iter().copied().chain(dk.iter().copied()));
        x = plant.a() * &x + plant.b() * inputs;
        us.row_mut(k).copy_from_slice(&u);
        ys.row_mut(k).copy_from(&y.transpose());
    }
    (us, ys)
}

fn steps(n: usize, columns: &[&[(usize, f64)]]) -> DMatrix<f64> {
    DMatrix::from_fn(n, columns.len(), |k, c| {
        columns[c]
            .iter()
            .filter(|(t, _)| k >= *t)
            .map(|(_, s)| s)
            .sum()
    })
}

/// With the DVs at rest the DMC with DVs is the DMC of its MV model at the same N, bit for
/// bit, and so is its nominal loop.
#[test]
fn resting_disturbances_leave_the_plain_dmc() {
    let (g, gd) = models();
    for estimator in [
        MimoEstimator::Bias,
        MimoEstimator::FilteredBias {
            gains: vec![0.3, 0.6],
        },
    ] {
        let with =
            MimoDmc::with_measured_disturbances(config(2, 2, estimator.clone()), &g, &gd).unwrap();
        // N settles over the DVs' channels too.
        let mut same_n = config(2, 2, estimator);
        same_n.model_horizon = ModelHorizon::Fixed(with.model_horizon());
        let plain = MimoDmc::new(same_n, &g).unwrap();
        assert_eq!(with.n_disturbances(), 2);
        assert_eq!(plain.n_disturbances(), 0);
        let (mut a, mut b) = (plain.new_state().unwrap(), with.new_state().unwrap());
        for k in 0..120 {
            let y = [0.01 * k as f64, (0.1 * k as f64).sin()];
            let r = [1.0, -0.5];
            let ua = plain.step(&mut a, &y, &r).unwrap().to_vec();
            let ub = with.step_measured(&mut b, &y, &[0.0, 0.0], &r).unwrap();
            assert_eq!(ua, ub, "step {k}");
        }
        let (na, nb) = (plain.nominal_loop().unwrap(), with.nominal_loop().unwrap());
        assert_eq!(na.spectral_radius(), nb.spectral_radius());
    }
}

/// At rest, a unit step of DV v at k = 0 moves the MVs by Δu(0) = −Σ_t K_t·sd_v(t): the
/// first moves' gain times the DV's predicted effect (the module's closed form), for the
/// plain bias.
#[test]
fn the_first_move_is_the_gain_on_the_predicted_disturbance() {
    let (g, gd) = models();
    let dmc =
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &gd).unwrap();
    let (ny, p) = (2, 20);
    for v in 0..2 {
        let mut state = dmc.new_state().unwrap();
        let mut d = [0.0; 2];
        d[v] = 1.0;
        let moves = dmc
            .step_measured(&mut state, &[0.0, 0.0], &d, &[0.0, 0.0])
            .unwrap()
            .to_vec();
        for (a, &got) in moves.iter().enumerate() {
            let mut expected = 0.0;
            for i in 0..ny {
                let step = gd.element(i, v).step(p + 1);
                for t in 1..=p {
                    expected -= dmc.gain()[(a, (t - 1) * ny + i)] * step[t];
                }
            }
            assert!(
                (got - expected).abs() <= 1e-12 * (1.0 + expected.abs()),
                "DV {v}, MV {a}: {got} against {expected}"
            );
        }
    }
}

/// On a perfect model without noise the filtered bias's ŷ holds the DVs' effect exactly:
/// its disturbance estimate stays at zero under DV steps (to the truncation at N), and
/// feedforward rejects the DV steps better than the same DMC without it.
#[test]
fn a_perfect_model_predicts_the_disturbances() {
    let (g, gd) = models();
    let plant = joint(&g, &gd);
    let n = 200;
    let d = steps(n, &[&[(10, 1.0), (120, -0.5)], &[(60, 2.0)]]);
    let estimator = MimoEstimator::FilteredBias {
        gains: vec![0.4, 0.4],
    };
    let dmc =
        MimoDmc::with_measured_disturbances(config(2, 2, estimator.clone()), &g, &gd).unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let mut state = dmc.new_state().unwrap();
    for k in 0..n {
        let y = plant.c() * &x;
        let dk = [d[(k, 0)], d[(k, 1)]];
        let u = dmc
            .step_measured(&mut state, y.as_slice(), &dk, &[0.0, 0.0])
            .unwrap()
            .to_vec();
        for (i, e) in state.disturbance_estimate().iter().enumerate() {
            assert!(e.abs() < 1e-8, "step {k}, CV {i}: estimate {e}");
        }
        x = plant.a() * &x + plant.b() * DVector::from_vec(vec![u[0], u[1], dk[0], dk[1]]);
    }
    // Without feedforward: the DMC of G alone, the DVs still acting on the plant.
    let plain = MimoDmc::new(config(2, 2, estimator), &g).unwrap();
    let iae = |dmc: &MimoDmc, ff: bool| {
        let mut x = DVector::zeros(plant.n_states());
        let mut state = dmc.new_state().unwrap();
        let mut total = 0.0;
        for k in 0..n {
            let y = plant.c() * &x;
            total += y.abs().sum();
            let dk = [d[(k, 0)], d[(k, 1)]];
            let u = if ff {
                dmc.step_measured(&mut state, y.as_slice(), &dk, &[0.0, 0.0])
            } else {
                dmc.step(&mut state, y.as_slice(), &[0.0, 0.0])
            }
            .unwrap()
            .to_vec();
            x = plant.a() * &x + plant.b() * DVector::from_vec(vec![u[0], u[1], dk[0], dk[1]]);
        }
        total
    };
    let (with, without) = (iae(&dmc, true), iae(&plain, false));
    assert!(
        with < 0.6 * without,
        "IAE {with} with feedforward, {without} without"
    );
}

/// A constrained DMC with DVs whose bounds never bind follows the unconstrained law: the
/// DVs' part of its free response is the feedforward of the closed form.
#[test]
fn the_free_response_holds_the_feedforward() {
    let (g, gd) = models();
    let plant = joint(&g, &gd);
    let n = 150;
    let r = steps(n, &[&[(5, 1.0)], &[(70, -1.0)]]);
    let d = steps(n, &[&[(30, 1.0)], &[(100, -2.0)]]);
    let v = DMatrix::from_fn(n, 2, |k, i| 0.05 * ((k * (i + 3)) as f64).sin());
    let loose = Bounds {
        min: -1e6,
        max: 1e6,
    };
    let mut constrained = config(2, 2, MimoEstimator::Bias);
    constrained.constraints = Some(MimoConstraints {
        input: vec![loose; 2],
        rate: vec![Bounds::UNBOUNDED; 2],
        output: vec![Bounds::UNBOUNDED; 2],
        output_slack_weight: 1e3,
    });
    let a = MimoDmc::with_measured_disturbances(constrained, &g, &gd).unwrap();
    let b =
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &gd).unwrap();
    let (ua, _) = run(&a, &plant, &r, &d, &v);
    let (ub, _) = run(&b, &plant, &r, &d, &v);
    let gap = (&ua - &ub).abs().max();
    assert!(gap < 1e-9 * (1.0 + ub.abs().max()), "gap {gap}");
}

/// The replay of the DMC's own data, DVs included, is exact; without the DVs it is not.
#[test]
fn the_replay_reads_the_disturbances() {
    let (g, gd) = models();
    let plant = joint(&g, &gd);
    let n = 150;
    let r = steps(n, &[&[(5, 1.0)], &[(70, -1.0)]]);
    let d = steps(n, &[&[(30, 1.0)], &[(100, -2.0)]]);
    let v = DMatrix::from_fn(n, 2, |k, i| 0.05 * ((k * (i + 3)) as f64).sin());
    let dmc =
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &gd).unwrap();
    let (u, y) = run(&dmc, &plant, &r, &d, &v);
    assert_eq!(dmc.replay_measured(&r, &y, &u, &d).unwrap(), u);
    assert!(matches!(
        dmc.replay(&r, &y, &u),
        Err(Error::ShapeMismatch {
            field: "disturbance",
            ..
        })
    ));
    let still = DMatrix::zeros(n, 2);
    let replayed = dmc.replay_measured(&r, &y, &u, &still).unwrap();
    assert!((&replayed - &u).abs().max() > 1e-3);
}

#[test]
fn bad_disturbances_are_errors() {
    let (g, gd) = models();
    let dmc =
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &gd).unwrap();
    let mut state = dmc.new_state().unwrap();
    assert!(matches!(
        dmc.step(&mut state, &[0.0, 0.0], &[0.0, 0.0]),
        Err(Error::LengthMismatch {
            field: "measured_disturbance",
            expected: 2,
            found: 0
        })
    ));
    assert!(matches!(
        dmc.step_measured(&mut state, &[0.0, 0.0], &[0.0, f64::NAN], &[0.0, 0.0]),
        Err(Error::NonFiniteSample {
            field: "measured_disturbance",
            ..
        })
    ));
    let one_row = DiscreteTfm::new(vec![vec![first_order(1.0, 0.5, 0)]]).unwrap();
    assert!(matches!(
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &one_row),
        Err(Error::ShapeMismatch {
            field: "disturbance_model",
            ..
        })
    ));
    let unstable = DiscreteTfm::new(vec![
        vec![DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -1.2], 1.0).unwrap()],
        vec![first_order(1.0, 0.5, 0)],
    ])
    .unwrap();
    assert!(matches!(
        MimoDmc::with_measured_disturbances(config(2, 2, MimoEstimator::Bias), &g, &unstable),
        Err(Error::MimoChannel {
            output: 0,
            input: 2,
            ..
        })
    ));
}

/// A first-order channel drawn for the theorem.
#[derive(Debug, Clone)]
struct Channel {
    gain: f64,
    pole: f64,
    delay: usize,
}

impl Channel {
    fn tf(&self) -> DiscreteTf {
        first_order(self.gain, self.pole, self.delay)
    }
}

prop_compose! {
    fn channel()(
        gain in prop_oneof![-2.0f64..-0.2, 0.2f64..2.0],
        pole in 0.1f64..0.9,
        delay in 0usize..=3,
    ) -> Channel {
        Channel { gain, pole, delay }
    }
}

/// One case: a 2 × 2 plant with one or two DVs, the model's gain factors and delays per
/// channel, the tuning, the signals' steps and the noise's frequencies.
#[derive(Debug, Clone)]
struct Case {
    plant: Vec<Channel>,
    factors: Vec<(f64, usize)>,
    n_disturbances: usize,
    move_suppression: f64,
    filtered: Option<f64>,
    steps: Vec<(usize, f64)>,
    noise: Vec<(f64, f64)>,
}

prop_compose! {
    fn case()(
        plant in prop::collection::vec(channel(), 8),
        factors in prop::collection::vec((0.5f64..1.6, 0usize..=2), 8),
        n_disturbances in 1usize..=2,
        move_suppression in 0.05f64..3.0,
        filtered in prop::option::of(0.1f64..=1.0),
        steps in prop::collection::vec((0usize..200, -3.0f64..3.0), 8),
        noise in prop::collection::vec((0.0f64..0.5, 0.05f64..2.0), 2),
    ) -> Case {
        Case { plant, factors, n_disturbances, move_suppression, filtered, steps, noise }
    }
}

fn check(case: &Case) -> Result<f64, TestCaseError> {
    let (p, m, q, n) = (2, 2, case.n_disturbances, 200);
    let at = |i: usize, j: usize| i * (m + 2) + j;
    let element = |i: usize, j: usize, model: bool| {
        let c = &case.plant[at(i, j)];
        if model {
            let (factor, delay) = case.factors[at(i, j)];
            first_order(c.gain * factor, c.pole, delay)
        } else {
            c.tf()
        }
    };
    let tfm = |columns: std::ops::Range<usize>, model: bool| {
        DiscreteTfm::new(
            (0..p)
                .map(|i| columns.clone().map(|j| element(i, j, model)).collect())
                .collect(),
        )
        .unwrap()
    };
    let (g, gd) = (tfm(0..m, false), tfm(m..m + q, false));
    let (g0, g0d) = (tfm(0..m, true), tfm(m..m + q, true));
    let mut tuning = config(
        p,
        m,
        match case.filtered {
            None => MimoEstimator::Bias,
            Some(gain) => MimoEstimator::FilteredBias {
                gains: vec![gain; p],
            },
        },
    );
    tuning.move_suppressions = vec![case.move_suppression; m];
    let dmc = MimoDmc::with_measured_disturbances(tuning, &g0, &g0d).unwrap();
    let nominal = match dmc.nominal_loop() {
        Ok(nominal) => nominal,
        Err(Error::UnstableLoop { .. }) => return Err(TestCaseError::reject("nominal unstable")),
        Err(e) => panic!("nominal_loop: {e}"),
    };
    let real_radius = dmc
        .linear_controller()
        .unwrap()
        .nominal_spectral_radius(&g.to_ss().unwrap())
        .unwrap();
    if real_radius.is_nan() || real_radius >= 1.0 {
        return Err(TestCaseError::reject("real loop unstable"));
    }
    let r = steps(n, &[&case.steps[0..2], &case.steps[2..4]]);
    let d = steps(n, &[&case.steps[4..6], &case.steps[6..8]][..q]);
    let v = DMatrix::from_fn(n, p, |k, i| {
        let (amplitude, frequency) = case.noise[i];
        amplitude * (frequency * k as f64).sin() + if k >= 150 { 0.5 } else { 0.0 }
    });
    let (u, y) = run(&dmc, &joint(&g, &gd), &r, &d, &v);
    // ŷ = G0·u + G0d·d from the transfer matrices themselves.
    let inputs = DMatrix::from_fn(
        n,
        m + q,
        |k, j| if j < m { u[(k, j)] } else { d[(k, j - m)] },
    );
    let y_hat = DiscreteTfm::new(
        (0..p)
            .map(|i| {
                (0..m)
                    .map(|j| g0.element(i, j).clone())
                    .chain((0..q).map(|w| g0d.element(i, w).clone()))
                    .collect()
            })
            .collect(),
    )
    .unwrap()
    .filter(&inputs)
    .unwrap();
    let residual = &y - &y_hat;
    let sample_major = |x: &DMatrix<f64>| -> Vec<f64> { x.transpose().iter().copied().collect() };
    let s0_residual = {
        let s0 = nominal.output_sensitivity();
        let mut out = vec![0.0; n * p];
        let mut state = vec![0.0; s0.n_states()];
        s0.simulate_mimo_into(&sample_major(&residual), &mut out, &mut state)
            .unwrap();
        out
    };
    // The nominal loop: the same DMC on the plant [G0 G0d], same r and d, no noise.
    let (_, y_nominal) = run(&dmc, &joint(&g0, &g0d), &r, &d, &DMatrix::zeros(n, p));
    let (y_flat, nominal_flat) = (sample_major(&y), sample_major(&y_nominal));
    let error = (0..n * p)
        .map(|k| (y_flat[k] - s0_residual[k] - nominal_flat[k]).abs())
        .fold(0.0f64, f64::max);
    let scale = [
        y.abs().max(),
        r.abs().max(),
        d.abs().max(),
        y_hat.abs().max(),
    ]
    .into_iter()
    .fold(0.0f64, f64::max);
    let reduction = common::reduction_bound(&nominal, residual.abs().max(), r.abs().max());
    prop_assert!(
        error <= 1e-9 * scale + reduction,
        "|y0 − y_nominal| = {error:e}, scale {scale:e}, reduction bound {reduction:e}"
    );
    Ok(error / scale.max(f64::MIN_POSITIVE))
}

/// The theorem with feedforward, 128 accepted cases from a fixed seed (every parameter a
/// strategy, so a failure shrinks). Tolerance as in `theorem_mimo.rs`: 1e-9 of the scale
/// for rounding, plus the bound of S0's reduced realisation.
#[test]
fn the_nominal_output_is_the_nominal_loop_with_feedforward() {
    let config = Config {
        cases: 128,
        rng_seed: RngSeed::Fixed(0xd1_2026),
        failure_persistence: None,
        max_global_rejects: 1024,
        ..Config::default()
    };
    let mut runner = TestRunner::new(config);
    runner
        .run(&case(), |case| check(&case).map(|_| ()))
        .unwrap();
}
