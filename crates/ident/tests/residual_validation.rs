//! Validation helpers: NRMSE fit as MATLAB's `compare`, residual whiteness and
//! residual–input independence with their confidence bound.

mod common;

use common::{simulate, white_noise};
use nomsens_ident::{
    ArxOrders, IdData, NORMAL_99, OeOptions, OeOrders, arx, compare_fit_percent, nrmse_fit_percent,
    oe, residual_analysis,
};

#[test]
fn nrmse_fit_closed_forms() {
    let y = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(nrmse_fit_percent(&y, &y).unwrap(), 100.0);
    // Predicting the mean gives 0 %.
    assert!(nrmse_fit_percent(&y, &[2.5; 4]).unwrap().abs() < 1e-12);
    // ‖y − ŷ‖ = 1 against ‖y − ȳ‖ = √5: fit = 100 (1 − 1/√5).
    let fit = nrmse_fit_percent(&y, &[1.0, 2.0, 3.0, 5.0]).unwrap();
    assert!((fit - 100.0 * (1.0 - 1.0 / 5f64.sqrt())).abs() < 1e-12);
    assert!(nrmse_fit_percent(&y, &[1.0]).is_err());
}

/// The right OE model leaves white residuals independent of u; an under-modelled one does
/// not. 5000 samples, 99 % bounds (2.576/√N), lags 1..=20.
#[test]
fn residual_tests_separate_right_and_wrong_models() {
    let num = [0.4, 0.2];
    let den = [1.0, -1.5, 0.7];
    let n = 5000;
    let u = white_noise(30, n, 1.0);
    let e = white_noise(31, n, 0.1);
    let y: Vec<f64> = simulate(&num, &den, 1, &u)
        .iter()
        .zip(&e)
        .map(|(a, b)| a + b)
        .collect();
    let data = IdData::new(&u, &y, 1.0).unwrap();

    let right = oe(
        &data,
        OeOrders {
            nb: 2,
            nf: 2,
            nk: 1,
        },
        &OeOptions::default(),
    )
    .unwrap();
    let analysis = residual_analysis(&right.residuals(&data), &u, 20, NORMAL_99).unwrap();
    assert!((analysis.bound - NORMAL_99 / (n as f64).sqrt()).abs() < 1e-15);
    assert_eq!(analysis.autocorrelation.len(), 21);
    assert_eq!(analysis.cross_correlation.len(), 41);
    assert!((analysis.autocorrelation[0] - 1.0).abs() < 1e-12);
    // At 99 % over 20 (41) lags, about 0.2 (0.4) exceedances are expected by chance; this
    // realisation has one at lag 3 (0.038 against 0.036), the noise's own.
    assert!(
        analysis.autocorrelation_exceedances <= 1,
        "{:?}",
        analysis.autocorrelation
    );
    assert!(
        analysis.cross_correlation_exceedances <= 1,
        "{:?}",
        analysis.cross_correlation
    );
    let noise_only = residual_analysis(&e, &u, 20, NORMAL_99).unwrap();
    for (a, b) in analysis
        .autocorrelation
        .iter()
        .zip(&noise_only.autocorrelation)
    {
        assert!(
            (a - b).abs() < analysis.bound / 4.0,
            "{a} vs the noise's {b}"
        );
    }
    // The residuals of the right model are the noise, up to estimation error.
    let fit = compare_fit_percent(right.model(), &data);
    assert!((fit - right.diagnostics().fit_percent).abs() < 1e-9);

    let wrong = arx(
        &data,
        ArxOrders {
            na: 1,
            nb: 1,
            nk: 1,
        },
    )
    .unwrap();
    let analysis = residual_analysis(&wrong.residuals(&data), &u, 20, NORMAL_99).unwrap();
    assert!(!analysis.white);
    assert!(!analysis.independent_of_input);
    assert!(analysis.autocorrelation_exceedances >= 5, "{analysis:?}");
    assert!(analysis.cross_correlation_exceedances >= 3, "{analysis:?}");
}
