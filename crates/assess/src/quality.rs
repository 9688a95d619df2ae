//! What a record looks like before any index is trusted: set-point moves, saturation, and
//! whether it starts at rest.
//!
//! ŷ = G0·u is simulated from zero state, and y0 = y − S0·(y − ŷ) starts from zero state
//! too, so both assume the loop sat at rest at zero (in deviation variables) before the
//! first sample. A record in engineering units (an input near 30 %, an output near 60)
//! breaks that assumption at once: ŷ then rises from zero towards the operating point and
//! the start-up transient dominates every index. [`record_quality`] tells the three cases
//! apart, so that a caller can subtract a settled start's operating point or refuse to
//! give a verdict. A multivariable record is judged as one: it is at rest when every CV
//! (and, unless a set-point moves at once, every MV) is at its operating point, settled
//! when every channel is steady; a SISO record is the 1 × 1 case.

use crate::channels::{check_channels, check_finite_channels};
use crate::error::{Error, Result};

/// The share of a signal's range within which a level counts as zero, or two levels as
/// equal (5 %): a record in engineering units sits many times its range away from zero,
/// one in deviation variables within noise of it.
pub const LEVEL_TOLERANCE: f64 = 0.05;

/// The first samples averaged to find where the record starts.
pub const START_SAMPLES: usize = 5;

/// How the record starts.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum StartState {
    /// Every y starts at its operating point (within [`LEVEL_TOLERANCE`] of its range),
    /// and every u too unless a set-point moves at the first samples: deviation variables,
    /// as the zero initial state assumes.
    AtRest,
    /// The loop is steady over the first `samples` samples (every set-point constant, the
    /// halves' means of every u and y within [`LEVEL_TOLERANCE`] of their ranges) but away
    /// from the given operating point (zero by default): these means are its operating
    /// point.
    Settled {
        /// The mean of each u over the window.
        inputs: Vec<f64>,
        /// The mean of each y over the window.
        outputs: Vec<f64>,
        /// The window's length.
        samples: usize,
    },
    /// Neither: the record starts in a transient away from its operating point.
    Moving,
}

/// The quality figures of a record.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordQuality {
    /// Per CV, the samples at which its set-point changes.
    pub set_point_moves: Vec<usize>,
    /// Per MV, the share of samples (0–1) at which it sits at its recorded minimum or
    /// maximum for at least three samples in a row, in runs that hit that extreme at
    /// least twice, the record's first run excluded (a start at rest sits at one extreme
    /// without being saturated, and a single steady plateau is not a limit).
    pub saturation_fraction: Vec<f64>,
    /// How the record starts.
    pub start: StartState,
}

/// The quality of a record of p set-points, m inputs and p outputs, the start judged over
/// its first `window` samples or those before the first set-point move if fewer (at least
/// [`START_SAMPLES`], at most the record) after subtracting the operating point
/// (`u_offsets` from u, `y_offsets` from y and r; zeros when the record is in deviation
/// variables already).
///
/// Fails when the channel counts or lengths differ, or a sample is not finite.
pub fn record_quality(
    set_points: &[&[f64]],
    inputs: &[&[f64]],
    outputs: &[&[f64]],
    window: usize,
    (u_offsets, y_offsets): (&[f64], &[f64]),
) -> Result<RecordQuality> {
    let (p, m) = (outputs.len(), inputs.len());
    let n = outputs.first().map_or(0, |y| y.len());
    check_channels("set_point", set_points, p, "one per output", n)?;
    check_channels("input", inputs, m, "the inputs", n)?;
    check_channels("output", outputs, p, "the outputs", n)?;
    for (what, offsets, count) in [("u offsets", u_offsets, m), ("y offsets", y_offsets, p)] {
        if offsets.len() != count {
            return Err(Error::ChannelCount {
                what,
                expected: count,
                found: offsets.len(),
                reason: "one operating point per channel",
            });
        }
    }
    check_finite_channels("set_point", set_points)?;
    check_finite_channels("input", inputs)?;
    check_finite_channels("output", outputs)?;
    if n == 0 {
        return Ok(RecordQuality {
            set_point_moves: vec![0; p],
            saturation_fraction: vec![0.0; m],
            start: StartState::AtRest,
        });
    }
    let range = |values: &[&[f64]]| {
        values
            .iter()
            .flat_map(|v| v.iter())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
                (lo.min(v), hi.max(v))
            })
    };
    // A constant signal has no range: its own size (or one) stands in for it.
    let spread = |(lo, hi): (f64, f64)| {
        let width = hi - lo;
        if width > 0.0 {
            width
        } else {
            lo.abs().max(1.0)
        }
    };
    let r_tolerances: Vec<f64> = set_points
        .iter()
        .map(|r| {
            let (lo, hi) = range(&[r]);
            1e-12 * lo.abs().max(hi.abs())
        })
        .collect();
    let set_point_moves: Vec<usize> = set_points
        .iter()
        .zip(&r_tolerances)
        .map(|(r, &tol)| r.windows(2).filter(|w| (w[1] - w[0]).abs() > tol).count())
        .collect();
    let u_ranges: Vec<f64> = inputs.iter().map(|u| spread(range(&[u]))).collect();
    let y_ranges: Vec<f64> = (0..p)
        .map(|i| spread(range(&[outputs[i], set_points[i]])))
        .collect();

    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let head = START_SAMPLES.min(n);
    // At rest: every y starts at its operating point, and so does every u unless a
    // set-point starts away from it or moves at once (a step at the first sample moves u
    // at once, while y, behind the plant's lag, still starts at rest).
    let set_point_moves_at_start = (0..p).any(|i| {
        let r = set_points[i];
        (r[0] - y_offsets[i]).abs() > LEVEL_TOLERANCE * y_ranges[i]
            || r[..head]
                .iter()
                .any(|&v| (v - r[0]).abs() > r_tolerances[i])
    });
    // y over the first samples, or y(0) alone when a set-point moves at once (y then
    // leaves the operating point behind the plant's lag).
    let y_start = |i: usize| {
        if set_point_moves_at_start {
            outputs[i][0]
        } else {
            mean(&outputs[i][..head])
        }
    };
    let near_zero = (0..p)
        .all(|i| (y_start(i) - y_offsets[i]).abs() <= LEVEL_TOLERANCE * y_ranges[i])
        && (set_point_moves_at_start
            || (0..m).all(|j| {
                (mean(&inputs[j][..head]) - u_offsets[j]).abs() <= LEVEL_TOLERANCE * u_ranges[j]
            }));
    // The start is judged before the first set-point move: what follows a move is the
    // loop's response, not its initial state.
    let first_move = (0..p)
        .map(|i| {
            let r = set_points[i];
            r.iter()
                .position(|&v| (v - r[0]).abs() > r_tolerances[i])
                .unwrap_or(n)
        })
        .min()
        .unwrap_or(n);
    let window = window.min(first_move).clamp(START_SAMPLES.min(n), n);
    let start = if near_zero {
        StartState::AtRest
    } else {
        let half = window / 2;
        let steady = |v: &[f64], width: f64| {
            half == 0
                || (mean(&v[..half]) - mean(&v[half..window])).abs() <= LEVEL_TOLERANCE * width
        };
        let set_points_constant = (0..p).all(|i| {
            set_points[i][..window]
                .iter()
                .all(|&v| (v - set_points[i][0]).abs() <= r_tolerances[i])
        });
        if set_points_constant
            && (0..m).all(|j| steady(inputs[j], u_ranges[j]))
            && (0..p).all(|i| steady(outputs[i], y_ranges[i]))
        {
            StartState::Settled {
                inputs: inputs.iter().map(|u| mean(&u[..window])).collect(),
                outputs: outputs.iter().map(|y| mean(&y[..window])).collect(),
                samples: window,
            }
        } else {
            StartState::Moving
        }
    };
    Ok(RecordQuality {
        set_point_moves,
        saturation_fraction: inputs.iter().map(|u| saturated_share(u)).collect(),
        start,
    })
}

/// The share of samples in runs of at least three samples exactly at one of u's
/// extremes, the first run excluded, counted only when that extreme is hit by two runs or
/// more: a limit that clips the law is hit again and again, a steady state that happens
/// to be the record's largest input is one run. A record whose input never moves is not
/// saturated: it has no extremes to hit.
fn saturated_share(input: &[f64]) -> f64 {
    let n = input.len();
    let (u_lo, u_hi) = input
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &v| {
            (lo.min(v), hi.max(v))
        });
    if u_hi <= u_lo {
        return 0.0;
    }
    let u_tolerance = 1e-9 * u_lo.abs().max(u_hi.abs()).max(f64::MIN_POSITIVE);
    let mut saturated = 0usize;
    for extreme in [u_lo, u_hi] {
        let at = |v: f64| (v - extreme).abs() <= u_tolerance;
        let (mut runs, mut samples) = (0usize, 0usize);
        let mut k = 0;
        while k < n {
            if at(input[k]) {
                let run_start = k;
                while k < n && at(input[k]) {
                    k += 1;
                }
                let run = k - run_start;
                if run >= 3 && run_start > 0 {
                    runs += 1;
                    samples += run;
                }
            } else {
                k += 1;
            }
        }
        if runs >= 2 {
            saturated += samples;
        }
    }
    saturated as f64 / n as f64
}
