//! The six loops of the paper's Tables 1–3 under both weight conventions, with the literal
//! Table 2 numbers: closed-loop spectral radius of each (docs/method.md §6).
#![allow(clippy::print_stderr)]

mod common;

use common::{
    FAST_MOVE_SUPPRESSION, SLOW_MOVE_SUPPRESSION, model1, model2, model3, paper_config,
    setpoint_steps,
};
use nomsens_lti::DiscreteTf;
use nomsens_mpc::{Error, ExternalSignals, MimoDmc, WeightConvention, simulate_closed_loop};

fn scenarios() -> Vec<(&'static str, f64, DiscreteTf)> {
    vec![
        ("BS", SLOW_MOVE_SUPPRESSION, model1()),
        ("BF", FAST_MOVE_SUPPRESSION, model1()),
        ("M2S", SLOW_MOVE_SUPPRESSION, model2()),
        ("M2F", FAST_MOVE_SUPPRESSION, model2()),
        ("M3S", SLOW_MOVE_SUPPRESSION, model3()),
        ("M3F", FAST_MOVE_SUPPRESSION, model3()),
    ]
}

/// Every loop's spectral radius (the truncated law's, `MimoDmc::loop_spectral_radius`),
/// printed (run with `--nocapture`) and checked: only M2F is unstable, under both
/// conventions; the others are stable. The expected values come from an independent
/// eigenvalue computation in numpy of the same loop in another realisation (`data/gen_paper_loops.py`, `paper_loops.json`). The tolerance is 1e-6: the
/// dominant poles sit in clusters, whose eigenvalues are only about √ε-accurate (1e-8); the
/// differences seen are of order 1e-9.
#[test]
fn six_loops_spectral_radius() {
    let reference: serde_json::Value =
        serde_json::from_str(include_str!("data/paper_loops.json")).unwrap();
    for convention in [WeightConvention::Linear, WeightConvention::Squared] {
        for (name, move_suppression, plant) in scenarios() {
            let dmc = MimoDmc::siso(paper_config(move_suppression, convention), &model1()).unwrap();
            assert_eq!(
                Some(dmc.model_horizon() as u64),
                reference["model_horizon"].as_u64()
            );
            let spectral_radius = dmc.loop_spectral_radius(&plant.to_ss().unwrap()).unwrap();
            let key = format!("{convention:?}_{name}").to_lowercase();
            let expected = reference[&key].as_f64().expect("scenario in the reference");
            let diff = (spectral_radius - expected).abs();
            eprintln!(
                "{convention:?} {name}: spectral radius {spectral_radius:.6} (numpy {expected:.6}, |diff| {diff:.1e})"
            );
            assert!(
                (spectral_radius - expected).abs() < 1e-6,
                "{key}: {spectral_radius} vs numpy {expected}"
            );
            let unstable = name == "M2F";
            assert_eq!(spectral_radius >= 1.0, unstable, "{key}: {spectral_radius}");
        }
    }
}

/// The unstable loop is refused with its spectral radius, not simulated into huge numbers.
#[test]
fn unstable_loop_reports_its_spectral_radius() {
    let setpoint = setpoint_steps(1000, 150);
    for convention in [WeightConvention::Linear, WeightConvention::Squared] {
        let dmc =
            MimoDmc::siso(paper_config(FAST_MOVE_SUPPRESSION, convention), &model1()).unwrap();
        let result =
            simulate_closed_loop(&dmc, &model2(), &ExternalSignals::setpoint_only(&setpoint));
        match result {
            Err(Error::UnstableLoop { spectral_radius }) => assert!(spectral_radius > 1.0),
            other => panic!("{convention:?} M2F: expected UnstableLoop, got {other:?}"),
        }
    }
}
