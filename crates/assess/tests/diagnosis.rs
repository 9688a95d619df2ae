//! The diagnosis (Section 3, Fig. 2): verdicts on the matched Ivar's interval against
//! the thresholds, oscillation from the ACF, and the sentences.

mod common;

use common::integral_loop;
use nomsens_assess::{
    DiagnosisSettings, EvidenceSettings, MismatchEffect, NotDefined, diagnose, mismatch_evidence,
};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const N: usize = 2000;

/// A control error filtered from white noise by 1/(1 − a1 z⁻¹ − a2 z⁻²), times `gain`.
fn ar2(seed: u64, a1: f64, a2: f64, gain: f64) -> Vec<f64> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut e = vec![0.0; N];
    for k in 0..N {
        let past1 = if k >= 1 { e[k - 1] } else { 0.0 };
        let past2 = if k >= 2 { e[k - 2] } else { 0.0 };
        e[k] = a1 * past1 + a2 * past2 + gain * rng.random_range(-1.0..1.0);
    }
    e
}

/// A set-point with one step half-way (Ivar needs a set-point that changes).
fn step_set_point() -> Vec<f64> {
    (0..N).map(|k| if k < N / 2 { 0.0 } else { 1.0 }).collect()
}

/// A set-point square wave, period 200 samples: ten up and ten down steps.
fn square_set_point() -> Vec<f64> {
    (0..N)
        .map(|k| if (k / 100) % 2 == 0 { 0.0 } else { 1.0 })
        .collect()
}

/// `error + set_point`: the output whose control error is `error`.
fn plus(error: &[f64], set_point: &[f64]) -> Vec<f64> {
    error.iter().zip(set_point).map(|(e, r)| e + r).collect()
}

fn settings() -> DiagnosisSettings {
    DiagnosisSettings::default()
}

/// The matched Ivar's evidence for a record of `integral_loop`.
fn evidence(
    r: &[f64],
    loop_: &(
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        Vec<f64>,
        nomsens_assess::NominalSensitivity,
    ),
) -> Option<nomsens_assess::Evidence> {
    let (u, y, model_output, y0, sensitivity) = loop_;
    Some(
        mismatch_evidence(
            &nomsens_assess::RecordedLoop::new(r, u, y, model_output).unwrap(),
            y0,
            &[r.len()],
            sensitivity,
            &EvidenceSettings::default(),
        )
        .unwrap(),
    )
}

#[test]
fn degraded_and_oscillating_loop() {
    let r = square_set_point();
    // An aggressive integral controller; the plant has 2.5 times the model's gain, so the
    // loop rings. Mild noise.
    let run = integral_loop(&r, 0.5, 2.5, 0.02, 2);
    let (_, y, _, y0, _) = &run;
    let d = diagnose(&r, y, y0, evidence(&r, &run), &settings()).unwrap();
    assert!(d.variance_index().unwrap() > 1.05);
    let e = d.evidence().expect("a set-point that moves");
    assert!(e.lower() > 1.05, "{e:?}");
    assert_eq!(d.effect(), Some(MismatchEffect::Degrades));
    let osc = d.measured_oscillation().expect("the loop rings");
    let text = d.to_string();
    assert!(
        text.contains("above 1.050: the mismatch degrades control at this tuning"),
        "{text}"
    );
    assert!(
        text.contains(&format!("changes sign at lag {}", osc.first_sign_change)),
        "{text}"
    );
    assert!(text.contains("unmeasured disturbances"), "{text}");
    assert_eq!(d.sentences().len(), 3);
}

#[test]
fn thresholds_decide_the_verdict() {
    let r = square_set_point();
    // 40 % more plant gain under a sluggish integral controller: faster tracking, so the
    // mismatch helps; noise-free, so the interval is narrow.
    let run = integral_loop(&r, 0.02, 1.4, 0.0, 3);
    let (_, y, _, y0, _) = &run;
    let e = evidence(&r, &run);
    let d = diagnose(&r, y, y0, e, &settings()).unwrap();
    let e = *d.evidence().unwrap();
    assert!(e.upper() < 0.95, "{e:?}");
    assert_eq!(d.effect(), Some(MismatchEffect::Helps));
    assert!(
        d.to_string()
            .contains("below 0.950: the mismatch happens to improve control"),
        "{d}"
    );
    // Without noise y − ŷ is the mismatch alone: the matched Ivar is eq. 14's, up to the
    // model error's truncation at 30 coefficients.
    let ivar = d.variance_index().unwrap();
    assert!(
        (e.index() - ivar).abs() <= 1e-3 * ivar,
        "{} vs {ivar}",
        e.index()
    );
    // A threshold below the whole interval makes it negligible.
    let tolerant = DiagnosisSettings {
        ivar_lower: 0.5 * e.lower(),
        ..settings()
    };
    let d = diagnose(&r, y, y0, Some(e), &tolerant).unwrap();
    assert_eq!(d.effect(), Some(MismatchEffect::Negligible));
    assert!(d.to_string().contains("no oscillation"), "{d}");
    // A threshold inside the interval makes it inconclusive.
    let straddled = DiagnosisSettings {
        ivar_lower: 0.5 * (e.lower() + e.upper()).min(1.0),
        ..settings()
    };
    let d = diagnose(&r, y, y0, Some(e), &straddled).unwrap();
    if e.lower() < straddled.ivar_lower && straddled.ivar_lower < e.upper() {
        assert_eq!(d.effect(), Some(MismatchEffect::Inconclusive));
        assert!(d.to_string().contains("straddles"), "{d}");
    }
}

#[test]
fn noise_alone_is_not_degrading() {
    let r = square_set_point();
    // A perfect model under heavy noise: eq. 14 says degrades, the matched Ivar does not.
    let run = integral_loop(&r, 0.05, 1.0, 0.3, 9);
    let (_, y, _, y0, _) = &run;
    let d = diagnose(&r, y, y0, evidence(&r, &run), &settings()).unwrap();
    assert!(d.variance_index().unwrap() > 1.05);
    let e = d.evidence().unwrap();
    assert!(e.lower() <= 1.0 && 1.0 <= e.upper(), "{e:?}");
    assert_ne!(d.effect(), Some(MismatchEffect::Degrades), "{d}");
}

#[test]
fn without_evidence_the_verdict_is_inconclusive() {
    let r = square_set_point();
    let run = integral_loop(&r, 0.05, 1.5, 0.0, 1);
    let (_, y, _, y0, _) = &run;
    let d = diagnose(&r, y, y0, None, &settings()).unwrap();
    assert!(d.evidence().is_none());
    assert_eq!(d.effect(), Some(MismatchEffect::Inconclusive));
    assert!(d.to_string().contains("too short"), "{d}");
}

#[test]
fn oscillation_in_both_loops_points_at_the_tuning() {
    let r = step_set_point();
    let nominal = plus(&ar2(4, 1.5, -0.8, 1.0), &r);
    let measured = plus(&ar2(5, 1.5, -0.8, 1.0), &r);
    let d = diagnose(&r, &measured, &nominal, None, &DiagnosisSettings::default()).unwrap();
    assert!(d.measured_oscillation().is_some() && d.nominal_oscillation().is_some());
    assert!(
        d.to_string().contains("the tuning itself is oscillatory"),
        "{d}"
    );
    assert_eq!(d.measured_acf().unwrap().max_lag(), 30);
}

/// A constant y − r (the set-point tracking the measurement) or y0 − r leaves Ivar, the
/// verdict and that error's ACF not defined, and says why; it is not an error.
#[test]
fn a_constant_control_error_is_not_defined() {
    let r = step_set_point();
    let noise = ar2(7, 0.5, 0.0, 0.1);
    let moving = plus(&noise, &r);
    let offset = |c: f64| -> Vec<f64> { r.iter().map(|v| v + c).collect() };
    let cases = [
        (
            offset(0.25),
            moving.clone(),
            NotDefined::ConstantControlError { value: 0.25 },
        ),
        (
            moving.clone(),
            offset(-0.5),
            NotDefined::ConstantNominalError { value: -0.5 },
        ),
    ];
    for (y, y0, expected) in cases {
        let d = diagnose(&r, &y, &y0, None, &settings()).expect("a diagnosis");
        assert_eq!(d.not_defined(), Some(expected));
        assert_eq!(d.effect(), None);
        assert_eq!(d.variance_index(), None);
        assert!(d.evidence().is_none());
        let constant_measured = matches!(expected, NotDefined::ConstantControlError { .. });
        assert_eq!(d.measured_acf().is_none(), constant_measured);
        assert_eq!(d.nominal_acf().is_none(), !constant_measured);
        assert!(d.sentences()[0].starts_with("Ivar is not defined"));
    }
    // A moving error keeps its verdict.
    let d = diagnose(
        &r,
        &moving,
        &plus(&ar2(8, 0.5, 0.0, 0.1), &r),
        None,
        &settings(),
    )
    .expect("a diagnosis");
    assert_eq!(d.not_defined(), None);
    assert_eq!(d.effect(), Some(MismatchEffect::Inconclusive));
}

/// The matched Ivar joined to a diagnosis formed without it gives the diagnosis formed
/// with it, field by field and sentence by sentence: on a degraded loop, without any
/// evidence, and on regulation data (where the evidence is left out).
#[test]
fn evidence_joined_later_gives_the_same_diagnosis() {
    let r = square_set_point();
    let run = integral_loop(&r, 0.5, 2.5, 0.02, 2);
    let (_, y, _, y0, _) = &run;
    let found = evidence(&r, &run);
    let flat = vec![1.0; N];
    for (r, evidence) in [(&r, found), (&r, None), (&flat, found)] {
        let together = diagnose(r, y, y0, evidence, &settings()).unwrap();
        let later = diagnose(r, y, y0, None, &settings())
            .unwrap()
            .with_evidence(evidence);
        assert_eq!(together, later);
    }
}
