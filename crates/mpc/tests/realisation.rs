//! The DMC's two linear realisations against its closed-loop simulation, and the
//! sensitivities its nominal loop gives: the truncated one (the law as it runs) to
//! rounding, the low-order one (its prediction in the model's state space) to rounding
//! when the step response's tail beyond N vanishes, and S0 and T_r within the bounds the
//! nominal loop states.

mod common;

use common::reduction_bound;
use common::{
    FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION, max_abs_diff, model1, model2, model3,
    paper_config, setpoint_steps,
};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteSs, DiscreteTf};
use nomsens_mpc::{
    DmcConfig, Estimator, ExternalSignals, LinearController, MimoDmc, MimoEstimator,
    WeightConvention, kalman_bias_gain, simulate_closed_loop,
};

fn simulate_ss(system: &DiscreteSs, input: &[f64]) -> Vec<f64> {
    system
        .simulate(input, &vec![0.0; system.n_states()])
        .unwrap()
}

fn configs() -> Vec<(&'static str, DmcConfig)> {
    let fast = paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear);
    let slow_squared = paper_config(SLOW_MOVE_SUPPRESSION, WeightConvention::Squared);
    vec![
        ("bias", fast.clone()),
        ("bias_squared_slow", slow_squared.clone()),
        (
            "filtered",
            DmcConfig {
                estimator: Estimator::FilteredBias {
                    gain: kalman_bias_gain(1.0),
                },
                ..fast.clone()
            },
        ),
        (
            "preview",
            DmcConfig {
                preview: true,
                ..fast.clone()
            },
        ),
        (
            "filtered_preview",
            DmcConfig {
                preview: true,
                estimator: Estimator::FilteredBias { gain: 0.3 },
                ..slow_squared
            },
        ),
    ]
}

/// Runs `plant` under `controller` (a realisation with inputs w and y) sample by sample
/// through `LinearController::step` and `update`: y(k) = plant + v(k), then u(k). Returns
/// (u, y).
fn run_realisation(
    controller: &LinearController,
    plant: &DiscreteTf,
    w: &[f64],
    disturbance: &[f64],
) -> (Vec<f64>, Vec<f64>) {
    let plant = plant.to_ss().unwrap();
    let mut state = controller.new_state();
    let mut x = DVector::zeros(plant.n_states());
    let (mut inputs, mut outputs) = (Vec::new(), Vec::new());
    let mut u = [0.0];
    for (k, &w) in w.iter().enumerate() {
        let y = (plant.c() * &x)[0] + disturbance[k];
        controller.step(&state, &[w], &[y], &mut u).unwrap();
        controller.update(&mut state, &[w], &[y]).unwrap();
        inputs.push(u[0]);
        outputs.push(y);
        x = plant.a() * &x + plant.b() * u[0];
    }
    (inputs, outputs)
}

fn realisation_setpoint(dmc: &MimoDmc, setpoint: &[f64]) -> Vec<f64> {
    let w = dmc.realisation_setpoint(&DMatrix::from_column_slice(setpoint.len(), 1, setpoint));
    w.as_slice().to_vec()
}

/// The truncated realisation is the law as `step` runs it: on a mismatched plant with an
/// output disturbance, its u and y equal the closed-loop simulation's to 1e-10 over 1000
/// samples (signals of order 1, so about 10⁶ ε), for every estimator and preview setting.
#[test]
fn truncated_realisation_is_the_law() {
    let setpoint = setpoint_steps(1000, 150);
    let disturbance: Vec<f64> = (0..1000)
        .map(|k| if k >= 400 { 0.25 } else { 0.0 } + 0.05 * (0.07 * k as f64).sin())
        .collect();
    for plant in [model1(), model2(), model3()] {
        for (name, config) in configs() {
            let dmc = MimoDmc::siso(config, &model1()).unwrap();
            if dmc.loop_spectral_radius(&plant.to_ss().unwrap()).unwrap() >= 1.0 {
                continue;
            }
            let signals = ExternalSignals {
                setpoint: &setpoint,
                output_disturbance: Some(&disturbance),
                measurement_noise: None,
            };
            let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
            let w = realisation_setpoint(&dmc, &setpoint);
            let controller = dmc.truncated_linear_controller().unwrap();
            let (u, y) = run_realisation(&controller, &plant, &w, &disturbance);
            let u_err = max_abs_diff(&run.input, &u);
            let y_err = max_abs_diff(&run.output, &y);
            assert!(
                u_err < 1e-10 && y_err < 1e-10,
                "{name}: |Δu| {u_err:e}, |Δy| {y_err:e}"
            );
        }
    }
}

/// The low-order realisation differs from the law only through the step response beyond
/// N: with N where the response has settled to 1e-13 (its tail below rounding of the
/// gains' effect), its u equals the closed-loop simulation's to 1e-9 on a mismatched,
/// disturbed plant, for every estimator and preview setting.
#[test]
fn low_order_realisation_is_the_law_when_the_tail_vanishes() {
    let setpoint = setpoint_steps(1000, 150);
    let disturbance: Vec<f64> = (0..1000).map(|k| 0.25 * f64::from(k >= 400)).collect();
    for (name, config) in configs() {
        let config = DmcConfig {
            settling_tolerance: 1e-13,
            ..config
        };
        let dmc = MimoDmc::siso(config, &model1()).unwrap();
        let signals = ExternalSignals {
            setpoint: &setpoint,
            output_disturbance: Some(&disturbance),
            measurement_noise: None,
        };
        let run = simulate_closed_loop(&dmc, &model3(), &signals).unwrap();
        let w = realisation_setpoint(&dmc, &setpoint);
        let controller = dmc.linear_controller().unwrap();
        assert_eq!(
            controller.n_states(),
            controller.n_states().min(2 + 1 + 31),
            "{name}"
        );
        let (u, _) = run_realisation(&controller, &model3(), &w, &disturbance);
        let u_err = max_abs_diff(&run.input, &u);
        assert!(u_err < 1e-9, "{name}: |Δu| {u_err:e}");
    }
}

/// Mismatched plant with an output disturbance: y = T·w + S·v by superposition, T and S of
/// the truncated realisation closed around the plant (`LinearController::nominal_loop`
/// with the plant as its model, reduced at 1e-10), to 1e-9.
#[test]
fn mismatched_simulation_is_the_superposition_of_its_channels() {
    let setpoint = setpoint_steps(1000, 150);
    let disturbance: Vec<f64> = (0..1000)
        .map(|k| if k >= 400 { 0.25 } else { 0.0 } + 0.05 * (0.07 * k as f64).sin())
        .collect();
    for plant in [model2(), model3()] {
        for (name, config) in configs() {
            let dmc = MimoDmc::siso(config, &model1()).unwrap();
            let plant_ss = plant.to_ss().unwrap();
            let Ok(channels) = dmc
                .truncated_linear_controller()
                .unwrap()
                .nominal_loop(&plant_ss)
            else {
                continue;
            };
            let signals = ExternalSignals {
                setpoint: &setpoint,
                output_disturbance: Some(&disturbance),
                measurement_noise: None,
            };
            let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
            let w = realisation_setpoint(&dmc, &setpoint);
            let from_setpoint = simulate_ss(channels.setpoint_response(), &w);
            let from_disturbance = simulate_ss(channels.output_sensitivity(), &disturbance);
            let y_linear: Vec<f64> = from_setpoint
                .iter()
                .zip(&from_disturbance)
                .map(|(a, b)| a + b)
                .collect();
            let y_err = max_abs_diff(&run.output, &y_linear);
            assert!(y_err < 1e-9, "{name}: y differs by {y_err:e}");
        }
    }
}

fn one_minus_response(t0: &DiscreteSs, input: &[f64]) -> Vec<f64> {
    simulate_ss(&t0.one_minus().unwrap(), input)
}

fn probe_input() -> Vec<f64> {
    // A unit pulse, then a step, then a slow sine: every mode gets excited.
    (0..600)
        .map(|k| match k {
            0 => 1.0,
            1..=199 => 0.0,
            200..=399 => 1.0,
            _ => (0.05 * k as f64).sin(),
        })
        .collect()
}

/// Plain bias without preview is one-degree-of-freedom: S0 = 1 − T0, to 1e-10 on the
/// responses to a pulse, a step and a sine (600 samples), for both conventions and tunings
/// (both from the one low-order loop, each cut by `minreal` at 1e-10).
#[test]
fn bias_without_preview_has_s0_equal_one_minus_t0() {
    let input = probe_input();
    for convention in [WeightConvention::Linear, WeightConvention::Squared] {
        for move_suppression in [FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION] {
            let dmc = MimoDmc::siso(paper_config(move_suppression, convention), &model1()).unwrap();
            let nominal = dmc.nominal_loop().unwrap();
            let s0 = simulate_ss(nominal.output_sensitivity(), &input);
            let complement = one_minus_response(nominal.setpoint_response(), &input);
            let err = max_abs_diff(&s0, &complement);
            assert!(
                err < 1e-10,
                "{convention:?} {move_suppression}: |S0 − (1 − T0)| = {err:e}"
            );
        }
    }
}

/// Preview and the filtered bias make the law two-degree-of-freedom: S0 ≠ 1 − T0 by far
/// more than rounding (at least 0.01 on these responses).
#[test]
fn preview_and_filtered_bias_break_s0_equal_one_minus_t0() {
    let input = probe_input();
    for (name, config) in configs() {
        if matches!(config.estimator, Estimator::Bias) && !config.preview {
            continue;
        }
        let dmc = MimoDmc::siso(config, &model1()).unwrap();
        let nominal = dmc.nominal_loop().unwrap();
        let s0 = simulate_ss(nominal.output_sensitivity(), &input);
        let complement = one_minus_response(nominal.setpoint_response(), &input);
        let gap = max_abs_diff(&s0, &complement);
        assert!(gap > 1e-2, "{name}: S0 and 1 − T0 differ only by {gap:e}");
    }
}

/// docs/method.md §2: y − y0 = S0·(y − ŷ) for any linear controller, y0 the nominal loop's
/// output. Checked on mismatched runs for every estimator and preview setting, to 1e-9
/// (rounding) plus the bound the low-order S0's stated distance allows; with a
/// two-degree-of-freedom law the paper's 1 − T0 misses by more than 0.01.
#[test]
fn output_sensitivity_recovers_nominal_output() {
    let setpoint = setpoint_steps(900, 150);
    let plant = model3();
    for (name, config) in configs() {
        let dmc = MimoDmc::siso(config, &model1()).unwrap();
        let signals = ExternalSignals::setpoint_only(&setpoint);
        let run = simulate_closed_loop(&dmc, &plant, &signals).unwrap();
        let nominal_run = simulate_closed_loop(&dmc, &model1(), &signals).unwrap();
        let nominal = dmc.nominal_loop().unwrap();
        let residual: Vec<f64> = run
            .output
            .iter()
            .zip(&run.model_output)
            .map(|(y, yh)| y - yh)
            .collect();
        let correction = simulate_ss(nominal.output_sensitivity(), &residual);
        let y0: Vec<f64> = run
            .output
            .iter()
            .zip(&correction)
            .map(|(y, c)| y - c)
            .collect();
        let max_residual = residual.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tolerance = 1e-9 + reduction_bound(&nominal, max_residual, 0.0);
        let err = max_abs_diff(&y0, &nominal_run.output);
        assert!(
            err <= tolerance,
            "{name}: y0 from S0 misses the nominal output by {err:e}"
        );
        let paper = one_minus_response(nominal.setpoint_response(), &residual);
        let y0_paper: Vec<f64> = run.output.iter().zip(&paper).map(|(y, c)| y - c).collect();
        let paper_err = max_abs_diff(&y0_paper, &nominal_run.output);
        let one_dof =
            matches!(dmc.config().estimator, MimoEstimator::Bias) && !dmc.config().preview;
        if one_dof {
            let bound = tolerance + reduction_bound(&nominal, 0.0, max_residual);
            assert!(paper_err <= bound, "{name}: 1 − T0 misses by {paper_err:e}");
        } else {
            assert!(
                paper_err > 1e-2,
                "{name}: 1 − T0 misses only by {paper_err:e}"
            );
        }
    }
}

/// FilteredBias with gain one is the plain bias: same realisation outputs.
#[test]
fn filtered_bias_with_unit_gain_is_the_plain_bias() {
    let config = paper_config(FAST_MOVE_SUPPRESSION, WeightConvention::Linear);
    let plain = MimoDmc::siso(config.clone(), &model1()).unwrap();
    let unit = MimoDmc::siso(
        DmcConfig {
            estimator: Estimator::FilteredBias { gain: 1.0 },
            ..config
        },
        &model1(),
    )
    .unwrap();
    let setpoint = setpoint_steps(500, 100);
    let a = simulate_closed_loop(
        &plain,
        &model3(),
        &ExternalSignals::setpoint_only(&setpoint),
    );
    let b = simulate_closed_loop(&unit, &model3(), &ExternalSignals::setpoint_only(&setpoint));
    let (a, b) = (a.unwrap(), b.unwrap());
    assert!(max_abs_diff(&a.input, &b.input) < 1e-12);
}
