//! What the reproduction claims about the paper, checked on the committed numbers.

use nomsens_scenarios::{
    Convention, SCENARIOS, Scenario, Settings, TABLE4_IVAR, Tuning, calibrate, golden_summary,
    objective, run, run_grid,
};

/// Table 2's fast tuning with Model 2 as plant is unstable under both literal conventions,
/// and is reported as such: no signals, only the spectral radius.
#[test]
fn m2f_is_unstable_under_the_literal_conventions() {
    let settings = Settings::paper();
    let m2f = Scenario::by_id("M2F").unwrap();
    for convention in [Convention::Linear, Convention::Squared] {
        let outcome = run(&m2f, &convention, &settings).unwrap();
        assert!(outcome.stable.is_none(), "{convention:?}");
        assert!(outcome.spectral_radius > 1.0 && outcome.spectral_radius < 1.1);
    }
}

/// Under the calibrated convention each of Table 4's Ivar values is reproduced to 0.03,
/// the identified T0 gives the same Ivar to 1e-3, and the proposed SQR is below Badwe's.
#[test]
fn calibrated_grid_reproduces_table4_and_table5_ordering() {
    let calibration = golden_summary().unwrap().calibration.into();
    let grid = run_grid(&Convention::Calibrated(calibration), &Settings::paper()).unwrap();
    for (id, paper) in TABLE4_IVAR {
        let stable = grid
            .get(id)
            .unwrap()
            .stable
            .as_ref()
            .expect("stable when calibrated");
        assert!(
            (stable.ivar - paper).abs() <= 0.03,
            "{id}: {} vs {paper}",
            stable.ivar
        );
        assert!((stable.ivar_identified - stable.ivar).abs() <= 1e-3, "{id}");
    }
    assert_eq!(grid.sqr.len(), 4);
    for (id, proposed, badwe) in &grid.sqr {
        assert!(
            proposed.sum < badwe.sum,
            "{id}: proposed {} vs Badwe {}",
            proposed.sum,
            badwe.sum
        );
    }
    // The base cases: plant = model, so y0 = y and Ivar = 1 (to rounding).
    for id in ["BS", "BF"] {
        let stable = grid.get(id).unwrap().stable.as_ref().unwrap();
        assert!((stable.ivar - 1.0).abs() <= 1e-12, "{id}: {}", stable.ivar);
    }
}

/// The committed calibration is a minimum of the objective: nudging λ by ±2 % on the
/// log scale does not improve it, and it is what the search finds.
#[test]
fn committed_calibration_is_the_search_result() {
    let golden = golden_summary().unwrap().calibration;
    let r = Settings::paper().setpoint.signal();
    for (tuning, lambda) in [(Tuning::Slow, golden.slow), (Tuning::Fast, golden.fast)] {
        let at = objective(tuning, lambda, &r).unwrap();
        for factor in [0.98, 1.02] {
            assert!(
                objective(tuning, lambda * factor, &r).unwrap() >= at,
                "{tuning:?} ×{factor}"
            );
        }
    }
    let found = calibrate(&r).unwrap();
    assert!((found.slow / golden.slow - 1.0).abs() < 1e-6);
    assert!((found.fast / golden.fast - 1.0).abs() < 1e-6);
    assert!(found.rms < 0.03);
}

/// Every scenario id of Table 3 resolves, and an unknown one is an error naming the ids.
#[test]
fn scenario_ids() {
    for s in &SCENARIOS {
        assert_eq!(Scenario::by_id(s.id).unwrap(), *s);
    }
    let err = Scenario::by_id("M4F").unwrap_err();
    assert!(err.to_string().contains("BS, BF, M2S, M2F, M3S and M3F"));
}
