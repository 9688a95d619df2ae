//! Controller replay: does the configured controller explain the recorded inputs?
//!
//! The controller is run on each segment of the record in deviation variables, from rest
//! (its memory fed with the recorded inputs, so that û(k) is what it would have done at
//! sample k given everything that happened before), and its moves Δû(k) = û(k) − u(k−1)
//! are compared with the recorded moves Δu(k) = u(k) − u(k−1) per MV, pooled over the
//! segments, by the NRMSE fit of MATLAB's `compare`,
//! 100·(1 − ‖Δu − Δû‖₂/‖Δu − mean(Δu)‖₂). Since û(k) starts from the recorded u(k−1),
//! u − û = Δu − Δû; the spread it is measured against is that of the moves, which are
//! what a control law decides (against the spread of u, a slow signal next to its moves,
//! any reasonable law would score high). Data made by another controller or tuning give a
//! low fit, and then S0, y0 and the verdict describe a loop that did not run.

use std::borrow::Cow;

use crate::controller::Controller;
use crate::report::ControllerReplay;

/// Below this fit (percent) of any MV the report warns that the data may come from
/// another controller or tuning.
pub const MIN_REPLAY_FIT_PERCENT: f64 = 90.0;

/// Below this fit (percent) of any MV the configured controller is taken not to be the
/// one that made the data, and no verdict is given.
pub const REPLAY_VERDICT_FIT: f64 = 50.0;

/// One segment in deviation variables: (r − y_offset, y − y_offset, u − u_offset,
/// d − d_offset), one slice per channel (borrowed where the offset is zero; no DV
/// channel without DVs).
pub(crate) type Segment<'a> = [Vec<Cow<'a, [f64]>>; 4];

/// A zone-controlled loop's zones over one segment in deviation variables: each CV's low
/// and high limits (a set-point CV's both its r − y_offset).
pub(crate) type SegmentZones<'a> = [Vec<Cow<'a, [f64]>>; 2];

/// The replay's finding: the report, a warning, and whether it withholds the verdict.
#[derive(Debug)]
pub(crate) struct Replayed {
    pub(crate) report: Option<ControllerReplay>,
    pub(crate) warning: Option<String>,
    pub(crate) withholds: bool,
}

/// Replays `controller` on the `segments` (`samples` in all; one at a time, so that at
/// most one segment's deviation copies exist), each with its zones when the loop is
/// zone-controlled and its MVs' operating point (where a constrained DMC's bounds are
/// moved), `mvs` naming the MVs.
pub(crate) fn replay<'a, 'o>(
    controller: &Controller,
    mvs: &[String],
    samples: usize,
    segments: impl Iterator<Item = (Segment<'a>, Option<SegmentZones<'a>>, &'o [f64])>,
) -> Replayed {
    let name = controller.name();
    let m = mvs.len();
    let mut recorded_moves = vec![Vec::with_capacity(samples); m];
    let mut replayed_moves = vec![Vec::with_capacity(samples); m];
    for ([r, y, u, d], zones, u_offset) in segments {
        let signals = (&*view(&r), &*view(&y), &*view(&u), &*view(&d));
        let zone_views = zones.as_ref().map(|[low, high]| (view(low), view(high)));
        let zones = zone_views
            .as_ref()
            .map(|(low, high)| (low.as_slice(), high.as_slice()));
        let replayed = match controller.replay_at(u_offset, zones, signals) {
            Err(error) => return failed(name, m, samples, &error),
            Ok(replayed) => replayed,
        };
        // u(−1) = 0: the replay's controller starts at rest.
        for j in 0..m {
            let mut previous = 0.0;
            for (&recorded, &computed) in u[j].iter().zip(&replayed[j]) {
                replayed_moves[j].push(computed - previous);
                recorded_moves[j].push(recorded - previous);
                previous = recorded;
            }
        }
    }
    let fits: Vec<Option<f64>> = (0..m)
        .map(|j| {
            nomsens_ident::nrmse_fit_percent(&recorded_moves[j], &replayed_moves[j])
                .ok()
                .filter(|fit| fit.is_finite())
        })
        .collect();
    let reason = fits.iter().any(Option::is_none).then(|| {
        "the recorded moves of an MV are all equal (or their spread overflows), so no fit is defined for it".to_string()
    });
    let worst = fits
        .iter()
        .zip(mvs)
        .filter_map(|(fit, mv)| fit.map(|f| (f, mv)))
        .min_by(|a, b| a.0.total_cmp(&b.0));
    let warning = worst.filter(|(fit, _)| *fit < MIN_REPLAY_FIT_PERCENT).map(|(fit, mv)| {
        format!(
            "controller replay: the configured {name} controller reproduces the recorded moves of {mv} with a fit of only {fit:.1} % (below {MIN_REPLAY_FIT_PERCENT} %): the data may come from another controller or tuning (other weights, another weight_convention, other horizons, another estimator or preview); S0, y0 and the verdict are not to be trusted until [nominal.{name}] matches the controller that made the data"
        )
    });
    Replayed {
        report: Some(ControllerReplay {
            controller: name.to_string(),
            fit_percent: fits,
            samples,
            reason,
        }),
        warning,
        withholds: worst.is_some_and(|(fit, _)| fit < REPLAY_VERDICT_FIT),
    }
}

/// Channel views.
fn view<'s>(channels: &'s [Cow<'_, [f64]>]) -> Vec<&'s [f64]> {
    channels.iter().map(|c| c.as_ref()).collect()
}

/// A replay that could not run: reported as not defined, with a warning, and the verdict
/// withheld, since a configured controller that cannot follow the record cannot be the
/// one that made it.
fn failed(name: &str, m: usize, samples: usize, error: &nomsens_mpc::Error) -> Replayed {
    Replayed {
        report: Some(ControllerReplay {
            controller: name.to_string(),
            fit_percent: vec![None; m],
            samples,
            reason: Some(format!("the replay failed: {error}")),
        }),
        warning: Some(format!(
            "controller replay: the configured {name} controller could not be run on the record ({error}); the data may come from another controller or tuning, and the verdict is not to be trusted until [nominal.{name}] matches the controller that made the data"
        )),
        withholds: true,
    }
}
