//! Order selection: AIC, BIC and a validation split pick the true ARX orders and FIR
//! length on noisy data from a known system.

mod common;

use common::{simulate, white_noise};
use nomsens_ident::{ArxOrders, IdData, OrderCriterion, select_arx_orders, select_fir_length};

fn noisy_arx_data(seed: u64) -> (Vec<f64>, Vec<f64>) {
    // A second-order ARX system: y = B/A u + e/A, so ARX(2, 2, 1) is the true structure.
    let num = [0.6, 0.3];
    let den = [1.0, -1.2, 0.5];
    let u = white_noise(seed, 3000, 1.0);
    let e = white_noise(seed + 1, 3000, 0.05);
    let y_u = simulate(&num, &den, 1, &u);
    let y_e = simulate(&[1.0], &den, 0, &e);
    let y = y_u.iter().zip(&y_e).map(|(a, b)| a + b).collect();
    (u, y)
}

#[test]
fn criteria_pick_the_true_arx_orders() {
    let (u, y) = noisy_arx_data(10);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let mut candidates = Vec::new();
    for na in 1..=4 {
        for nb in 1..=4 {
            candidates.push(ArxOrders { na, nb, nk: 1 });
        }
    }
    let truth = ArxOrders {
        na: 2,
        nb: 2,
        nk: 1,
    };
    let bic = select_arx_orders(&data, &candidates, OrderCriterion::Bic).unwrap();
    assert_eq!(bic.best, truth);
    assert_eq!(bic.scores.len(), candidates.len());
    assert_eq!(bic.fit.diagnostics().n_parameters, 4);
    // A validation split does not penalise a spare parameter much: it must not under-fit,
    // and the truth must score within 0.5 % of the winner.
    let validation = select_arx_orders(
        &data,
        &candidates,
        OrderCriterion::Validation {
            estimation_fraction: 0.6,
        },
    )
    .unwrap();
    assert!(
        validation.best.na >= 2 && validation.best.nb >= 2,
        "{:?}",
        validation.best
    );
    let best_score = validation
        .scores
        .iter()
        .map(|s| s.1)
        .fold(f64::INFINITY, f64::min);
    let truth_score = validation.scores.iter().find(|s| s.0 == truth).unwrap().1;
    assert!(
        truth_score <= 1.005 * best_score,
        "{truth_score} vs {best_score}"
    );
    // Under-fitted candidates score clearly worse on validation data.
    let under = validation
        .scores
        .iter()
        .find(|s| {
            s.0 == ArxOrders {
                na: 1,
                nb: 1,
                nk: 1,
            }
        })
        .unwrap()
        .1;
    assert!(under > 2.0 * best_score);
    // AIC may over-fit by a parameter or two, but never under-fits here.
    let aic = select_arx_orders(&data, &candidates, OrderCriterion::Aic).unwrap();
    assert!(aic.best.na >= 2 && aic.best.nb >= 2, "{:?}", aic.best);
}

#[test]
fn bic_picks_the_true_fir_length() {
    let b: Vec<f64> = (0..12)
        .map(|i| 0.8f64.powi(i) * if i % 2 == 0 { 1.0 } else { -0.5 })
        .collect();
    let u = white_noise(20, 4000, 1.0);
    let e = white_noise(21, 4000, 0.01);
    let y: Vec<f64> = simulate(&b, &[1.0], 2, &u)
        .iter()
        .zip(&e)
        .map(|(a, b)| a + b)
        .collect();
    let data = IdData::new(&u, &y, 1.0).unwrap();
    let lengths: Vec<usize> = (4..=24).collect();
    let selection = select_fir_length(&data, 2, &lengths, OrderCriterion::Bic).unwrap();
    assert_eq!(selection.best.length, 12);
    assert_eq!(selection.best.nk, 2);
    // The fast FIR simulation behind the fit % agrees with the model's own filter.
    let fit = nomsens_ident::compare_fit_percent(selection.fit.model(), &data);
    assert!((fit - selection.fit.diagnostics().fit_percent).abs() < 1e-9);
}
