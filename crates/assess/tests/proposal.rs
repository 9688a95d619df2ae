//! The proposal end to end in the library: Wood and Berry's column (minutes, sampled every
//! minute) under an unconstrained MIMO DMC, one channel of the plant changed in gain, dead
//! time or time constant. `propose_channels` names that channel first with terms near the
//! truth; for a perfect model it proposes nothing. Bad calls are refused with typed
//! errors.

mod common;

use common::wood_berry_dmc;
use nalgebra::DMatrix;
use nomsens_assess::{
    ChannelEvidence, Error, EvidenceSettings, NominalModel, NominalSensitivity, ProcessTerms,
    RecordedLoop, mismatch_evidence_channels, propose_channels,
};
use nomsens_lti::{ContinuousTf, ContinuousTfm, DiscreteTfm};
use nomsens_mpc::simulate_mimo_closed_loop;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

const N: usize = 10_080;

/// (gain, time constant, dead time) of Wood and Berry's column, minutes.
const COLUMN: [[(f64, f64, f64); 2]; 2] = [
    [(12.8, 16.7, 1.0), (-18.9, 21.0, 3.0)],
    [(6.6, 10.9, 7.0), (-19.4, 14.4, 3.0)],
];

/// The column with channel `channel`'s terms changed by `terms` (gain and time constant
/// multiplied, dead time added in samples of one minute).
fn column(channel: (usize, usize), terms: ProcessTerms) -> DiscreteTfm {
    let rows = (0..2)
        .map(|i| {
            (0..2)
                .map(|j| {
                    let (mut k, mut tau, mut dead) = COLUMN[i][j];
                    if (i, j) == channel {
                        k *= terms.gain_ratio;
                        tau *= terms.time_constant_ratio;
                        dead += terms.dead_time;
                    }
                    ContinuousTf::new(vec![k], vec![tau, 1.0])
                        .unwrap()
                        .with_dead_time(dead)
                        .unwrap()
                })
                .collect()
        })
        .collect();
    ContinuousTfm::new(rows).unwrap().zoh(1.0).unwrap()
}

fn columns(m: &DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.ncols())
        .map(|c| m.column(c).iter().copied().collect())
        .collect()
}

fn refs(v: &[Vec<f64>]) -> Vec<&[f64]> {
    v.iter().map(Vec::as_slice).collect()
}

/// The loop on the plant with `terms` in `channel`: a week of set-point steps on both CVs
/// every 4–8 hours, an AR(1) output disturbance (60-minute correlation time) and white
/// measurement noise, from `seed`; the evidence with 200 replicates kept, and the model.
fn assess(
    channel: (usize, usize),
    terms: ProcessTerms,
    seed: u64,
) -> (ChannelEvidence, NominalModel) {
    assess_keeping(channel, terms, seed, 200)
}

/// [`assess`] keeping `kept` replicates.
fn assess_keeping(
    channel: (usize, usize),
    terms: ProcessTerms,
    seed: u64,
    kept: usize,
) -> (ChannelEvidence, NominalModel) {
    let model_tfm = column((0, 0), ProcessTerms::UNCHANGED);
    let controller = wood_berry_dmc(&model_tfm, 1e-3);
    let plant = column(channel, terms).to_ss().unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = DMatrix::zeros(N, 2);
    for c in 0..2 {
        let mut t = 60 + 90 * c;
        let mut level: f64 = 0.0;
        while t < N {
            level = if level.abs() > 0.5 {
                0.0
            } else {
                [1.0, -1.0][(t / 7) % 2]
            };
            for k in t..N {
                r[(k, c)] = level;
            }
            t += 240 + (t * 37 + 11 * c) % 240;
        }
    }
    let white = Normal::new(0.0, 1.0).unwrap();
    let pole = (-1.0f64 / 60.0).exp();
    let mut v = DMatrix::zeros(N, 2);
    for c in 0..2 {
        let mut ar = 0.0;
        for k in 0..N {
            ar = pole * ar + (1.0 - pole * pole).sqrt() * 0.05 * white.sample(&mut rng);
            v[(k, c)] = ar + 0.02 * white.sample(&mut rng);
        }
    }
    let run = simulate_mimo_closed_loop(&controller, &plant, &r, Some(&v)).unwrap();
    let model = NominalModel::from_tfm(&model_tfm).unwrap();
    let s0 = NominalSensitivity::from_ss(
        controller
            .nominal_loop()
            .unwrap()
            .output_sensitivity()
            .clone(),
    )
    .unwrap();
    let (rc, uc, yc) = (columns(&r), columns(&run.input), columns(&run.output));
    let record = RecordedLoop::multivariable(&refs(&rc), &refs(&uc), &refs(&yc), &model).unwrap();
    let y0 = record.nominal_outputs(&s0).unwrap();
    let settings = EvidenceSettings {
        seed,
        kept_replicates: kept,
        ..EvidenceSettings::for_model(&model, N).unwrap()
    };
    let evidence = mismatch_evidence_channels(&record, &refs(&y0), &[N], &s0, &settings).unwrap();
    (evidence, model)
}

/// Each case: the changed channel resolved with the strongest evidence and its terms
/// recovered within ±15 % (gain), ±1 sample (dead time) and ±30 % (time constant); a
/// channel left unchanged proposes the model's terms, its intervals containing them.
#[test]
fn a_changed_channel_is_named_with_its_terms() {
    let cases = [
        (
            (0, 0),
            ProcessTerms {
                gain_ratio: 1.5,
                ..ProcessTerms::UNCHANGED
            },
        ),
        (
            (1, 1),
            ProcessTerms {
                gain_ratio: 0.6,
                ..ProcessTerms::UNCHANGED
            },
        ),
        (
            (1, 1),
            ProcessTerms {
                dead_time: 2.0,
                ..ProcessTerms::UNCHANGED
            },
        ),
        (
            (1, 0),
            ProcessTerms {
                time_constant_ratio: 2.0,
                ..ProcessTerms::UNCHANGED
            },
        ),
    ];
    for (k, (channel, truth)) in cases.into_iter().enumerate() {
        let (evidence, model) = assess(channel, truth, 11 + k as u64);
        let proposal = propose_channels(evidence.model_error(), &model, 0.95).unwrap();
        assert_eq!(proposal.channels().len(), 4);
        assert_eq!(proposal.replicates(), 200);
        // The strongest evidence is the changed channel's (another channel may be
        // resolved by chance, at most 5 % of the time over all of them: the calibration
        // study counts that).
        let resolved = proposal.resolved();
        assert_eq!(
            resolved.first().map(|c| (c.output, c.input)),
            Some(channel),
            "case {k}: {:#?}",
            proposal.channels()
        );
        let got = resolved[0].proposed;
        assert!(
            (got.gain_ratio / truth.gain_ratio - 1.0).abs() <= 0.15
                && (got.dead_time - truth.dead_time).abs() <= 1.0
                && (got.time_constant_ratio / truth.time_constant_ratio - 1.0).abs() <= 0.30,
            "case {k}: {got:?} against {truth:?}"
        );
        for c in proposal.channels().iter().filter(|c| !c.resolved()) {
            assert_eq!(c.proposed, ProcessTerms::UNCHANGED);
            assert!(c.gain_ratio_interval.0 <= 1.0 && 1.0 <= c.gain_ratio_interval.1);
            assert!(c.dead_time_interval.0 <= 0.0 && 0.0 <= c.dead_time_interval.1);
            assert!(c.time_constant_interval.0 <= 1.0 && 1.0 <= c.time_constant_interval.1);
        }
    }
}

/// A perfect model has no channel proposed for change, and every fitted term lies near
/// the model's (within 10 % and one sample).
#[test]
fn a_perfect_model_has_nothing_to_change() {
    let (evidence, model) = assess((0, 0), ProcessTerms::UNCHANGED, 5);
    let proposal = propose_channels(evidence.model_error(), &model, 0.95).unwrap();
    assert!(proposal.resolved().is_empty(), "{:#?}", proposal.channels());
    for c in proposal.channels() {
        assert!((c.fitted.gain_ratio - 1.0).abs() < 0.1, "{c:?}");
        assert!(c.fitted.dead_time.abs() < 1.0, "{c:?}");
        assert!((c.fitted.time_constant_ratio - 1.0).abs() < 0.1, "{c:?}");
    }
}

/// Without kept replicates, with a model of another shape or a confidence outside (0, 1),
/// the proposal is refused with a typed error.
#[test]
fn bad_calls_are_refused() {
    let (evidence, model) = assess((0, 0), ProcessTerms::UNCHANGED, 7);
    let error = propose_channels(evidence.model_error(), &model, 1.0).unwrap_err();
    assert!(
        matches!(
            error,
            Error::InvalidSetting {
                setting: "confidence",
                ..
            }
        ),
        "{error}"
    );
    let siso =
        NominalModel::from_tf(column((0, 0), ProcessTerms::UNCHANGED).element(0, 0)).unwrap();
    let error = propose_channels(evidence.model_error(), &siso, 0.95).unwrap_err();
    assert!(matches!(error, Error::ChannelCount { .. }), "{error}");
    let (evidence, model) = assess_keeping((0, 0), ProcessTerms::UNCHANGED, 7, 0);
    let error = propose_channels(evidence.model_error(), &model, 0.95).unwrap_err();
    assert!(
        matches!(
            error,
            Error::InvalidSetting {
                setting: "kept_replicates",
                ..
            }
        ),
        "{error}"
    );
}
