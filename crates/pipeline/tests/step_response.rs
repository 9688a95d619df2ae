//! A DMC-sized step-response table: 3 CVs × 4 MVs, N = 90 coefficients at 1 min, channels
//! with time constants up to 30 min (so cut at N while still 5 % short of their gain, as
//! tables whose N was chosen for the faster channels are): the loop is built (the DMC on
//! the table, S0 from its nominal loop, of low order), ŷ is the table's FIR to rounding,
//! and the cut channels are warned about. A table of a model's own step response is that
//! model up to its cut (a proptest).

use nomsens_lti::{ContinuousTf, ContinuousTfm};
use nomsens_pipeline::{
    ControllerSpec, DmcEstimator, DmcSpec, LoopSpec, ModelSpec, NominalSpec, System,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

#[test]
fn a_three_by_four_table_of_ninety_coefficients() {
    let (p, m, n) = (3, 4, 90);
    let mut rows = Vec::new();
    for i in 0..p {
        let mut row = Vec::new();
        for j in 0..m {
            let k = [1.0, -0.6, 0.8, 0.3][j] * [1.0, 0.7, -1.2][i];
            let tau = 5.0 + 25.0 * ((i * m + j) % 5) as f64 / 4.0;
            let dead = ((i + 2 * j) % 4) as f64;
            row.push(
                ContinuousTf::new(vec![k], vec![tau, 1.0])
                    .unwrap()
                    .with_dead_time(dead)
                    .unwrap(),
            );
        }
        rows.push(row);
    }
    let model = ContinuousTfm::new(rows).unwrap().zoh(1.0).unwrap();
    let steps: Vec<Vec<Vec<f64>>> = (0..p)
        .map(|i| {
            (0..m)
                .map(|j| model.element(i, j).step(n + 1)[1..].to_vec())
                .collect()
        })
        .collect();
    let spec = LoopSpec {
        model: ModelSpec::StepResponse {
            steps: steps.clone(),
            integrating: vec![false; steps.len()],
        },
        n_disturbances: 0,
        u_offset: None,
        y_offset: None,
        d_offset: None,
        limits: None,
        nominal: NominalSpec::Controller(ControllerSpec::Dmc(DmcSpec {
            prediction_horizon: 30,
            control_horizon: 5,
            model_horizon: nomsens_mpc::ModelHorizon::Settled,
            settling_tolerance: 1e-3,
            cv_weights: vec![1.0; p],
            move_suppressions: vec![1.0; m],
            weight_convention: nomsens_mpc::WeightConvention::Linear,
            estimator: DmcEstimator::Bias,
            preview: false,
            du_max: None,
        })),
    };
    let system = System::new(&spec, 1.0).unwrap();
    let order = system
        .nominal()
        .sensitivity()
        .state_space()
        .map_or(0, |s| s.n_states());
    assert!((1..60).contains(&order), "S0 of order {order}");
    // ŷ against the FIR written out: Σ_j Σ_k (s_ij(k) − s_ij(k − 1))·u_j(t − k).
    let len = 2000;
    let u: Vec<Vec<f64>> = (0..m)
        .map(|j| {
            (0..len)
                .map(|t| ((t / (200 + 50 * j)) % 2) as f64 - 0.3)
                .collect()
        })
        .collect();
    let views: Vec<&[f64]> = u.iter().map(Vec::as_slice).collect();
    let y_hat = system.model().nominal().simulate_channels(&views).unwrap();
    for i in 0..p {
        let mut worst = 0.0f64;
        for t in 0..len {
            let mut want = 0.0;
            for j in 0..m {
                for k in 1..=n.min(t) {
                    let before = if k > 1 { steps[i][j][k - 2] } else { 0.0 };
                    want += (steps[i][j][k - 1] - before) * u[j][t - k];
                }
            }
            worst = worst.max((y_hat[i][t] - want).abs());
        }
        assert!(worst <= 1e-12, "CV {i}: ŷ off by {worst}");
    }
    let warnings = system.model().warnings(None).join(" ");
    assert!(warnings.contains("still moves by"), "{warnings}");
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 48,
        rng_seed: RngSeed::Fixed(0x7374_6570),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// A table of a first-order-plus-dead-time model's own step response over N samples is
    /// that model up to its cut: ŷ from the table and ŷ from the transfer function differ
    /// by at most what the response has left to do after N, |K − s(N)|·max|u| (the
    /// response is monotone), plus rounding; and the DMC built on the table steps as the
    /// table does.
    #[test]
    fn a_table_is_its_model_up_to_its_cut(
        gain in prop_oneof![-5.0..-0.1f64, 0.1..5.0f64],
        tau in 0.5..40.0f64,
        dead in 0..6usize,
        n in 10..150usize,
    ) {
        let g = ContinuousTf::new(vec![gain], vec![tau, 1.0])
            .unwrap()
            .with_dead_time(dead as f64)
            .unwrap()
            .zoh(1.0)
            .unwrap();
        let s = g.step(n + 1);
        let table = ModelSpec::StepResponse {
            steps: vec![vec![s[1..].to_vec()]],
            integrating: vec![false],
        };
        let from_table = nomsens_pipeline::Model::new(&table, 1.0).unwrap();
        let u: Vec<f64> = (0..400).map(|t| ((t / 37) % 3) as f64 - 1.0).collect();
        let y_table = from_table.nominal().simulate(&u).unwrap();
        let y_tf = g.filter(&u);
        let bound = (gain - s[n]).abs() * 1.0 + 1e-12 * gain.abs();
        for (t, (a, b)) in y_table.iter().zip(&y_tf).enumerate() {
            prop_assert!((a - b).abs() <= bound, "sample {t}: {a} against {b}, bound {bound}");
        }
        let tfm = from_table.transfer().unwrap();
        let step = tfm.element(0, 0).step(n + 1);
        for k in 0..=n {
            prop_assert!((step[k] - s[k]).abs() <= 1e-13 * gain.abs() * (k as f64 + 1.0), "s({k})");
        }
    }
}

/// A level's table (`integrating`): its channel ramps beyond the table at its last slope,
/// so ŷ of a step follows the level 0.2·e^(−2s)/(s·(4 s + 1)) for three times the table's
/// length (to 1e-9 of its size: the lag has decayed by the table's end), and the model
/// knows the CV integrates; the same table read as settling stops at N.
#[test]
fn a_levels_table_ramps_beyond_its_end() {
    let level = ContinuousTf::new(vec![0.2], vec![4.0, 1.0, 0.0])
        .unwrap()
        .with_dead_time(2.0)
        .unwrap()
        .zoh(1.0)
        .unwrap();
    let n = 120;
    let s = level.step(n + 1);
    let read = |integrating: bool| {
        nomsens_pipeline::Model::new(
            &ModelSpec::StepResponse {
                steps: vec![vec![s[1..].to_vec()]],
                integrating: vec![integrating],
            },
            1.0,
        )
        .unwrap()
    };
    let model = read(true);
    assert_eq!(model.integrating_outputs(), vec![true]);
    let u = vec![1.0; 3 * n];
    let y = model.nominal().simulate(&u).unwrap();
    let exact = level.step(3 * n);
    let scale = exact[3 * n - 1].abs();
    for k in 0..3 * n {
        assert!(
            (y[k] - exact[k]).abs() <= 1e-9 * scale,
            "sample {k}: {} against {}",
            y[k],
            exact[k]
        );
    }
    let settled = read(false);
    assert_eq!(settled.integrating_outputs(), vec![false]);
    let y = settled.nominal().simulate(&u).unwrap();
    assert!((y[3 * n - 1] - s[n]).abs() <= 1e-9 * scale);
}
