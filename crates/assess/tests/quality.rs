//! Record quality: how a record starts (at rest, settled away from the operating point,
//! moving), set-point moves, and saturation of the input.

use nomsens_assess::{Error, RecordQuality, StartState, record_quality};

const N: usize = 400;

/// The quality of a 1 × 1 record.
fn quality(
    r: &[f64],
    u: &[f64],
    y: &[f64],
    window: usize,
    (u0, y0): (f64, f64),
) -> Result<RecordQuality, Error> {
    record_quality(&[r], &[u], &[y], window, (&[u0], &[y0]))
}

/// An integral controller on a first-order plant, around the operating point `level`
/// (u, y): the loop moves only when the set-point does.
fn loop_from(start: usize, level: (f64, f64)) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let r: Vec<f64> = (0..N).map(|k| if k >= start { 1.0 } else { 0.0 }).collect();
    let (mut y, mut u) = (vec![0.0; N], vec![0.0; N]);
    let (mut x, mut integral) = (0.0, 0.0);
    for k in 0..N {
        // y(k) is measured before u(k) acts: strictly proper.
        y[k] = x + level.1;
        integral += 0.05 * (r[k] - x);
        u[k] = integral + level.0;
        x = 0.9 * x + 0.1 * (u[k] - level.0) * 2.0;
    }
    let r = r.iter().map(|v| v + level.1).collect();
    (r, u, y)
}

/// The integral loop under a set-point square wave (period 100), at rest at zero before.
fn square_loop() -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let r: Vec<f64> = (0..N)
        .map(|k| if (k / 50) % 2 == 1 { 1.0 } else { 0.0 })
        .collect();
    let (mut y, mut u) = (vec![0.0; N], vec![0.0; N]);
    let (mut x, mut integral) = (0.0, 0.0);
    for k in 0..N {
        y[k] = x;
        integral += 0.05 * (r[k] - x);
        u[k] = integral;
        x = 0.9 * x + 0.2 * u[k];
    }
    (r, u, y)
}

#[test]
fn deviation_variables_start_at_rest() {
    let (r, u, y) = loop_from(50, (0.0, 0.0));
    let q = quality(&r, &u, &y, 30, (0.0, 0.0)).unwrap();
    assert_eq!(q.start, StartState::AtRest);
    assert_eq!(q.set_point_moves, [1]);
    // A step at the very first sample moves u at once, but y still starts at rest.
    let (r, u, y) = loop_from(0, (0.0, 0.0));
    let q = quality(&r, &u, &y, 30, (0.0, 0.0)).unwrap();
    assert_eq!(q.start, StartState::AtRest);
}

#[test]
fn engineering_units_start_settled_at_their_operating_point() {
    let (r, u, y) = loop_from(50, (30.0, 60.0));
    let q = quality(&r, &u, &y, 30, (0.0, 0.0)).unwrap();
    match q.start {
        StartState::Settled {
            inputs,
            outputs,
            samples,
        } => {
            assert_eq!(samples, 30);
            assert!((inputs[0] - 30.0).abs() < 1e-12 && (outputs[0] - 60.0).abs() < 1e-12);
        }
        other => panic!("{other:?}"),
    }
    // The same record with its operating point given is at rest.
    let q = quality(&r, &u, &y, 30, (30.0, 60.0)).unwrap();
    assert_eq!(q.start, StartState::AtRest);
}

#[test]
fn a_record_cut_in_a_transient_is_moving() {
    let (r, u, y) = loop_from(0, (30.0, 60.0));
    // Cut five samples after a step: y is still rising.
    let q = quality(&r[5..], &u[5..], &y[5..], 30, (0.0, 0.0)).unwrap();
    assert_eq!(q.start, StartState::Moving);
}

#[test]
fn saturation_counts_runs_at_the_extremes_after_the_start() {
    let (r, mut u, y) = square_loop();
    let limit = 0.5 * u.iter().cloned().fold(f64::MIN, f64::max);
    let clipped = u.iter().filter(|&&v| v > limit).count();
    for v in &mut u {
        *v = v.min(limit);
    }
    let q = quality(&r, &u, &y, 30, (0.0, 0.0)).unwrap();
    // Every clipped sample is in a run of at least three at the clipped maximum.
    assert!(clipped > 20);
    assert!(
        (q.saturation_fraction[0] - clipped as f64 / N as f64).abs() < 1e-12,
        "{q:?}"
    );
    // One steady plateau at the record's largest input is not a limit.
    let (r, u, y) = loop_from(50, (0.0, 0.0));
    assert_eq!(
        quality(&r, &u, &y, 30, (0.0, 0.0))
            .unwrap()
            .saturation_fraction,
        [0.0]
    );
}

#[test]
fn bad_input_is_an_error() {
    let (r, u, y) = loop_from(50, (0.0, 0.0));
    assert!(matches!(
        quality(&r, &u[1..], &y, 30, (0.0, 0.0)),
        Err(Error::ChannelLength { .. })
    ));
    let mut nan = y.clone();
    nan[3] = f64::NAN;
    assert!(matches!(
        quality(&r, &u, &nan, 30, (0.0, 0.0)),
        Err(Error::NonFinite { .. })
    ));
}

/// Two independent integral loops at their own operating points, the second one's
/// set-point stepping at `start`.
fn two_loops(start: usize, levels: [(f64, f64); 2]) -> [(Vec<f64>, Vec<f64>, Vec<f64>); 2] {
    let (r0, u0, y0) = loop_from(N, levels[0]);
    let second = loop_from(start, levels[1]);
    [(r0, u0, y0), second]
}

/// A 2 × 2 record is judged as one: settled only when every channel is, its means per
/// channel; at rest only at every channel's operating point; moving when one channel is.
#[test]
fn a_multivariable_record_is_judged_over_every_channel() {
    let [(r1, u1, y1), (r2, u2, y2)] = two_loops(50, [(30.0, 60.0), (-5.0, 2.0)]);
    let (r, u, y) = ([&r1[..], &r2], [&u1[..], &u2], [&y1[..], &y2]);
    let q = record_quality(&r, &u, &y, 30, (&[0.0, 0.0], &[0.0, 0.0])).unwrap();
    assert_eq!(q.set_point_moves, [0, 1]);
    match q.start {
        StartState::Settled {
            inputs,
            outputs,
            samples,
        } => {
            assert_eq!(samples, 30);
            // The loops sit exactly at their levels before the step: 1e-12 of rounding.
            for (found, expected) in inputs.iter().zip([30.0, -5.0]) {
                assert!((found - expected).abs() < 1e-12, "{inputs:?}");
            }
            for (found, expected) in outputs.iter().zip([60.0, 2.0]) {
                assert!((found - expected).abs() < 1e-12, "{outputs:?}");
            }
        }
        other => panic!("{other:?}"),
    }
    // At rest only when both channels' operating points are given.
    let given = record_quality(&r, &u, &y, 30, (&[30.0, -5.0], &[60.0, 2.0])).unwrap();
    assert_eq!(given.start, StartState::AtRest);
    let half = record_quality(&r, &u, &y, 30, (&[30.0, 0.0], &[60.0, 0.0])).unwrap();
    assert!(matches!(half.start, StartState::Settled { .. }), "{half:?}");
    // The second loop cut five samples after its step: the record is moving, though the
    // first loop is steady.
    let cut = |v: &[f64]| v[55..].to_vec();
    let (r1c, r2c, u1c, u2c, y1c, y2c) =
        (cut(&r1), cut(&r2), cut(&u1), cut(&u2), cut(&y1), cut(&y2));
    let moving = record_quality(
        &[&r1c, &r2c],
        &[&u1c, &u2c],
        &[&y1c, &y2c],
        30,
        (&[30.0, -5.0], &[60.0, 2.0]),
    )
    .unwrap();
    assert_eq!(moving.start, StartState::Moving);
}
