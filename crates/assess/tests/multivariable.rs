//! A multivariable loop end to end in the library: the Wood–Berry column (minutes, sampled
//! every minute) under an unconstrained MIMO DMC, with one channel of the plant differing
//! from the model. y0 from the p × p S0 equals the nominal set-point response T_r·r, the
//! per-CV matched Ivar sees the mismatch, and localisation names the channel.

use nalgebra::DMatrix;
use nomsens_assess::{
    ChannelEvidence, Error, EvidenceSettings, Kernel, Localisation, NominalModel,
    NominalOutputFilter, NominalSensitivity, RecordedLoop, SEPARABILITY_LIMIT, localise_mismatch,
    mismatch_evidence_channels, variance_index,
};
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::{
    MimoDmc, MimoDmcConfig, ModelHorizon, WeightConvention, simulate_mimo_closed_loop,
};

const N: usize = 3000;

fn fopdt(k: f64, tau: f64, dead: f64) -> ContinuousTf {
    ContinuousTf::new(vec![k], vec![tau, 1.0])
        .unwrap()
        .with_dead_time(dead)
        .unwrap()
}

/// Wood–Berry with the gains of channel (i, j) scaled by `gain` there.
fn wood_berry(channel: (usize, usize), gain: f64) -> DiscreteTfm {
    let mut k = [[12.8, -18.9], [6.6, -19.4]];
    k[channel.0][channel.1] *= gain;
    ContinuousTfm::new(vec![
        vec![fopdt(k[0][0], 16.7, 1.0), fopdt(k[0][1], 21.0, 3.0)],
        vec![fopdt(k[1][0], 10.9, 7.0), fopdt(k[1][1], 14.4, 3.0)],
    ])
    .unwrap()
    .zoh(1.0)
    .unwrap()
}

fn dmc(model: &DiscreteTfm, settling_tolerance: f64) -> MimoDmc {
    let config = MimoDmcConfig {
        prediction_horizon: 30,
        control_horizon: 5,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance,
        cv_weights: vec![1.0, 1.0],
        move_suppressions: vec![2.0, 2.0],
        weight_convention: WeightConvention::Linear,
        estimator: nomsens_mpc::MimoEstimator::Bias,
        preview: false,
        constraints: None,
    };
    MimoDmc::new(config, model).unwrap()
}

/// Set-point steps on both CVs at different times (a square wave each, periods 400 and
/// 560 samples), and a small white measurement noise from a fixed generator.
fn signals(noise: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let r = DMatrix::from_fn(N, 2, |k, c| {
        let period = if c == 0 { 400 } else { 560 };
        let phase = if c == 0 { 50 } else { 250 };
        if k < phase {
            0.0
        } else if ((k - phase) / (period / 2)) % 2 == 0 {
            1.0
        } else {
            -0.5
        }
    });
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let v = DMatrix::from_fn(N, 2, |_, _| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        noise * ((state >> 11) as f64 / (1u64 << 53) as f64 - 0.5)
    });
    (r, v)
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.ncols())
        .map(|c| m.column(c).iter().copied().collect())
        .collect()
}

fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(Vec::as_slice).collect()
}

struct Run {
    /// The bound on |y0 − T_r·r| that the nominal loop's reduction states.
    reduction: f64,
    r: Vec<Vec<f64>>,
    u: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    model: NominalModel,
    s0: NominalSensitivity,
    nominal: Vec<Vec<f64>>,
}

/// Σ_k Σ_ij |h_k| over the impulse response of a stable system.
fn impulse_l1(sys: &nomsens_lti::DiscreteSs) -> f64 {
    let mut total: f64 = sys.d().iter().map(|v| v.abs()).sum();
    let mut x = sys.b().clone();
    for _ in 0..20_000 {
        total += (sys.c() * &x).iter().map(|v| v.abs()).sum::<f64>();
        x = sys.a() * &x;
    }
    total
}

/// The loop with a step model settled to `settling_tolerance` (1e-3 for the assessment
/// tests, 1e-9 where y0 is compared with T_r·r).
fn run_with(
    channel: (usize, usize),
    gain: f64,
    noise: f64,
    both_set_points: bool,
    settling_tolerance: f64,
) -> Run {
    let model_tfm = wood_berry((0, 0), 1.0);
    let controller = dmc(&model_tfm, settling_tolerance);
    let plant = wood_berry(channel, gain).to_ss().unwrap();
    let (mut r, v) = signals(noise);
    if !both_set_points {
        r.column_mut(1).fill(0.0);
    }
    let record = simulate_mimo_closed_loop(&controller, &plant, &r, Some(&v)).unwrap();
    let nominal_loop = controller.nominal_loop().unwrap();
    let model = NominalModel::from_tfm(&model_tfm).unwrap();
    let y_hat = model
        .simulate_channels(&refs(&columns(&record.input)))
        .unwrap();
    let residual = columns(&record.output)
        .iter()
        .zip(&y_hat)
        .flat_map(|(y, yh)| {
            y.iter()
                .zip(yh)
                .map(|(a, b)| (a - b).abs())
                .collect::<Vec<_>>()
        })
        .fold(0.0f64, f64::max);
    let max_r = r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let reduction = nominal_loop.output_sensitivity_error()
        * impulse_l1(nominal_loop.output_sensitivity())
        * residual
        + nominal_loop.setpoint_response_error()
            * impulse_l1(nominal_loop.setpoint_response())
            * max_r;
    let s0 = NominalSensitivity::from_ss(nominal_loop.output_sensitivity().clone()).unwrap();
    let t_r = NominalModel::from_ss(nominal_loop.setpoint_response().clone()).unwrap();
    let rc = columns(&r);
    let nominal = t_r.simulate_channels(&refs(&rc)).unwrap();
    Run {
        reduction,
        r: rc,
        u: columns(&record.input),
        y: columns(&record.output),
        model,
        s0,
        nominal,
    }
}

fn run(channel: (usize, usize), gain: f64, noise: f64, both_set_points: bool) -> Run {
    run_with(channel, gain, noise, both_set_points, 1e-3)
}

#[test]
fn nominal_output_is_the_nominal_set_point_response() {
    let run = run_with((1, 0), 1.6, 0.0, true, 1e-9);
    let filter = NominalOutputFilter::new(&run.s0, &run.model).unwrap();
    assert_eq!(filter.kernel(), Kernel::Multivariable);
    assert_eq!(filter.shape(), (2, 2));
    let y0 = filter
        .nominal_output_channels(&refs(&run.u), &refs(&run.y))
        .unwrap();
    // The three-pass route (ŷ = G0·u, then S0 on y − ŷ) gives the same y0.
    let record =
        RecordedLoop::multivariable(&refs(&run.r), &refs(&run.u), &refs(&run.y), &run.model)
            .unwrap();
    let y0_passes = record.nominal_outputs(&run.s0).unwrap();
    let scale = run.y.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
    for i in 0..2 {
        for k in 0..N {
            // 1e-9 of the scale for rounding, plus what the nominal loop states its
            // reduced S0 and T_r may move y0 by (see the mpc crate's MIMO theorem test).
            assert!(
                (y0[i][k] - run.nominal[i][k]).abs() < 1e-9 * scale + run.reduction,
                "cv {i} k {k}"
            );
            assert!((y0[i][k] - y0_passes[i][k]).abs() < 1e-12 * scale);
        }
    }
    // The mismatch in G21 shows in CV 2 (Ivar well above 1) far more than in CV 1.
    let ivar: Vec<f64> = (0..2)
        .map(|i| variance_index(&run.r[i], &run.y[i], &y0[i]).unwrap())
        .collect();
    assert!(ivar[1] > 1.2, "{ivar:?}");
}

/// The channel evidence (L_g = 40, the model's delay as lead) and its localisation, both
/// set-points counted as moving.
/// The model simulated element by element (`NominalModel::from_elements`, the route of a
/// step-response table) gives the realisation's ŷ and, through the filter, its y0: the
/// same transfer functions, in direct form rather than in state space (to 1e-12 of the
/// signals' scale).
#[test]
fn a_model_element_by_element_is_its_realisation() {
    let run = run((1, 0), 1.6, 0.01, true);
    let elements = NominalModel::from_elements(&wood_berry((0, 0), 1.0)).unwrap();
    assert!(elements.state_space().is_none());
    let (u, y) = (refs(&run.u), refs(&run.y));
    let scale = run.y.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
    let y_hat = run.model.simulate_channels(&u).unwrap();
    let by_elements = elements.simulate_channels(&u).unwrap();
    let y0 = NominalOutputFilter::new(&run.s0, &run.model)
        .unwrap()
        .nominal_output_channels(&u, &y)
        .unwrap();
    let y0_elements = NominalOutputFilter::new(&run.s0, &elements)
        .unwrap()
        .nominal_output_channels(&u, &y)
        .unwrap();
    for i in 0..2 {
        for k in 0..N {
            assert!(
                (y_hat[i][k] - by_elements[i][k]).abs() < 1e-12 * scale,
                "ŷ {i} {k}"
            );
            assert!(
                (y0[i][k] - y0_elements[i][k]).abs() < 1e-12 * scale,
                "y0 {i} {k}"
            );
        }
    }
    // Its memory and delays are the realisation's.
    assert_eq!(
        elements.memory(0.01, 2000).unwrap(),
        run.model.memory(0.01, 2000).unwrap()
    );
    assert_eq!(
        elements.largest_delay(2000).unwrap(),
        run.model.largest_delay(2000).unwrap()
    );
    // A sample that is not finite is named as the realisation names it.
    let mut bad = run.u.clone();
    bad[1][7] = f64::NAN;
    let error = elements.simulate_channels(&refs(&bad)).unwrap_err();
    assert!(
        matches!(
            error,
            Error::NonFiniteChannel {
                channel: 1,
                sample: 7,
                ..
            }
        ),
        "{error}"
    );
}

fn localise(run: &Run) -> (ChannelEvidence, Localisation) {
    let record =
        RecordedLoop::multivariable(&refs(&run.r), &refs(&run.u), &refs(&run.y), &run.model)
            .unwrap();
    let y0 = record.nominal_outputs(&run.s0).unwrap();
    let settings = EvidenceSettings {
        model_error_length: 40,
        ..EvidenceSettings::default()
    };
    let evidence =
        mismatch_evidence_channels(&record, &refs(&y0), &[N], &run.s0, &settings).unwrap();
    let localisation = localise_mismatch(evidence.model_error(), &run.model, 2).unwrap();
    (evidence, localisation)
}

#[test]
fn localisation_names_the_mismatched_channel() {
    for (channel, gain) in [((0, 0), 1.6), ((0, 1), 0.5), ((1, 0), 1.6), ((1, 1), 0.7)] {
        let run = run(channel, gain, 0.02, true);
        let (evidence, localisation) = localise(&run);
        let first = localisation.first();
        assert_eq!((first.output, first.input), channel, "{localisation:?}");
        assert!(localisation.separable(), "{localisation:?}");
        // Independent set-point steps on both CVs: 3e1–2e2 here (SEPARABILITY_LIMIT 1e4).
        assert!(localisation.input_condition() < 1e3, "{localisation:?}");
        // Both CVs' set-points move: both have a matched Ivar.
        assert!(evidence.evidence().iter().all(Option::is_some));
    }
}

#[test]
fn a_perfect_models_estimate_is_its_noise() {
    // With G = G0 the estimate is noise alone: each channel's ‖Δŝ‖ is of the size the
    // bootstrap's covariance predicts, and the score subtracts that share.
    let run = run((0, 0), 1.0, 0.02, true);
    let (_, localisation) = localise(&run);
    let channels = localisation.channels();
    for c in channels {
        let ratio = c.mismatch_norm / c.noise_norm;
        assert!(c.noise_norm.is_finite() && c.noise_norm > 0.0, "{c:?}");
        assert!((0.2..5.0).contains(&ratio), "{c:?}");
        let row_largest = channels
            .iter()
            .filter(|d| d.output == c.output)
            .fold(0.0f64, |m, d| m.max(d.model_norm));
        let floor = c.model_norm.max(0.1 * row_largest);
        let debiased = (c.mismatch_norm.powi(2) - c.noise_norm.powi(2))
            .max(0.0)
            .sqrt();
        assert!(
            (c.score - debiased / floor).abs() <= 1e-12 * (1.0 + c.score),
            "{c:?}"
        );
    }
}

#[test]
fn one_moving_set_point_cannot_separate_two_inputs() {
    let run = run((0, 1), 0.5, 0.02, false);
    let record =
        RecordedLoop::multivariable(&refs(&run.r), &refs(&run.u), &refs(&run.y), &run.model)
            .unwrap();
    let y0 = record.nominal_outputs(&run.s0).unwrap();
    let evidence = mismatch_evidence_channels(
        &record,
        &refs(&y0),
        &[N],
        &run.s0,
        &EvidenceSettings::default(),
    )
    .unwrap();
    // CV 2's set-point never moves: no matched Ivar there.
    assert!(evidence.evidence()[1].is_none());
    let localisation = localise_mismatch(evidence.model_error(), &run.model, 1).unwrap();
    // Both MVs' instruments follow the one set-point: far past the separability limit.
    assert!(
        localisation.input_condition() > SEPARABILITY_LIMIT,
        "{localisation:?}"
    );
    assert!(!localisation.separable());
}

#[test]
fn bad_channels_are_named() {
    let run = run((0, 0), 1.0, 0.0, true);
    let mut y = run.y.clone();
    y[1][17] = f64::NAN;
    let err = RecordedLoop::multivariable(&refs(&run.r), &refs(&run.u), &refs(&y), &run.model)
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFiniteChannel {
                signal: "output",
                channel: 1,
                sample: 17,
                ..
            }
        ),
        "{err:?}"
    );
    let short = vec![run.u[0].clone(), run.u[1][..N - 1].to_vec()];
    let err = RecordedLoop::multivariable(&refs(&run.r), &refs(&short), &refs(&run.y), &run.model)
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::ChannelLength {
                signal: "inputs",
                channel: 1,
                ..
            }
        ),
        "{err:?}"
    );
    let err =
        RecordedLoop::multivariable(&refs(&run.r[..1]), &refs(&run.u), &refs(&run.y), &run.model)
            .unwrap_err();
    assert!(matches!(
        err,
        Error::ChannelCount {
            what: "set_points",
            expected: 2,
            found: 1,
            ..
        }
    ));
    // The filter names the channel of a bad input sample.
    let filter = NominalOutputFilter::new(&run.s0, &run.model).unwrap();
    let mut u = run.u.clone();
    u[1][2000] = f64::INFINITY;
    let err = filter
        .nominal_output_channels(&refs(&u), &refs(&run.y))
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFiniteChannel {
                signal: "input",
                channel: 1,
                sample: 2000,
                ..
            }
        ),
        "{err:?}"
    );
    let err = filter
        .nominal_output_channels(&refs(&run.u), &refs(&y))
        .unwrap_err();
    assert!(
        matches!(
            err,
            Error::NonFiniteChannel {
                signal: "output",
                channel: 1,
                sample: 17,
                ..
            }
        ),
        "{err:?}"
    );
}
