//! The replay twin reduces to the linear twin for a linear controller: on the Wood–Berry
//! column under an unconstrained DMC (a gain error in one channel, an AR(1) disturbance and
//! white noise), the DMC run on G0 under e − ΔĜ·u − ĉ (`ModelErrorEstimate::effect`) gives
//! the nominal variance of the linear twin, y − S0·(ΔĜ·u + ĉ), and `twin_evidence` the
//! evidence of `mismatch_evidence_channels`; and a zone of zero width (`zone_evidence` on
//! y − r) is the set-point twin's evidence.
//!
//! Tolerance: the two routes differ by S0's reduced realisation (the DMC's nominal loop
//! states its distance from the law, below 1e-9 here) and rounding over a few thousand
//! samples: 1e-7 relative on the variances and the interval's ends.

mod common;

use common::wood_berry_dmc;
use nalgebra::DMatrix;
use nomsens_assess::{
    EvidenceSettings, NominalModel, NominalSensitivity, RecordedLoop, mismatch_evidence_channels,
};
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::simulate_mimo_closed_loop;

const N: usize = 4000;

fn fopdt(k: f64, tau: f64, dead: f64) -> ContinuousTf {
    ContinuousTf::new(vec![k], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
}

fn wood_berry(gain: f64) -> DiscreteTfm {
    ContinuousTfm::new(vec![
        vec![fopdt(12.8, 16.7, 1.0), fopdt(-18.9 * gain, 21.0, 3.0)],
        vec![fopdt(6.6, 10.9, 7.0), fopdt(-19.4, 14.4, 3.0)],
    ])
    .unwrap()
    .zoh(1.0)
    .unwrap()
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.ncols())
        .map(|c| m.column(c).iter().copied().collect())
        .collect()
}

fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(Vec::as_slice).collect()
}

fn variance(x: &[f64]) -> f64 {
    let mean = x.iter().sum::<f64>() / x.len() as f64;
    x.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / x.len() as f64
}

#[test]
fn the_replay_twin_of_a_linear_controller_is_the_linear_twin() {
    let model = wood_berry(1.0);
    let dmc = wood_berry_dmc(&model, 1e-9);
    let r = DMatrix::from_fn(N, 2, |k, c| {
        let period = if c == 0 { 400 } else { 560 };
        [0.0, 1.0, -0.5, 0.3][(k / period) % 4]
    });
    let white = nomsens_mpc::gaussian_noise(2 * N, 0.02, 5).unwrap();
    let pole = (-1.0f64 / 30.0).exp();
    let mut v = DMatrix::zeros(N, 2);
    for c in 0..2 {
        let mut slow = 0.0;
        for k in 0..N {
            slow = pole * slow + 0.01 * white[c * N + k] / 0.02;
            v[(k, c)] = 0.05 * slow + white[c * N + k];
        }
    }
    let plant = wood_berry(0.6).to_ss().unwrap();
    let run = simulate_mimo_closed_loop(&dmc, &plant, &r, Some(&v)).unwrap();
    let (rc, uc, yc) = (columns(&r), columns(&run.input), columns(&run.output));
    let nominal_model = NominalModel::from_tfm(&model).unwrap();
    let nominal = dmc.nominal_loop().unwrap();
    assert!(nominal.output_sensitivity_error() < 1e-9);
    let s0 = NominalSensitivity::from_ss(nominal.output_sensitivity().clone()).unwrap();
    let record =
        RecordedLoop::multivariable(&refs(&rc), &refs(&uc), &refs(&yc), &nominal_model).unwrap();
    let y0 = record.nominal_outputs(&s0).unwrap();
    let settings = EvidenceSettings {
        kept_replicates: 60,
        ..EvidenceSettings::for_model(&nominal_model, N).unwrap()
    };
    let evidence = mismatch_evidence_channels(&record, &refs(&y0), &[N], &s0, &settings).unwrap();

    // The disturbance the data show, the estimated model error removed.
    let effect = evidence.model_error().effect(&refs(&uc), &[N]).unwrap();
    let y_hat = record.model_outputs();
    let shown = DMatrix::from_fn(N, 2, |k, i| yc[i][k] - y_hat[i][k] - effect[i][k]);
    let twin = simulate_mimo_closed_loop(&dmc, &model.to_ss().unwrap(), &r, Some(&shown)).unwrap();
    for i in 0..2 {
        let twin_error: Vec<f64> = (0..N).map(|k| twin.output[(k, i)] - r[(k, i)]).collect();
        // y − S0·(ΔĜ·u + ĉ) from the same effect, through S0 itself.
        let s0_effect = s0.filter_channels(&refs(&effect)).unwrap();
        let linear_twin: Vec<f64> = (0..N)
            .map(|k| yc[i][k] - s0_effect[i][k] - r[(k, i)])
            .collect();
        let (v_twin, v_linear) = (variance(&twin_error), variance(&linear_twin));
        assert!(
            (v_twin - v_linear).abs() <= 1e-7 * v_linear,
            "CV {i}: twin {v_twin}, linear {v_linear}"
        );
        let e = evidence.evidence()[i].unwrap();
        let t = evidence.twin_evidence(i, v_twin).unwrap().unwrap();
        for (a, b, what) in [
            (t.raw_index(), e.raw_index(), "raw index"),
            (t.index(), e.index(), "index"),
            (t.lower(), e.lower(), "lower"),
            (t.upper(), e.upper(), "upper"),
        ] {
            assert!(
                (a - b).abs() <= 1e-6 * b.abs(),
                "CV {i} {what}: {a} against {b}"
            );
        }
    }
    // A zone of zero width is the set-point: with the linear twin's variances under the
    // kept replicates (y − S0·(ΔĜ_b·u + ĉ_b)), the zone index and its interval are the
    // set-point twin's.
    let linear_variance = |effect: &[Vec<f64>], i: usize| -> f64 {
        let s0_effect = s0.filter_channels(&refs(effect)).unwrap();
        let error: Vec<f64> = (0..N)
            .map(|k| yc[i][k] - s0_effect[i][k] - r[(k, i)])
            .collect();
        variance(&error)
    };
    let replicates: Vec<Vec<Vec<f64>>> = (0..evidence.model_error().kept_replicates())
        .map(|b| {
            evidence
                .model_error()
                .replicate_effect(b, &refs(&uc), &[N])
                .unwrap()
        })
        .collect();
    for i in 0..2 {
        let at = linear_variance(&effect, i);
        let resampled: Vec<f64> = replicates.iter().map(|e| linear_variance(e, i)).collect();
        let loop_error: Vec<f64> = (0..N).map(|k| yc[i][k] - r[(k, i)]).collect();
        let set_point = evidence
            .twin_evidence_resampled(i, at, Some(&resampled))
            .unwrap()
            .unwrap();
        let zone = evidence
            .zone_evidence(i, variance(&loop_error), at, &resampled)
            .unwrap()
            .unwrap();
        for (a, b, what) in [
            (zone.raw_index(), set_point.raw_index(), "raw index"),
            (zone.lower(), set_point.lower(), "lower"),
            (zone.upper(), set_point.upper(), "upper"),
        ] {
            assert!(
                (a - b).abs() <= 1e-6 * b.abs(),
                "CV {i} {what}: zone {a} against set-point {b}"
            );
        }
    }
    assert!(
        evidence
            .zone_evidence(0, 0.0, 1.0, &[1.0; 60])
            .unwrap()
            .is_none()
    );
    assert!(
        evidence
            .zone_evidence(0, 1.0, 1.0, &[1.0; 3])
            .unwrap()
            .is_none()
    );

    // The channel with the gain error degrades; its interval excludes one.
    assert!(evidence.evidence()[0].unwrap().lower() > 1.05);
    // One input per model input, as long as the segments.
    assert!(
        evidence
            .model_error()
            .effect(&refs(&uc[..1]), &[N])
            .is_err()
    );
    assert!(evidence.model_error().effect(&refs(&uc), &[N - 1]).is_err());
    assert!(evidence.twin_evidence(0, f64::NAN).unwrap().is_none());
    assert!(evidence.twin_evidence(7, 1.0).unwrap().is_none());
}
