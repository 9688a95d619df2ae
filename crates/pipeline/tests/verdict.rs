//! The verdict's rules on a 2 × 2 loop (Wood–Berry under its DMC, a perfect model,
//! measurement noise): a CV that cannot be judged keeps the loop from opening green and
//! is named; regulation data are `not_defined`, with the prediction error's level as what
//! the record measures; an interval that straddles a threshold comes with what the record
//! would need.

mod common;

use common::*;
use nalgebra::DMatrix;
use nomsens_pipeline::{Effect, Estimator, Report, Unjudged, loop_effect};

const LAMBDA: [f64; 2] = [40.0, 60.0];

/// The loop's effect over every combination of two CVs' effects, against the rule as the
/// issue states it: any CV that degrades makes the loop degrade; otherwise any CV not
/// judged makes it inconclusive (not defined when none is judged); green only when every
/// CV was judged.
#[test]
fn the_loop_effect_over_every_pair_of_cv_effects() {
    use Effect::*;
    let all = [Negligible, Degrades, Helps, Inconclusive, NotDefined];
    for a in all {
        for b in all {
            let expected = match (a, b) {
                (Degrades, _) | (_, Degrades) => Degrades,
                (NotDefined, NotDefined) => NotDefined,
                (x, y) if !x.is_judged() || !y.is_judged() => Inconclusive,
                (Helps, _) | (_, Helps) => Helps,
                _ => Negligible,
            };
            assert_eq!(loop_effect(&[a, b]), expected, "{a:?}, {b:?}");
        }
    }
    for one in all {
        assert_eq!(
            loop_effect(&[one]),
            one,
            "a 1 × 1 loop's verdict is its CV's"
        );
    }
}

/// Only XD's set-point moves: a record whose XB cannot be judged.
fn one_set_point_moving() -> Report {
    let mut r = set_points(1500, 100);
    r.column_mut(1).fill(0.0);
    let record = simulate(WOOD_BERRY, LAMBDA, &r, 0.01, 3);
    assess(&wood_berry(LAMBDA, None), record.record(vec![1500]))
}

#[test]
fn a_cv_that_cannot_be_judged_keeps_the_loop_from_green() {
    let report = one_set_point_moving();
    let xb = &report.cvs[1];
    assert_eq!(xb.effect, Effect::NotDefined);
    assert_eq!(xb.unjudged, Some(Unjudged::RegulationData));
    let effects: Vec<Effect> = report.cvs.iter().map(|c| c.effect).collect();
    assert_eq!(report.verdict.effect, loop_effect(&effects));
    assert!(!matches!(
        report.verdict.effect,
        Effect::Negligible | Effect::Helps
    ));
    assert!(
        report
            .verdict
            .unjudged
            .iter()
            .any(|u| u.cv == "XB" && u.reason == Unjudged::RegulationData)
    );
    let text = report.verdict.sentences.join(" ");
    assert!(text.contains("XB (its set-point never moves)"), "{text}");
}

#[test]
fn regulation_data_are_not_defined_and_report_the_prediction_error() {
    let r = DMatrix::zeros(1500, 2);
    let record = simulate(WOOD_BERRY, LAMBDA, &r, 0.05, 5);
    let report = assess(&wood_berry(LAMBDA, None), record.record(vec![1500]));
    assert_eq!(report.verdict.effect, Effect::NotDefined);
    // ŷ = G0·(u − u_offset) + y_offset computed here, independently of the pipeline (the
    // model's own filter), at the operating point the report states.
    let q = &report.data_quality;
    let u = DMatrix::from_fn(1500, 2, |k, j| record.u[j][k] - q.u_offset[j]);
    let yhat = discrete(WOOD_BERRY)
        .filter(&u)
        .unwrap()
        .map_with_location(|_, i, v| v + q.y_offset[i]);
    for (i, cv) in report.cvs.iter().enumerate() {
        assert_eq!(cv.effect, Effect::NotDefined);
        assert_eq!(cv.ivar, None);
        let text = cv.sentences.join(" ");
        assert!(
            text.contains("not identifiable from closed-loop data"),
            "{text}"
        );
        assert!(!text.contains("the model is wrong"), "{text}");
        // The output bias's innovations e(k) − e(k − 1), e = y − ŷ: their rms.
        let e: Vec<f64> = (0..1500).map(|k| record.y[i][k] - yhat[(k, i)]).collect();
        let innovations: Vec<f64> = e.windows(2).map(|w| w[1] - w[0]).collect();
        let rms =
            (innovations.iter().map(|v| v * v).sum::<f64>() / innovations.len() as f64).sqrt();
        assert_eq!(cv.innovations.estimator, Estimator::OutputBias);
        assert!(
            (cv.innovations.rms - rms).abs() < 1e-9 * rms,
            "{} vs {rms}",
            cv.innovations.rms
        );
        // Worded as a check of the estimator's disturbance model.
        assert!(text.contains("output-bias estimator"), "{text}");
    }
}

#[test]
fn a_straddling_interval_comes_with_what_the_record_would_need() {
    // One set-point moving for two MVs: XD's interval is wide.
    let report = one_set_point_moving();
    let straddling: Vec<_> = report
        .cvs
        .iter()
        .filter(|cv| cv.unjudged == Some(Unjudged::IntervalStraddles))
        .collect();
    assert!(
        !straddling.is_empty(),
        "the precondition: {:?}",
        report.verdict.sentences
    );
    for cv in straddling {
        let m = cv.matched_ivar.expect("an interval");
        if !m.upper.is_finite() {
            // Unbounded: no record of finite length is advised, and the sentence says why.
            assert!(cv.advice.is_none());
            assert!(
                cv.sentences.join(" ").contains("unbounded above"),
                "{:?}",
                cv.sentences
            );
            continue;
        }
        let advice = cv.advice.expect("advice for a straddling interval");
        let (lower, upper) = (report.ivar_lower, report.ivar_upper);
        // The width that decides: the interval inside one side of the nearest threshold.
        let distance = if m.index > upper {
            m.index - upper
        } else if m.index < lower {
            lower - m.index
        } else {
            (m.index - lower).min(upper - m.index)
        };
        let width = m.upper - m.lower;
        assert!((advice.width - width).abs() <= 1e-12 * width);
        assert!((advice.target_width - 2.0 * distance).abs() <= 1e-12);
        assert_eq!(advice.moves, cv.set_point_moves);
        let needed = cv.set_point_moves as f64 * (width / (2.0 * distance)).powi(2);
        assert!((advice.moves_needed - needed).abs() <= 1e-9 * needed);
        // 1500 samples of 1 min.
        assert!((advice.days - 1500.0 / 1440.0).abs() < 1e-12);
        assert!(
            (advice.days_needed - advice.days * needed / advice.moves as f64).abs()
                <= 1e-9 * needed
        );
        let text = cv.sentences.join(" ");
        assert!(
            text.contains("To decide, the interval must be narrower than")
                || text.contains("no practical record decides it"),
            "{text}"
        );
        assert!(!text.contains("record more set-point moves"), "{text}");
    }
}
