//! T0 of the paper's DMC identified from its own nominal closed-loop data.
//!
//! With the bias correction and a first-order model, the unconstrained DMC's nominal T0
//! is second order up to the truncation of the step model at N: with N settled to 1e-13
//! (N = 126 at 15 s), ARX(2, 2, 1) fitted to a closed-loop run with a random binary
//! set-point reproduces the exact T0 (the loop's linear realisation, 127 states) to 1e-8,
//! and more parameters than that are reported rank-deficient (noise-free data).

use nomsens_ident::{ArxOrders, Error, IdData, arx};
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention,
    simulate_closed_loop,
};

const TS: f64 = 15.0;

/// A random binary ±1 set-point held for 10–20 samples, from a fixed linear congruence.
fn binary_setpoint(n: usize) -> Vec<f64> {
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    let mut r = Vec::with_capacity(n);
    let mut level = 1.0;
    while r.len() < n {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        let hold = 10 + (state >> 60) as usize;
        r.extend(std::iter::repeat_n(level, hold.min(n - r.len())));
        level = -level;
    }
    r
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn arx_of_the_right_order_reproduces_the_dmc_t0() {
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap();
    // Table 2's fast and slow move suppression (linear weights): both loops are stable
    // with plant = model.
    for move_suppression in [100.0, 50_000.0] {
        let config = DmcConfig {
            prediction_horizon: 32,
            control_horizon: 8,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-13,
            cv_weight: 550.0,
            move_suppression,
            weight_convention: WeightConvention::Linear,
            estimator: Estimator::Bias,
            preview: false,
            constraints: None,
        };
        let dmc = MimoDmc::siso(config, &model).unwrap();
        let r = binary_setpoint(3000);
        let run = simulate_closed_loop(&dmc, &model, &ExternalSignals::setpoint_only(&r)).unwrap();
        let data = IdData::new(&r, &run.output, TS).unwrap();
        let fit = arx(
            &data,
            ArxOrders {
                na: 2,
                nb: 2,
                nk: 1,
            },
        )
        .unwrap();

        let exact = dmc.nominal_loop().unwrap().setpoint_response().clone();
        let zero = vec![0.0; exact.n_states()];
        let step_exact = exact.step(400).unwrap();
        let step_identified = fit.model().step(400);
        let err = max_abs_diff(&step_identified, &step_exact);
        assert!(
            err <= 1e-8,
            "λ = {move_suppression}: step responses differ by {err:e}"
        );
        // And on a fresh signal the fit never saw.
        let probe: Vec<f64> = (0..500)
            .map(|k| ((k * 37 % 23) as f64 - 11.0) / 11.0)
            .collect();
        let err = max_abs_diff(
            &fit.model().filter(&probe),
            &exact.simulate(&probe, &zero).unwrap(),
        );
        assert!(
            err <= 1e-8,
            "λ = {move_suppression}: probe responses differ by {err:e}"
        );

        // Over-parameterised on noise-free data: the regressor loses rank, and says so.
        let over = arx(
            &data,
            ArxOrders {
                na: 4,
                nb: 4,
                nk: 1,
            },
        );
        assert!(matches!(over, Err(Error::RankDeficient { .. })), "{over:?}");
    }
}
