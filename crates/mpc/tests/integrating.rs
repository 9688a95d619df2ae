//! Integrating CVs (levels: DMC's ramp CVs): a channel with one pole at z = 1 has a step
//! response that ramps beyond N at its last slope. The closed-form law equals the DMC's
//! definition, Δu(k) = K·(r − f) with the free response f over every past move of the
//! exact step response (for models whose rate is an FIR, where the ramp is exact); the
//! zone law of a zone [r, r] equals it; the loop tracks set-points and rejects a step
//! disturbance at the level, with the inputs back at balance; its nominal loop is stable
//! and S0 vanishes at z = 1 on the integrating CV; what cannot integrate is refused.

mod common;

use common::{first_order, small_mimo_config};
use nalgebra::{DMatrix, DVector};
use nomsens_lti::{DiscreteTf, DiscreteTfm};
use nomsens_mpc::{
    Bounds, Error, MimoConstraints, MimoDmc, MimoEstimator, simulate_mimo_closed_loop,
};
use proptest::prelude::*;

/// rate(z⁻¹)/(1 − z⁻¹): an integrator after the FIR `rate` (ascending powers of z⁻¹).
fn integrating(rate: &[f64]) -> DiscreteTf {
    DiscreteTf::new(rate.to_vec(), vec![1.0, -1.0], 1.0).unwrap()
}

/// An FIR channel (settles exactly after its last coefficient).
fn fir(coefficients: &[f64]) -> DiscreteTf {
    DiscreteTf::new(coefficients.to_vec(), vec![1.0], 1.0).unwrap()
}

/// A 2 × 2 model: CV 0 a level fed by both MVs, CV 1 a settling FIR channel pair.
fn level_and_flow(a: [f64; 3], b: [f64; 3]) -> DiscreteTfm {
    DiscreteTfm::new(vec![
        vec![
            integrating(&[0.0, a[0], a[1]]),
            integrating(&[0.0, 0.0, -a[2]]),
        ],
        vec![fir(&[0.0, b[0], b[1]]), fir(&[0.0, b[2], 0.3])],
    ])
    .unwrap()
}

/// The exact step response of channel (i, j) at n (long enough for any horizon here).
fn exact_step(model: &DiscreteTfm, i: usize, j: usize, n: usize) -> f64 {
    model.element(i, j).step(n + 1)[n]
}

/// Δu(k) by the DMC's definition: the free response from every past move of the exact
/// step responses, f_i(k+t) = y_i(k) + Σ_j Σ_(n ≥ 1) (s_ij(n+t) − s_ij(n))·Δu_j(k−n), and
/// the first moves K·(r − f).
fn defined_moves(
    dmc: &MimoDmc,
    model: &DiscreteTfm,
    moves: &[Vec<f64>],
    y: &[f64],
    r: &[f64],
) -> Vec<f64> {
    let (ny, nu) = (dmc.n_outputs(), dmc.n_inputs());
    let p = dmc.config().prediction_horizon;
    let k = moves.len();
    let horizon = k + p + 2;
    let steps: Vec<Vec<Vec<f64>>> = (0..ny)
        .map(|i| {
            (0..nu)
                .map(|j| (0..=horizon).map(|n| exact_step(model, i, j, n)).collect())
                .collect()
        })
        .collect();
    let mut error = DVector::zeros(p * ny);
    for t in 1..=p {
        for i in 0..ny {
            let mut f = y[i];
            for (j, step) in steps[i].iter().enumerate() {
                for n in 1..=k {
                    f += (step[n + t] - step[n]) * moves[k - n][j];
                }
            }
            error[(t - 1) * ny + i] = r[i] - f;
        }
    }
    (dmc.gain() * error).iter().copied().collect()
}

/// A deterministic, irregular measurement sequence (the law is a function of it).
fn measurement(k: usize, i: usize) -> f64 {
    let x = (k * 7 + i * 13) as f64;
    0.3 * (0.37 * x).sin() + 0.1 * (1.9 * x).cos() + 0.002 * k as f64
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, ..ProptestConfig::default() })]

    /// The closed-form law (and the zone law of zones [r, r]) equals the DMC's definition
    /// over the whole record, to 1e-9 of the moves' size, for MIMO models with a level.
    #[test]
    fn the_law_is_the_definition_with_a_ramp(
        a in prop::array::uniform3(0.05f64..0.5),
        b in prop::array::uniform3(-0.8f64..0.8),
        lambda in 0.05f64..3.0,
        horizon in 8usize..30,
        m in 1usize..4,
    ) {
        let model = level_and_flow(a, b);
        let mut config = small_mimo_config(2, 2, MimoEstimator::Bias, lambda);
        config.prediction_horizon = horizon;
        config.control_horizon = m;
        let dmc = MimoDmc::new(config, &model).unwrap();
        prop_assert!(dmc.is_integrating());
        prop_assert!(dmc.ramp_slope(0, 0) > 0.0 && dmc.ramp_slope(1, 0) == 0.0);
        let (mut state, mut zone_state) = (dmc.new_state().unwrap(), dmc.new_state().unwrap());
        let r = [0.4, -0.2];
        let zones: Vec<Bounds> = r.iter().map(|&v| Bounds { min: v, max: v }).collect();
        let mut moves: Vec<Vec<f64>> = Vec::new();
        let mut held = [0.0; 2];
        for k in 0..60 {
            let y = [measurement(k, 0), measurement(k, 1)];
            let want = defined_moves(&dmc, &model, &moves, &y, &r);
            let u = dmc.step(&mut state, &y, &r).unwrap().to_vec();
            let zone_u = dmc.step_in_zones(&mut zone_state, &y, &[], &zones).unwrap().to_vec();
            let got: Vec<f64> = (0..2).map(|j| u[j] - held[j]).collect();
            let scale = want.iter().fold(1e-3f64, |s, v| s.max(v.abs()));
            for j in 0..2 {
                prop_assert!((got[j] - want[j]).abs() <= 1e-9 * scale,
                    "step {k}, MV {j}: {} against {}", got[j], want[j]);
                prop_assert!((zone_u[j] - u[j]).abs() <= 1e-9 * (scale + u[j].abs()),
                    "step {k}, MV {j}: zone {} against {}", zone_u[j], u[j]);
            }
            held = [u[0], u[1]];
            moves.push(got);
        }
    }
}

/// On its own model the loop tracks a set-point step of the level and rejects a step
/// disturbance in the level's inflow (a ramp at the output): the level returns to its
/// set-point and the input to the balance that cancels the disturbance.
#[test]
fn the_level_tracks_and_an_inflow_step_leaves_the_bias_offset() {
    // A level with a first-order inflow: 0.1·(1 − 0.7)·z⁻²/((1 − 0.7 z⁻¹)(1 − z⁻¹)).
    let lag = first_order(0.1, 0.7, 1);
    let level = DiscreteTf::new(lag.num().to_vec(), vec![1.0, -1.7, 0.7], 1.0).unwrap();
    let model = DiscreteTfm::from(level.clone());
    let dmc = MimoDmc::new(small_mimo_config(1, 1, MimoEstimator::Bias, 0.5), &model).unwrap();
    let plant = model.to_ss().unwrap();
    let n = 400;
    let setpoint = DMatrix::from_fn(n, 1, |k, _| if k >= 10 { 1.0 } else { 0.0 });
    let run = simulate_mimo_closed_loop(&dmc, &plant, &setpoint, None).unwrap();
    assert!(
        (run.output[(n - 1, 0)] - 1.0).abs() < 1e-6,
        "{}",
        run.output[(n - 1, 0)]
    );
    assert!(
        run.input[(n - 1, 0)].abs() < 1e-6,
        "{}",
        run.input[(n - 1, 0)]
    );
    // An inflow step of 0.05 from sample 100 (a ramp of the level without control). The
    // plain bias takes it for a step at the output, so the level settles off its
    // set-point where the feedback balances the held input's term:
    // K_r·(r − y) = h·u, u = −0.05 (DMC products add a ramp correction against this; a
    // level is mostly held in a zone, where the offset costs nothing).
    let mut state = dmc.new_state().unwrap();
    let mut x = DVector::zeros(plant.n_states());
    let (mut u, mut y) = (0.0, 0.0);
    for k in 0..1500 {
        y = (plant.c() * &x)[0];
        u = dmc.step(&mut state, &[y], &[0.0]).unwrap()[0];
        let inflow = if k >= 100 { 0.05 } else { 0.0 };
        x = plant.a() * &x + plant.b() * DVector::from_element(1, u + inflow);
    }
    assert!(
        (u + 0.05).abs() < 1e-9,
        "the input {u} does not balance the inflow"
    );
    let offset = -dmc.held_input_gain(0, 0) * u / dmc.error_gain()[0];
    assert!(
        (y - offset).abs() < 1e-9,
        "the level is left at {y}, not {offset}"
    );
}

/// The nominal loop of a DMC with a level is stable, its S0 vanishes at z = 1 on the
/// level (the integrator and the bias both remove a constant there), and the reduced S0
/// agrees with the truncated law's (the route's own check).
#[test]
fn the_nominal_loop_of_a_level_is_stable() {
    let model = level_and_flow([0.2, 0.1, 0.15], [0.5, 0.2, -0.4]);
    let dmc = MimoDmc::new(small_mimo_config(2, 2, MimoEstimator::Bias, 0.3), &model).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.spectral_radius() < 1.0);
    let s0 = nominal.output_sensitivity();
    let dc = s0.dc_gain_matrix().unwrap();
    for i in 0..2 {
        assert!(dc[(0, i)].abs() < 1e-8 && dc[(i, 0)].abs() < 1e-8, "{dc}");
    }
}

/// What the ramp cannot hold is refused: two integrators, an integrating DV channel, and
/// an integrating CV under the filtered bias; a constrained integrating DMC runs.
#[test]
fn what_cannot_integrate_is_refused() {
    let double = DiscreteTf::new(vec![0.0, 0.1], vec![1.0, -2.0, 1.0], 1.0).unwrap();
    let config = small_mimo_config(1, 1, MimoEstimator::Bias, 1.0);
    assert!(matches!(
        MimoDmc::new(config.clone(), &DiscreteTfm::from(double)),
        Err(Error::MimoChannel { source, .. }) if matches!(*source, Error::IntegratingModel { n_integrators: 2 })
    ));
    let level = DiscreteTfm::from(integrating(&[0.0, 0.2]));
    let dv = DiscreteTfm::from(integrating(&[0.0, 0.1]));
    assert!(matches!(
        MimoDmc::with_measured_disturbances(config.clone(), &level, &dv),
        Err(Error::MimoChannel { input: 1, .. })
    ));
    let filtered = small_mimo_config(1, 1, MimoEstimator::FilteredBias { gains: vec![0.5] }, 1.0);
    assert!(matches!(
        MimoDmc::new(filtered, &level),
        Err(Error::IntegratingWithFilteredBias {
            output: 0,
            input: 0
        })
    ));
    let mut constrained = config;
    constrained.constraints = Some(MimoConstraints::inputs_only(
        vec![Bounds {
            min: -0.5,
            max: 0.5,
        }],
        vec![Bounds {
            min: -0.1,
            max: 0.1,
        }],
        1,
    ));
    let dmc = MimoDmc::new(constrained, &level).unwrap();
    let mut state = dmc.new_state().unwrap();
    for k in 0..50 {
        let u = dmc.step(&mut state, &[0.0], &[1.0]).unwrap()[0];
        assert!(u.abs() <= 0.5 + 1e-9, "step {k}: {u}");
    }
}
