//! Third-order OE with direct feedthrough (nk = 0) and with one delay (nk = 1) on
//! ~1000-sample signals, as the Badwe et al. comparison needs them.

mod common;

use common::{max_abs_diff, simulate, white_noise};
use nomsens_ident::{ArxOrders, Error, IdData, OeOptions, OeOrders, StopReason, arx, oe};

#[test]
fn third_order_oe_with_and_without_feedthrough() {
    // Poles 0.9, 0.7 ± 0.3i; b1 ≠ 0 is a feedthrough when nk = 0.
    let num = [0.8, -0.9, 0.3];
    let den = [1.0, -2.3, 1.84, -0.522];
    for nk in [0usize, 1] {
        let u = white_noise(40 + nk as u64, 1000, 1.0);
        let clean = simulate(&num, &den, nk, &u);
        // Noise-free: the truth to 1e-8.
        let data = IdData::new(&u, &clean, 15.0).unwrap();
        let fit = oe(&data, OeOrders { nb: 3, nf: 3, nk }, &OeOptions::default()).unwrap();
        let d = fit.diagnostics();
        assert!(d.converged, "{d:?}");
        assert_ne!(d.stop_reason, StopReason::MaxIterations);
        assert_eq!(fit.model().delay(), nk);
        assert_eq!(fit.model().sample_time(), 15.0);
        assert!(
            max_abs_diff(fit.model().num(), &num) < 1e-8,
            "{:?}",
            fit.model().num()
        );
        assert!(
            max_abs_diff(fit.model().den(), &den) < 1e-8,
            "{:?}",
            fit.model().den()
        );
        // With 1 % output noise: close to the truth, stable, converged.
        let e = white_noise(50 + nk as u64, 1000, 0.01);
        let y: Vec<f64> = clean.iter().zip(&e).map(|(a, b)| a + b).collect();
        let data = IdData::new(&u, &y, 15.0).unwrap();
        let fit = oe(&data, OeOrders { nb: 3, nf: 3, nk }, &OeOptions::default()).unwrap();
        assert!(fit.diagnostics().converged);
        assert!(fit.model().is_stable().unwrap());
        assert!(
            max_abs_diff(fit.model().num(), &num) < 0.02,
            "{:?}",
            fit.model().num()
        );
        assert!(
            max_abs_diff(fit.model().den(), &den) < 0.02,
            "{:?}",
            fit.model().den()
        );
        assert!(fit.diagnostics().fit_percent > 95.0);
        // Residual variance estimates the noise variance 1e-4 (within 20 %).
        let v = fit.diagnostics().residual_variance;
        assert!((v - 1e-4).abs() < 2e-5, "residual variance {v}");
    }
}

/// An over-parameterised OE(3, 3, 0) on noise-free data from a first-order system: the
/// ARX(3, 3, 0) start is rank deficient, the start falls back to a lower order, and the
/// fit still reproduces the output (the parameters are then not unique: rank < 6).
#[test]
fn over_parameterised_oe_on_noise_free_data() {
    let u = white_noise(60, 1000, 1.0);
    let y = simulate(&[0.5], &[1.0, -0.8], 0, &u);
    let data = IdData::new(&u, &y, 1.0).unwrap();
    assert!(matches!(
        arx(
            &data,
            ArxOrders {
                na: 3,
                nb: 3,
                nk: 0
            }
        ),
        Err(Error::RankDeficient { .. })
    ));
    let fit = oe(
        &data,
        OeOrders {
            nb: 3,
            nf: 3,
            nk: 0,
        },
        &OeOptions::default(),
    )
    .unwrap();
    assert!(fit.diagnostics().converged, "{:?}", fit.diagnostics());
    assert!(
        fit.diagnostics().fit_percent > 100.0 - 1e-6,
        "{:?}",
        fit.diagnostics()
    );
    assert!(fit.model().is_stable().unwrap());
    // The model's step response equals the true one.
    let truth = simulate(&[0.5], &[1.0, -0.8], 0, &vec![1.0; 50]);
    assert!(max_abs_diff(&fit.model().step(50), &truth) < 1e-6);
}

/// Set-point-like excitation, as in the Badwe comparison: steps held 50 samples over 1000
/// samples, a third-order system with feedthrough, noise-free. OE(3, 3, 0) recovers it.
#[test]
fn third_order_oe_from_step_sequences() {
    let num = [1.0, -1.6, 0.65];
    let den = [1.0, -1.2, 0.47, -0.06];
    let levels = [1.0, -0.5, 0.8, 0.0, -1.0, 0.3, 0.9, -0.7, 0.2, -0.2];
    let u: Vec<f64> = (0..1000)
        .map(|k| levels[(k / 50) % levels.len()] * if k / 500 == 0 { 1.0 } else { 0.6 })
        .collect();
    let y = simulate(&num, &den, 0, &u);
    let data = IdData::new(&u, &y, 15.0).unwrap();
    let fit = oe(
        &data,
        OeOrders {
            nb: 3,
            nf: 3,
            nk: 0,
        },
        &OeOptions::default(),
    )
    .unwrap();
    assert!(fit.diagnostics().converged, "{:?}", fit.diagnostics());
    assert!(
        max_abs_diff(fit.model().num(), &num) < 1e-6,
        "{:?}",
        fit.model().num()
    );
    assert!(
        max_abs_diff(fit.model().den(), &den) < 1e-6,
        "{:?}",
        fit.model().den()
    );
}
