//! The quick form of the verdict's calibration study (`cargo xtask calibrate --quick`):
//! two disturbance classes (white, and an AR(1) of ten settling times), the SISO and the
//! 2 × 2 DMC. Its bounds are looser than the full study's targets (`cargo xtask calibrate
//! --check`), as its counts are small: about 24 perfect-model CVs and 30 mismatched ones.

use nomsens_scenarios::calibration_study::{
    CalibrationSettings, DisturbanceClass, Mismatch, StudyLoop, calibration_cases,
    calibration_rows, class_rows, run_calibration, summarise,
};

#[test]
fn quick_study_meets_loose_targets() {
    let settings = CalibrationSettings::quick();
    let outcomes = run_calibration(&settings).unwrap();
    assert_eq!(outcomes.len(), calibration_cases(&settings).len());
    assert!(
        outcomes.iter().all(|o| o.failure.is_none()),
        "every case gives evidence"
    );
    let all = summarise("quick".into(), "all".into(), outcomes.iter());
    let (coverage, false_rate, power, localisation) = (
        all.coverage.unwrap(),
        all.false_verdict_rate.unwrap(),
        all.power.unwrap(),
        all.localisation.unwrap(),
    );
    assert!(coverage >= 0.85, "coverage {coverage}");
    assert!(false_rate <= 0.1, "false verdicts {false_rate}");
    assert!(power >= 0.75, "power {power}");
    assert!(localisation >= 0.75, "localisation {localisation}");
    assert_eq!(all.wrong_direction_rate, Some(0.0));
    // The proposal: the mismatched channel's terms recovered, nothing proposed on a
    // perfect model.
    let (recovered, false_proposals) = (
        all.repair_recovery.unwrap(),
        all.false_proposal_rate.unwrap(),
    );
    assert!(recovered >= 0.75, "recovered {recovered}");
    assert!(false_proposals <= 0.1, "false proposals {false_proposals}");
    // A row per class and loop, and one per class.
    assert_eq!(calibration_rows(&settings, &outcomes).len(), 4);
    assert_eq!(class_rows(&settings, &outcomes).len(), 2);
}

#[test]
fn cases_do_not_depend_on_which_others_run() {
    let full = CalibrationSettings::full();
    let part = CalibrationSettings {
        classes: vec![DisturbanceClass::Drift],
        loops: vec![StudyLoop::WoodBerryLq],
        ..full.clone()
    };
    let every = calibration_cases(&full);
    let some = calibration_cases(&part);
    assert_eq!(some.len(), full.perfect_runs + 5 * full.mismatch_runs);
    for case in &some {
        assert!(every.contains(case), "{case:?} is a case of the full study");
    }
    // Seeds differ from case to case.
    let mut seeds: Vec<u64> = every.iter().map(|c| c.seed).collect();
    seeds.sort_unstable();
    seeds.dedup();
    assert_eq!(seeds.len(), every.len());
}

#[test]
fn a_case_gives_the_same_outcome_alone_and_in_parallel() {
    let settings = CalibrationSettings {
        perfect_runs: 2,
        mismatch_runs: 0,
        classes: vec![DisturbanceClass::Steps],
        loops: vec![StudyLoop::SisoPi],
        ..CalibrationSettings::full()
    };
    let parallel = run_calibration(&settings).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap()
        .install(|| run_calibration(&settings).unwrap());
    assert_eq!(parallel, one);
}

/// The measured-disturbance class (`dv`) on the SISO and the 2 × 2 DMC with feedforward:
/// loose targets as for the quick form, at least one case with the DV's channel
/// mismatched, and no case on a loop without a DMC.
#[test]
fn the_measured_disturbance_class_meets_loose_targets() {
    let settings = CalibrationSettings {
        classes: vec![DisturbanceClass::Measured],
        ..CalibrationSettings::quick()
    };
    let cases = calibration_cases(&settings);
    assert!(
        cases
            .iter()
            .any(|c| c.channel.1 == c.study_loop.shape().1 && c.mismatch != Mismatch::None),
        "a DV channel is mismatched"
    );
    let outcomes = run_calibration(&settings).unwrap();
    assert!(outcomes.iter().all(|o| o.failure.is_none()));
    let all = summarise("dv".into(), "all".into(), outcomes.iter());
    assert!(all.coverage.unwrap() >= 0.85, "coverage {:?}", all.coverage);
    assert!(all.false_verdict_rate.unwrap() <= 0.1);
    assert_eq!(all.wrong_direction_rate, Some(0.0));
    let lq_only = CalibrationSettings {
        loops: vec![StudyLoop::WoodBerryLq, StudyLoop::SisoPi],
        ..settings
    };
    assert!(calibration_cases(&lq_only).is_empty());
    assert!(calibration_rows(&lq_only, &[]).is_empty());
}

/// The constrained class (`constrained`): the 2 × 2 DMC holding an upper limit on each MV
/// that its own MVs exceed a fifth of a pilot week, the matched Ivar against the replay
/// twin. Loose targets on its few CVs; no case on a loop without a DMC.
#[test]
fn the_constrained_class_meets_loose_targets() {
    let settings = CalibrationSettings {
        classes: vec![DisturbanceClass::Constrained],
        loops: vec![StudyLoop::WoodBerryDmc],
        perfect_runs: 2,
        mismatch_runs: 1,
        ..CalibrationSettings::quick()
    };
    let outcomes = run_calibration(&settings).unwrap();
    assert!(outcomes.iter().all(|o| o.failure.is_none()));
    let all = summarise("constrained".into(), "all".into(), outcomes.iter());
    assert!(all.coverage.unwrap() >= 0.75, "coverage {:?}", all.coverage);
    assert!(all.false_verdict_rate.unwrap() <= 0.2);
    assert_eq!(all.wrong_direction_rate, Some(0.0));
    assert!(all.power.unwrap() >= 0.75, "power {:?}", all.power);
    let pi = CalibrationSettings {
        loops: vec![StudyLoop::SisoPi],
        ..settings
    };
    assert!(calibration_cases(&pi).is_empty());
}

/// The zone class (`zone`): the SISO DMC keeping its CV within a moving zone, the index
/// that of the zone violation against the replay twin's. Loose targets on its few CVs; no
/// case on a loop without a DMC.
#[test]
fn the_zone_class_meets_loose_targets() {
    let settings = CalibrationSettings {
        classes: vec![DisturbanceClass::Zone],
        loops: vec![StudyLoop::SisoDmc],
        perfect_runs: 3,
        mismatch_runs: 1,
        ..CalibrationSettings::quick()
    };
    let outcomes = run_calibration(&settings).unwrap();
    assert!(outcomes.iter().all(|o| o.failure.is_none()));
    let all = summarise("zone".into(), "all".into(), outcomes.iter());
    assert!(all.coverage.unwrap() >= 0.75, "coverage {:?}", all.coverage);
    assert!(all.false_verdict_rate.unwrap() <= 0.2);
    assert_eq!(all.wrong_direction_rate, Some(0.0));
    assert!(all.power.unwrap() >= 0.75, "power {:?}", all.power);
    for loop_without_dmc in [StudyLoop::SisoPi, StudyLoop::WoodBerryLq] {
        let other = CalibrationSettings {
            loops: vec![loop_without_dmc],
            ..settings.clone()
        };
        assert!(calibration_cases(&other).is_empty());
    }
}

/// The integrating class (`integrating`): a level (SISO and in a 2 × 2) under its DMC,
/// judged on its rate. Loose targets on few cases; the level loops run no other class,
/// and no other loop runs this one.
#[test]
fn the_integrating_class_meets_loose_targets() {
    let settings = CalibrationSettings {
        classes: vec![DisturbanceClass::Integrating],
        loops: vec![StudyLoop::SisoLevelDmc, StudyLoop::LevelDmc],
        perfect_runs: 3,
        mismatch_runs: 1,
        ..CalibrationSettings::quick()
    };
    let outcomes = run_calibration(&settings).unwrap();
    assert!(
        outcomes
            .iter()
            .all(|o| o.failure.is_none() && o.unstable.is_none())
    );
    let all = summarise("integrating".into(), "all".into(), outcomes.iter());
    assert!(all.coverage.unwrap() >= 0.8, "coverage {:?}", all.coverage);
    assert!(all.false_verdict_rate.unwrap() <= 0.2);
    assert_eq!(all.wrong_direction_rate, Some(0.0));
    assert!(all.power.unwrap() >= 0.75, "power {:?}", all.power);
    for (class, study_loop) in [
        (DisturbanceClass::White, StudyLoop::SisoLevelDmc),
        (DisturbanceClass::Integrating, StudyLoop::SisoDmc),
    ] {
        let other = CalibrationSettings {
            classes: vec![class],
            loops: vec![study_loop],
            ..settings.clone()
        };
        assert!(calibration_cases(&other).is_empty());
    }
}
