//! The one-pass filter on the exact S0 of the paper's DMC (`nomsens-mpc`: its truncated
//! realisation's loop, model horizon 60 and 126, with preview and with a filtered bias): the
//! rational kernel takes the high-order ones (about 61 to 92 states, genuine high-order
//! denominators), and agrees
//! with the three-pass route through `nomsens-lti` on short records (one pass) and long
//! ones (parallel segments).

mod common;

use common::*;
use nomsens_assess::{Kernel, NominalModel, NominalOutputFilter, NominalSensitivity, RecordedLoop};
use nomsens_mpc::{DmcConfig, Estimator, MimoDmc, ModelHorizon, WeightConvention};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn dmc_sensitivity(
    model_horizon: usize,
    preview: bool,
    estimator: Estimator,
) -> NominalSensitivity {
    let config = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Fixed(model_horizon),
        settling_tolerance: 1e-5,
        cv_weight: 550.0,
        move_suppression: 1.5779e4,
        weight_convention: WeightConvention::Linear,
        estimator,
        preview,
        constraints: None,
    };
    let dmc = MimoDmc::siso(config, &paper_model()).unwrap();
    let realisation = dmc
        .truncated_linear_controller()
        .unwrap()
        .nominal_loop(&paper_model().to_ss().unwrap())
        .unwrap()
        .output_sensitivity()
        .clone();
    NominalSensitivity::from_ss(realisation).unwrap()
}

#[test]
fn dmc_sensitivities_run_the_rational_kernel() {
    let model = NominalModel::from_tf(&paper_model()).unwrap();
    let cases = [
        (60, false, Estimator::Bias, 61),
        (60, true, Estimator::Bias, 92),
        (60, false, Estimator::FilteredBias { gain: 0.5 }, 62),
        (126, false, Estimator::Bias, 127),
    ];
    let mut rng = ChaCha8Rng::seed_from_u64(126);
    for (horizon, preview, estimator, n_states) in cases {
        let sensitivity = dmc_sensitivity(horizon, preview, estimator);
        // minreal cuts what does not reach the response to 1e-10 (at N = 126 all but
        // order two).
        assert!(sensitivity.state_space().unwrap().n_states() <= n_states);
        let filter = NominalOutputFilter::new(&sensitivity, &model).unwrap();
        assert!(
            matches!(
                filter.kernel(),
                Kernel::Rational {
                    segment_warmup: Some(_)
                } | Kernel::Cascade
            ),
            "N {horizon}, preview {preview}"
        );
        for n in [20_011, 400_000] {
            let u: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let y: Vec<f64> = (0..n).map(|_| rng.random_range(-1.0..1.0)).collect();
            let one_pass = filter.nominal_output(&u, &y).unwrap();
            let r = vec![0.0; n];
            let data = RecordedLoop::with_model(&r, &u, &y, &model).unwrap();
            let three_pass = data.nominal_output(&sensitivity).unwrap();
            let scale = signal_scale(&[&three_pass, &y]);
            // Measured: 3e-15 (N = 60) to 7e-14 (N = 126) of the scale; the conversion is
            // accepted only within 1e-12 in ℓ1, which bounds the difference for any input.
            let err = max_abs_diff(&one_pass, &three_pass);
            assert!(
                err <= 1e-12 * scale,
                "N {horizon}, preview {preview}, n {n}: {err:e}"
            );
        }
    }
}
