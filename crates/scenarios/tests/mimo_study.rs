//! The multivariable study in its quick form (Wood–Berry, DMC and offset-free LQ, the fast
//! tuning, gain ×1.6 and dead time +2 min on every channel): localisation names the
//! mismatched channel first whenever every set-point moves, and says the data cannot
//! separate the channels when only one does. `cargo xtask mimo-study` runs the full grid.

use nomsens_scenarios::mimo_study::{StudySettings, run_study};

#[test]
fn localisation_names_the_mismatched_channel_first() {
    let results = run_study(&StudySettings::quick()).unwrap();
    let mut assessed = 0;
    for result in &results {
        let Some(a) = &result.assessed else {
            continue;
        };
        assessed += 1;
        if result.case.all_set_points {
            assert_eq!(a.first(), result.case.channel, "{result:?}");
            assert!(a.localisation.separable(), "{result:?}");
        } else {
            assert!(!a.localisation.separable(), "{result:?}");
        }
    }
    // 2 controllers × 4 channels × 2 mismatches + 2 single-set-point cases; the unstable
    // ones (if any) are reported, not assessed.
    assert_eq!(results.len(), 18);
    assert!(assessed >= 14, "{assessed} of {} assessed", results.len());
}
