//! The theorem with the paper's controller: random DMC tunings (through the dev-dependency
//! on `nomsens-mpc`), random stable plants that differ from the model, random set-point
//! steps and output disturbances. y0 computed with the S0 of the DMC's nominal loop equals
//! the nominal loop's response to the same set-point (T0·r, the controller simulated on its
//! model), through the three-pass route and the one-pass filter; for the plain bias
//! estimator without preview, S0 = 1 − T0 does too (1-DOF). Tolerance: 1e-9 of the signal
//! scale (rounding) plus what the nominal loop states its reduced S0 (or T0) may move y0
//! by, e·‖h‖₁·max|y − ŷ| (e its stated distance from the law that ran, ‖h‖₁ its impulse
//! response's ℓ1 norm; the step model is settled to 1e-9, so e is about 5e-10).

use nomsens_assess::{Kernel, NominalModel, NominalOutputFilter, NominalSensitivity, RecordedLoop};
use nomsens_lti::{Complex, ContinuousTf, DiscreteTf, poly};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};
use proptest::prelude::*;

const TS: f64 = 15.0;

/// Σ_k |h_k| over the impulse response of a stable SISO system.
fn impulse_l1(sys: &nomsens_lti::DiscreteSs) -> f64 {
    sys.impulse(20_000).unwrap().iter().map(|v| v.abs()).sum()
}

fn model() -> DiscreteTf {
    ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap()
}

/// A stable plant of order 1–3 with real poles in (0.3, 0.95), gain in (1, 5), delay 1–3.
fn plant() -> impl Strategy<Value = DiscreteTf> {
    (
        prop::collection::vec(0.3f64..0.95, 1..=3),
        1.0f64..5.0,
        1usize..=3,
    )
        .prop_map(|(poles, gain, delay)| {
            let roots: Vec<Complex<f64>> = poles.iter().map(|&p| Complex::new(p, 0.0)).collect();
            let den = poly::from_roots(&roots);
            let dc: f64 = den.iter().sum();
            DiscreteTf::new(vec![gain * dc], den, TS)
                .unwrap()
                .with_delay(delay)
        })
}

fn steps(levels: &[f64], hold: usize) -> Vec<f64> {
    let mut r = vec![0.0; 5];
    for &level in levels {
        r.extend(std::iter::repeat_n(level, hold));
    }
    r
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: proptest::test_runner::RngSeed::Fixed(0xd3c_2026),
        ..ProptestConfig::default()
    })]

    #[test]
    fn y0_is_the_nominal_response_under_dmc(
        plant in plant(),
        log_lambda in 2.0f64..6.0,
        p in 8usize..40,
        m in 1usize..8,
        squared in any::<bool>(),
        estimator_gain in prop::option::of(0.2f64..1.0),
        preview in any::<bool>(),
        levels in prop::collection::vec(-2.0f64..2.0, 2..5),
        disturbance_level in -0.5f64..0.5,
    ) {
        let convention = if squared { WeightConvention::Squared } else { WeightConvention::Linear };
        let lambda = if squared { 10f64.powf(log_lambda / 2.0) } else { 10f64.powf(log_lambda) };
        let config = DmcConfig {
            prediction_horizon: p,
            control_horizon: m.min(p),
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-9,
            cv_weight: if squared { 550f64.sqrt() } else { 550.0 },
            move_suppression: lambda,
            weight_convention: convention,
            estimator: estimator_gain.map_or(Estimator::Bias, |gain| Estimator::FilteredBias { gain }),
            preview,
            constraints: None,
        };
        let model = model();
        let dmc = MimoDmc::siso(config, &model).unwrap();
        // Only stable loops are assessed (an unstable one is refused by the simulation).
        prop_assume!(dmc.loop_spectral_radius(&plant.to_ss().unwrap()).unwrap() < 0.98);
        let r = steps(&levels, 80);
        let mut disturbance = vec![0.0; r.len()];
        for d in disturbance.iter_mut().skip(r.len() / 2) {
            *d = disturbance_level;
        }
        let signals = ExternalSignals { setpoint: &r, output_disturbance: Some(&disturbance), measurement_noise: None };
        let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
        let nominal = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&r)).unwrap();

        let nominal_model = NominalModel::from_tf(&model).unwrap();
        let data = RecordedLoop::with_model(&run.setpoint, &run.input, &run.output, &nominal_model).unwrap();
        let nominal_loop = dmc.nominal_loop().unwrap();
        let s0 = NominalSensitivity::from_ss(nominal_loop.output_sensitivity().clone()).unwrap();
        let y0 = data.nominal_output(&s0).unwrap();
        let scale = run.output.iter().chain(&r).fold(1.0f64, |m, v| m.max(v.abs()));
        let residual = run.output.iter().zip(&run.model_output).fold(0.0f64, |m, (y, yh)| m.max((y - yh).abs()));
        let max_r = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let t0_bound = nominal_loop.setpoint_response_error() * impulse_l1(nominal_loop.setpoint_response());
        let tolerance = 1e-9 * scale
            + nominal_loop.output_sensitivity_error() * impulse_l1(nominal_loop.output_sensitivity()) * residual
            + t0_bound * max_r;
        let err = y0.iter().zip(&nominal.output).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(err <= tolerance, "S0: error {err:e} (scale {scale}, bound {tolerance:e})");
        // The one-pass filter (the low-order cascade for these realisations, the rational
        // kernel for larger ones) gives the same.
        let filter = NominalOutputFilter::new(&s0, &nominal_model).unwrap();
        prop_assert!(
            matches!(filter.kernel(), Kernel::Rational { .. } | Kernel::Cascade),
            "kernel {:?}",
            filter.kernel()
        );
        let y0_one_pass = filter.nominal_output(&run.input, &run.output).unwrap();
        let err = y0_one_pass.iter().zip(&nominal.output).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        prop_assert!(err <= tolerance, "one pass: error {err:e} (scale {scale}, kernel {:?})", filter.kernel());

        if estimator_gain.is_none() && !preview {
            let s0_from_t0 = NominalSensitivity::from_complementary_ss(nominal_loop.setpoint_response()).unwrap();
            let y0_t0 = data.nominal_output(&s0_from_t0).unwrap();
            let err = y0_t0.iter().zip(&nominal.output).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
            let tolerance = tolerance + t0_bound * residual;
            prop_assert!(err <= tolerance, "1 − T0: error {err:e} (scale {scale})");
        }
    }
}
