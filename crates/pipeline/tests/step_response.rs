//! A DMC-sized step-response table: 3 CVs × 4 MVs, N = 90 coefficients at 1 min, channels
//! with time constants up to 30 min (so cut at N while still 5 % short of their gain, as
//! tables whose N was chosen for the faster channels are): the loop is built (the DMC on
//! the table, S0 from its nominal loop, of low order), ŷ is the table's FIR to rounding,
//! and the cut channels are warned about.

use nomsens_lti::{ContinuousTf, ContinuousTfm};
use nomsens_pipeline::{
    ControllerSpec, DmcEstimator, DmcSpec, LoopSpec, ModelSpec, NominalSpec, System,
};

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
        },
        u_offset: None,
        y_offset: None,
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
