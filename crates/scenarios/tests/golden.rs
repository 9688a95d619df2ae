//! The quick form of `cargo xtask reproduce-paper --check`: the three grids recomputed
//! (with the committed calibration, skipping its search) must match the golden record.

use nomsens_scenarios::{Convention, GridSummary, Settings, Summary, golden_summary, run_grid};

#[test]
fn grids_match_the_golden_record() {
    let golden = golden_summary().expect("golden/summary.json parses");
    assert_eq!(
        golden.grids.len(),
        3,
        "the record holds linear, squared and calibrated"
    );
    let settings = Settings::paper();
    let conventions = [
        Convention::Linear,
        Convention::Squared,
        Convention::Calibrated(golden.calibration.into()),
    ];
    let grids = conventions
        .iter()
        .map(|c| run_grid(c, &settings).map(|g| GridSummary::of(&g)))
        .collect::<Result<Vec<_>, _>>()
        .unwrap();
    let now = Summary {
        calibration: golden.calibration,
        grids,
    };
    let drift = now.drift_from(&golden);
    assert!(
        drift.is_empty(),
        "drift from the golden record:\n{}",
        drift.join("\n")
    );
}
