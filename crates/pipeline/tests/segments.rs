//! The record's segments on a 2 × 2 loop (Wood–Berry under its DMC): engineering units
//! without offsets take the operating point from a settled start, or withhold the verdict
//! from a moving one; a segment that starts in a transient is withheld with a warning and
//! the others assessed; segments too short for the ACFs are dropped and counted.

mod common;

use common::*;
use nomsens_pipeline::{Effect, OperatingPointSource, Start, Unjudged};

const N: usize = 1500;
const U0: [f64; 2] = [2.0, 3.5];
const Y0: [f64; 2] = [96.0, 0.5];
const LAMBDA: [f64; 2] = [40.0, 60.0];

/// A perfect model, measurement noise of 0.01 (seeded), at rest for 100 samples.
fn record() -> Simulated {
    simulate(WOOD_BERRY, LAMBDA, &set_points(N, 100), 0.01, 7)
}

#[test]
fn without_offsets_a_settled_start_gives_the_operating_point() {
    let deviation = assess(&wood_berry(LAMBDA, None), record().record(vec![N]));
    let shifted = assess(
        &wood_berry(LAMBDA, None),
        record().shifted(U0, Y0).record(vec![N]),
    );
    let q = &shifted.data_quality;
    assert_eq!(q.operating_point, OperatingPointSource::Estimated);
    assert!(q.starts_at_rest);
    // The means of the settled start: the operating point to the noise's mean over the
    // window (σ = 0.01 over ≥ 10 samples: within 0.02).
    for (found, given) in q.u_offset.iter().zip(U0).chain(q.y_offset.iter().zip(Y0)) {
        assert!(
            (found - given).abs() < 0.02,
            "{:?} {:?}",
            q.u_offset,
            q.y_offset
        );
    }
    assert!(warned(
        &shifted,
        &["starts settled", "state it as [model] u_offset"]
    ));
    // The same loop as in deviation variables: Ivar per CV within what a 0.02 offset
    // error moves it (1e-3 relative).
    for (a, b) in deviation.cvs.iter().zip(&shifted.cvs) {
        let (a, b) = (a.ivar.unwrap(), b.ivar.unwrap());
        assert!((a - b).abs() < 1e-3 * a, "{a} vs {b}");
    }
    assert_eq!(deviation.verdict.effect, shifted.verdict.effect);
}

#[test]
fn without_offsets_a_moving_start_gets_no_verdict() {
    // Cut two samples after the first set-point step: the loop is moving (XD a tenth of
    // the way to its set-point).
    let moving = record().shifted(U0, Y0).cut(102..N);
    let report = assess(&wood_berry(LAMBDA, None), moving.record(vec![N - 102]));
    assert!(!report.data_quality.starts_at_rest);
    assert!(warned(
        &report,
        &["does not start at rest", "the verdict is withheld"]
    ));
    assert_eq!(report.verdict.effect, Effect::Inconclusive);
    for cv in &report.cvs {
        assert_eq!(cv.effect, Effect::Inconclusive, "{}", cv.name);
        assert_eq!(cv.unjudged, Some(Unjudged::StartsInTransient));
    }
}

#[test]
fn a_segment_that_starts_in_a_transient_is_withheld() {
    // Segment 1: the whole record from rest; segment 2: a restart mid-transient (after a
    // manual period, the loop picks up two samples after a step).
    let first = record();
    let restart = record().cut(102..700);
    let both = first.then(&restart);
    let report = assess(&wood_berry(LAMBDA, None), both.record(vec![N, 598]));
    let q = &report.data_quality;
    assert_eq!(q.segments, 1);
    assert_eq!(q.segments_withheld, 1);
    assert_eq!(q.segment_starts[1].start, Start::Moving);
    assert!(q.segment_starts[1].withheld);
    assert_eq!(q.samples_used, N);
    assert!(warned(
        &report,
        &[
            "Segment 2 of 2",
            "does not start at rest",
            "withheld from the assessment"
        ]
    ));
    // The verdict is the first segment's alone, exactly.
    let alone = assess(&wood_berry(LAMBDA, None), first.record(vec![N]));
    for (a, b) in report.cvs.iter().zip(&alone.cvs) {
        assert_eq!(a.ivar, b.ivar, "{}", a.name);
        assert_eq!(a.matched_ivar, b.matched_ivar, "{}", a.name);
        assert_eq!(a.effect, b.effect, "{}", a.name);
    }
}

#[test]
fn short_segments_are_dropped_and_counted() {
    // Three pieces of the record, the middle one 50 samples (the ACF's 30 lags need 120).
    let full = record();
    let pieces = full
        .cut(0..800)
        .then(&full.cut(800..850))
        .then(&full.cut(850..N));
    let report = assess(
        &wood_berry(LAMBDA, None),
        pieces.record(vec![800, 50, N - 850]),
    );
    let q = &report.data_quality;
    assert_eq!(
        (q.segments, q.segments_dropped, q.samples_dropped),
        (2, 1, 50)
    );
    assert_eq!(q.samples_used, N - 50);
    assert!(warned(
        &report,
        &[
            "1 of 3 selected segments were shorter than 120 samples",
            "dropped"
        ]
    ));
    let kept = full.cut(0..800).then(&full.cut(850..N));
    let expected = assess(&wood_berry(LAMBDA, None), kept.record(vec![800, N - 850]));
    for (a, b) in report.cvs.iter().zip(&expected.cvs) {
        assert_eq!(a.ivar, b.ivar, "{}", a.name);
    }
}
