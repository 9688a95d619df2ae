//! Order selection on noise-free data, the paper's recommended route to T0: over-
//! parameterised candidates are rank-deficient and skipped, exact fits tie at the rounding
//! floor and the one with the fewest parameters wins.

mod common;

use common::{max_abs_diff, simulate, white_noise};
use nomsens_ident::{
    ArxOrders, Error, FirOrders, IdData, OrderCriterion, SelectionRule, select_arx_orders,
    select_fir_length,
};
use nomsens_lti::{ContinuousTf, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    kalman_bias_gain, simulate_closed_loop,
};

/// The paper's sample time, seconds.
const TS: f64 = 15.0;

/// Steps of levels in [−1, 1] held for 10–25 samples, from a fixed linear congruence: the
/// set-point sequence of a nominal closed-loop experiment.
fn step_sequence(n: usize) -> Vec<f64> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        state >> 11
    };
    let mut r = Vec::with_capacity(n);
    while r.len() < n {
        let level = (next() as f64 / (1u64 << 53) as f64) * 2.0 - 1.0;
        let hold = 10 + (next() % 16) as usize;
        r.extend(std::iter::repeat_n(level, hold.min(n - r.len())));
    }
    r
}

/// The na, nb in 1..=6 grid with a fixed delay, as the CLI builds it.
fn grid(nk: usize) -> Vec<ArxOrders> {
    (1..=6)
        .flat_map(|na| (1..=6).map(move |nb| ArxOrders { na, nb, nk }))
        .collect()
}

const CRITERIA: [OrderCriterion; 3] = [
    OrderCriterion::Bic,
    OrderCriterion::Aic,
    OrderCriterion::Validation {
        estimation_fraction: 0.6,
    },
];

/// (a) A second-order ARX system driven by a step sequence: every criterion picks
/// ARX(2, 2, 1) as the exact fit with the fewest parameters, the coefficients are the true
/// ones to 1e-9 (absolute; they are O(1)), and the over-parameterised candidates
/// (na ≥ 3 and nb ≥ 3) are reported as skipped for rank deficiency.
#[test]
fn second_order_system_gives_its_minimal_orders() {
    let num = [0.6, 0.3];
    let den = [1.0, -1.2, 0.5];
    let u = step_sequence(2000);
    let y = simulate(&num, &den, 1, &u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let candidates = grid(1);
    let truth = ArxOrders {
        na: 2,
        nb: 2,
        nk: 1,
    };
    for criterion in CRITERIA {
        let selection = select_arx_orders(&data, &candidates, criterion).unwrap();
        assert_eq!(selection.best, truth, "{criterion:?}");
        assert_eq!(
            selection.rule,
            SelectionRule::FewestParametersAmongExactFits
        );
        assert!(max_abs_diff(selection.fit.model().num(), &num) < 1e-9);
        assert!(max_abs_diff(selection.fit.model().den(), &den) < 1e-9);
        assert!(selection.fit.diagnostics().fit_percent > 100.0 - 1e-6);
        assert!(selection.exact.contains(&truth));
        // Every fitted candidate that can represent the system fits exactly; those that
        // cannot, do not.
        for &(orders, _) in &selection.scores {
            assert_eq!(
                selection.exact.contains(&orders),
                orders.na >= 2 && orders.nb >= 2,
                "{criterion:?}: {orders:?}"
            );
        }
        assert!(!selection.skipped.is_empty(), "{criterion:?}");
        for (orders, error) in &selection.skipped {
            assert!(orders.na >= 3 && orders.nb >= 3, "{orders:?} skipped");
            assert!(matches!(error, Error::RankDeficient { .. }), "{error:?}");
        }
        assert_eq!(
            selection.scores.len() + selection.skipped.len(),
            candidates.len()
        );
    }
}

/// The paper's DMC loop (G0 = 3.04/(63.1 s + 1) at 15 s, Table 2's fast and slow move
/// suppression): its nominal T0 is second order up to the step model's truncation (settled
/// to 1e-13), with a one-coefficient numerator (ARX(2, 2, 1) finds b2 ≈ 6e-16), so the
/// grid's candidates with na ≥ 3 are rank-deficient on noise-free closed-loop data. The
/// selection succeeds, picks ARX(2, 1, 1), and the model's step response is T0's (the loop's
/// linear realisation) to 1e-8.
#[test]
fn paper_dmc_t0_is_selected_from_noise_free_data() {
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap();
    for move_suppression in [100.0, 50_000.0] {
        let dmc = MimoDmc::siso(dmc_config(move_suppression, Estimator::Bias), &model).unwrap();
        let r = step_sequence(3000);
        let run = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&r)).unwrap();
        let data = IdData::new(&r, &run.output, TS).unwrap();
        let selection = select_arx_orders(&data, &grid(1), OrderCriterion::Bic).unwrap();
        assert_eq!(
            selection.best,
            ArxOrders {
                na: 2,
                nb: 1,
                nk: 1
            },
            "λ = {move_suppression}"
        );
        assert_eq!(
            selection.rule,
            SelectionRule::FewestParametersAmongExactFits
        );
        assert!(
            selection.skipped.iter().all(|(o, _)| o.na >= 3),
            "λ = {move_suppression}: {:?}",
            selection.skipped
        );
        assert!(!selection.skipped.is_empty());
        let exact = dmc
            .nominal_loop()
            .unwrap()
            .setpoint_response()
            .step(400)
            .unwrap();
        let err = max_abs_diff(&selection.fit.model().step(400), &exact);
        assert!(
            err <= 1e-8,
            "λ = {move_suppression}: step responses differ by {err:e}"
        );
    }
}

fn dmc_config(move_suppression: f64, estimator: Estimator) -> DmcConfig {
    DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-13,
        cv_weight: 550.0,
        move_suppression,
        weight_convention: WeightConvention::Linear,
        estimator,
        preview: false,
        constraints: None,
    }
}

/// (b) A loop whose T0 is of higher order: a second-order plant (time constants 63.1 s and
/// 20 s) with a fractional dead time (20 s at 15 s, so its ZOH has three numerator
/// coefficients after a delay of two samples) under a DMC with a filtered-bias (Kalman)
/// estimator. On the noise-free nominal run T0 is ARX(3, 3, 2) to the rounding floor, which
/// the selection finds, with a step response equal to the loop's linear realisation's to
/// 1e-9 (measured 1.1e-13). With a coloured output disturbance (white noise of standard
/// deviation 0.01 through 1/(1 − 0.9 q⁻¹), about 2 % of the set-point's spread) no
/// candidate is exact, BIC picks by its score, and the step response still matches to
/// 1e-2 on a unit step (measured 2.4e-3 with ARX(6, 6, 2)).
#[test]
fn higher_order_t0_with_dead_time_and_coloured_disturbance() {
    let model = ContinuousTf::new(vec![3.04], vec![63.1 * 20.0, 63.1 + 20.0, 1.0])
        .unwrap()
        .with_dead_time(20.0)
        .unwrap()
        .zoh(TS)
        .unwrap();
    let nk = model.delay();
    assert_eq!(nk, 2, "{model:?}");
    assert_eq!(model.num().len(), 3, "{model:?}");
    let dmc = MimoDmc::siso(
        dmc_config(
            100.0,
            Estimator::FilteredBias {
                gain: kalman_bias_gain(1.0),
            },
        ),
        &model,
    )
    .unwrap();
    let exact = dmc
        .nominal_loop()
        .unwrap()
        .setpoint_response()
        .step(400)
        .unwrap();
    let r = step_sequence(4000);

    let run = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&r)).unwrap();
    let data = IdData::new(&r, &run.output, TS).unwrap();
    let selection = select_arx_orders(&data, &grid(nk), OrderCriterion::Bic).unwrap();
    assert_eq!(selection.best, ArxOrders { na: 3, nb: 3, nk });
    assert_eq!(
        selection.rule,
        SelectionRule::FewestParametersAmongExactFits
    );
    let err = max_abs_diff(&selection.fit.model().step(400), &exact);
    assert!(err <= 1e-9, "noise-free: step responses differ by {err:e}");

    let white = white_noise(31, r.len(), 0.01);
    let coloured = simulate(&[1.0], &[1.0, -0.9], 0, &white);
    let signals = ExternalSignals {
        setpoint: &r,
        output_disturbance: Some(&coloured),
        measurement_noise: None,
    };
    let run = simulate_closed_loop(&dmc, &model, &signals).unwrap();
    let data = IdData::new(&r, &run.output, TS).unwrap();
    let selection = select_arx_orders(&data, &grid(nk), OrderCriterion::Bic).unwrap();
    assert_eq!(selection.rule, SelectionRule::LowestScore);
    assert!(selection.exact.is_empty() && selection.skipped.is_empty());
    let err = max_abs_diff(&selection.fit.model().step(400), &exact);
    assert!(
        err <= 1e-2,
        "disturbed: {:?} step responses differ by {err:e}",
        selection.best
    );
}

/// (c) Every candidate over-parameterised on noise-free first-order data: the selection
/// fails with a typed error carrying the first candidate's rank deficiency.
#[test]
fn all_rank_deficient_candidates_are_a_typed_error() {
    let u = step_sequence(1000);
    let y = simulate(&[0.5], &[1.0, -0.8], 1, &u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let candidates: Vec<ArxOrders> = (2..=4)
        .map(|n| ArxOrders {
            na: n,
            nb: n,
            nk: 1,
        })
        .collect();
    for criterion in CRITERIA {
        match select_arx_orders(&data, &candidates, criterion) {
            Err(Error::NoCandidateFits {
                n_candidates,
                first,
            }) => {
                assert_eq!(n_candidates, 3);
                assert!(
                    matches!(
                        *first,
                        Error::RankDeficient {
                            n_parameters: 4,
                            ..
                        }
                    ),
                    "{first:?}"
                );
            }
            other => panic!("{criterion:?}: expected NoCandidateFits, got {other:?}"),
        }
    }
    // The same for FIR lengths beyond what a periodic input excites.
    let period: Vec<f64> = white_noise(5, 6, 1.0);
    let u: Vec<f64> = (0..600).map(|k| period[k % 6]).collect();
    let y = simulate(&[1.0, 0.5], &[1.0], 0, &u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let result = select_fir_length(&data, 0, &[7, 8, 9], OrderCriterion::Bic);
    assert!(
        matches!(
            result,
            Err(Error::NoCandidateFits {
                n_candidates: 3,
                ..
            })
        ),
        "{result:?}"
    );
}

/// FIR on noise-free data: an input periodic with period 8 excites at most 8 lags, so
/// longer candidates are skipped; every length from the true 5 on fits exactly, and 5 wins
/// with the true coefficients to 1e-9.
#[test]
fn fir_length_on_noise_free_data_is_the_true_one() {
    let b = [0.9, -0.4, 0.3, 0.2, -0.1];
    let period: Vec<f64> = white_noise(8, 8, 1.0);
    let u: Vec<f64> = (0..800).map(|k| period[k % 8]).collect();
    let y = simulate(&b, &[1.0], 1, &u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let lengths: Vec<usize> = (1..=12).collect();
    for criterion in CRITERIA {
        let selection = select_fir_length(&data, 1, &lengths, criterion).unwrap();
        assert_eq!(
            selection.best,
            FirOrders { length: 5, nk: 1 },
            "{criterion:?}"
        );
        assert_eq!(
            selection.rule,
            SelectionRule::FewestParametersAmongExactFits
        );
        assert!(max_abs_diff(selection.fit.model().num(), &b) < 1e-9);
        let skipped: Vec<usize> = selection.skipped.iter().map(|(o, _)| o.length).collect();
        assert_eq!(skipped, (9..=12).collect::<Vec<_>>(), "{criterion:?}");
        let exact: Vec<usize> = selection.exact.iter().map(|o| o.length).collect();
        assert_eq!(exact, (5..=8).collect::<Vec<_>>(), "{criterion:?}");
    }
}

/// A model given as a transfer function simulates as the selection's fit reports: the
/// exact-fit rule does not change what `fit` is (the winner re-estimated on all the data).
#[test]
fn selected_fit_is_the_winner_estimated_on_all_data() {
    let u = step_sequence(1500);
    let y = DiscreteTf::new(vec![0.2, 0.1], vec![1.0, -0.7], 1.0)
        .unwrap()
        .with_delay(2)
        .filter(&u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let selection = select_arx_orders(&data, &grid(2), OrderCriterion::Bic).unwrap();
    assert_eq!(
        selection.best,
        ArxOrders {
            na: 1,
            nb: 2,
            nk: 2
        }
    );
    let direct = nomsens_ident::arx(&data, selection.best).unwrap();
    assert_eq!(direct, selection.fit);
}
