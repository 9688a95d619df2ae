//! A DMC with more MVs than CVs: the MV direction the model's gain does not see holds
//! whatever value a transient leaves it at, a mode at 1 of the loop that y does not show.
//! The nominal loop is still the low-order one, stable in what the outputs see, and its
//! S0 and T_r agree with the truncated law that runs.

mod common;

use common::fopdt;
use nomsens_mpc::{
    MimoDmc, MimoDmcConfig, MimoEstimator, ModelHorizon, REDUCED_LAW_MAX_ERROR, WeightConvention,
    kalman_bias_gain,
};

/// The Wood–Berry column with a third MV (minutes, sampled every minute).
fn wood_berry_with_a_third_mv() -> nomsens_lti::DiscreteTfm {
    nomsens_lti::ContinuousTfm::new(vec![
        vec![
            fopdt(12.8, 16.7, 1.0),
            fopdt(-18.9, 21.0, 3.0),
            fopdt(3.8, 14.9, 8.0),
        ],
        vec![
            fopdt(6.6, 10.9, 7.0),
            fopdt(-19.4, 14.4, 3.0),
            fopdt(4.9, 13.2, 3.0),
        ],
    ])
    .unwrap()
    .zoh(1.0)
    .unwrap()
}

#[test]
fn the_nominal_loop_of_a_non_square_dmc_is_below_the_unit_circle() {
    let model = wood_berry_with_a_third_mv();
    for estimator in [
        MimoEstimator::Bias,
        MimoEstimator::FilteredBias {
            gains: vec![kalman_bias_gain(2.0); 2],
        },
    ] {
        let config = MimoDmcConfig {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0, 1.0],
            move_suppressions: vec![1.0, 1.0, 1.0],
            weight_convention: WeightConvention::Linear,
            estimator: estimator.clone(),
            preview: false,
            constraints: None,
        };
        let dmc = MimoDmc::new(config, &model).unwrap();
        let nominal = dmc.nominal_loop().unwrap();
        let radius = nominal.spectral_radius();
        // Below one; the held MV direction may leave a mode within rounding of it.
        assert!(radius < 1.0, "{estimator:?}: radius {radius}");
        assert!(nominal.output_sensitivity_error() <= REDUCED_LAW_MAX_ERROR);
        assert!(nominal.setpoint_response_error() <= REDUCED_LAW_MAX_ERROR);
        let s0 = nominal.output_sensitivity();
        assert_eq!((s0.n_outputs(), s0.n_inputs()), (2, 2));
        assert!(s0.spectral_radius().unwrap() < 1.0);
    }
}
