//! The controller replay withholds the verdict of data the configured controller did not
//! make: a DMC detuned by ten times its move suppression, assessed with the original
//! tuning, gets a warning naming the controller and no confident verdict; the
//! controller's own data replay exactly.

mod common;

use common::*;
use nomsens_lti::ContinuousTf;
use nomsens_mpc::{DmcConfig, Estimator, ExternalSignals, MimoDmc, ModelHorizon, WeightConvention};
use nomsens_pipeline::{
    ControllerSpec, DmcEstimator, DmcSpec, Domain, Effect, LoopSpec, ModelSpec, Names, NominalSpec,
    Record, System, TransferElement, Unjudged,
};

const TS: f64 = 15.0;
const LAMBDA: f64 = 15_778.8;

/// The paper's model 3.04/(63.1 s + 1) and its fast tuning with move suppression
/// `lambda`, as the pipeline takes it.
fn spec(lambda: f64) -> LoopSpec {
    LoopSpec {
        model: ModelSpec::Transfer {
            elements: vec![vec![TransferElement {
                num: vec![3.04],
                den: vec![63.1, 1.0],
                dead_time: 0.0,
            }]],
            domain: Domain::Continuous,
        },
        n_disturbances: 0,
        u_offset: None,
        y_offset: None,
        d_offset: None,
        limits: None,
        nominal: NominalSpec::Controller(ControllerSpec::Dmc(DmcSpec {
            prediction_horizon: 32,
            control_horizon: 8,
            model_horizon: ModelHorizon::Settled,
            settling_tolerance: 1e-6,
            cv_weights: vec![550.0],
            move_suppressions: vec![lambda],
            weight_convention: WeightConvention::Linear,
            estimator: DmcEstimator::Bias,
            preview: false,
            du_max: None,
        })),
    }
}

/// The record of `nomsens-mpc`'s DMC with move suppression `lambda` on a plant of 30 %
/// more gain, set-point steps.
fn record(lambda: f64) -> Record {
    let model = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap();
    let plant = ContinuousTf::new(vec![1.3 * 3.04], vec![63.1, 1.0])
        .unwrap()
        .zoh(TS)
        .unwrap();
    let config = DmcConfig {
        prediction_horizon: 32,
        control_horizon: 8,
        model_horizon: ModelHorizon::Settled,
        settling_tolerance: 1e-6,
        cv_weight: 550.0,
        move_suppression: lambda,
        weight_convention: WeightConvention::Linear,
        estimator: Estimator::Bias,
        preview: false,
        constraints: None,
    };
    let dmc = MimoDmc::siso(config, &model).unwrap();
    let n = 2000;
    let r: Vec<f64> = (0..n)
        .map(|k| [0.0, 1.0, -0.5, 0.5][(k / 150) % 4])
        .collect();
    let run = nomsens_mpc::simulate_closed_loop(&dmc, &plant, &ExternalSignals::setpoint_only(&r))
        .unwrap();
    Record::new(
        Names::numbered(1, 1),
        (0..n).map(|k| k as f64 * TS).collect(),
        vec![run.setpoint],
        vec![run.input],
        vec![run.output],
        vec![n],
    )
    .unwrap()
}

fn assess_with(spec: &LoopSpec, record: Record) -> nomsens_pipeline::Report {
    let system = System::new(spec, TS).unwrap();
    let n = record.n_samples();
    nomsens_pipeline::assess(record, &system, &settings(), provenance(n)).unwrap()
}

#[test]
fn the_controllers_own_data_replay_exactly() {
    let report = assess_with(&spec(LAMBDA), record(LAMBDA));
    let replay = report.controller_replay.as_ref().expect("a replay");
    assert_eq!(replay.controller, "dmc");
    let fit = replay.fit_percent[0].expect("a fit");
    // The replay of the controller's own record is bit-exact: a fit of 100 % to rounding.
    assert!(fit > 100.0 - 1e-9, "fit {fit}");
    assert!(!warned(&report, &["controller replay"]));
    assert!(
        report.cvs[0].effect.is_judged(),
        "{:?}",
        report.cvs[0].sentences
    );
}

#[test]
fn a_detuned_dmc_gets_a_warning_naming_the_controller_and_no_verdict() {
    let report = assess_with(&spec(LAMBDA), record(10.0 * LAMBDA));
    let fit = report
        .controller_replay
        .as_ref()
        .and_then(|r| r.fit_percent[0])
        .expect("a fit");
    assert!(fit < 50.0, "fit {fit}");
    assert!(warned(
        &report,
        &[
            "controller replay",
            "configured dmc controller",
            "[nominal.dmc]"
        ]
    ));
    let cv = &report.cvs[0];
    assert_eq!(cv.effect, Effect::Inconclusive);
    assert_eq!(cv.unjudged, Some(Unjudged::ControllerMismatch));
    assert_eq!(report.verdict.effect, Effect::Inconclusive);
    assert!(
        cv.sentences[0].contains("does not reproduce the recorded moves"),
        "{}",
        cv.sentences[0]
    );
}
