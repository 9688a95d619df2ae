//! The shipped industrial-shaped example (`examples/unit/`, written by `cargo run -p
//! nomsens-cli --example unit_data -- examples/unit`): a column section of 5 CVs (one of
//! them the reflux drum's level, which integrates), 3 MVs and a measured feed under a DMC
//! with feedforward, two CVs in zone control, the reflux's and the steam's upper limits
//! binding, the model a step-response table with the DV's channels and the level's
//! ramping ones, a historian's export with a units row. The plant's gain in TI205 ← FC102
//! is twice the table's: the channel's score names it, the zone CV it feeds is called
//! `degrades` (true index 2.09), the others are not, every interval holds its truth, and
//! the proposal doubles that channel's gain.

mod common;

use common::*;

/// The true index per CV, printed by the generator: the same DMC, its zones and limits,
/// on the table's own plant under the same disturbances and feed.
const TRUTH: [f64; 5] = [1.003, 2.089, 0.987, 0.996, 1.012];

#[test]
fn the_industrial_example_is_assessed_by_its_replay_twin() {
    let directory = scratch("industrial-example");
    for name in ["unit.toml", "model.csv", "unit.csv"] {
        std::fs::copy(examples_dir().join("unit").join(name), directory.join(name)).unwrap();
    }
    let run = nomsens_in(&directory, &["assess", "unit.toml", "-o", "out"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let json = report_json(&directory.join("out"));
    assert_eq!(json["n_samples"], 10_080);
    assert_eq!(json["dvs"][0]["name"], "FI200.PV");
    assert_eq!(json["dvs"][0]["moving"], true);
    let saturated = json["data_quality"]["saturated_fraction"].as_f64().unwrap();
    assert!(
        (0.1..=0.4).contains(&saturated),
        "MVs at limits on {saturated}"
    );
    let fits = json["controller_replay"]["fit_percent"].as_array().unwrap();
    assert!(fits.iter().all(|f| f.as_f64().unwrap() > 99.0), "{fits:?}");
    for (i, truth) in TRUTH.iter().enumerate() {
        let cv = &json["cvs"][i];
        let zoned = i == 1 || i == 2;
        assert_eq!(cv["zone"].is_null(), !zoned, "CV {i}");
        let matched = &cv["matched_ivar"];
        assert_eq!(matched["twin"], "replay");
        // An upper end the record does not bound is null (+∞).
        let (lower, upper) = (
            matched["lower"].as_f64().unwrap(),
            matched["upper"].as_f64().unwrap_or(f64::INFINITY),
        );
        // The generator prints three decimals.
        assert!(
            lower <= truth + 5e-4 && truth - 5e-4 <= upper,
            "CV {i}: truth {truth} outside [{lower}, {upper}]"
        );
        let effect = cv["effect"].as_str().unwrap();
        match *truth > 1.25 {
            true => assert_eq!(effect, "degrades", "CV {i}"),
            false => assert!(
                effect == "negligible" || effect == "inconclusive",
                "CV {i}: {effect}"
            ),
        }
    }
    // The level is judged on its rate, and the report says so.
    let notes = json["notes"].as_array().unwrap();
    assert!(
        notes
            .iter()
            .any(|n| n.as_str().unwrap().starts_with("LI120.PV integrates")),
        "{notes:?}"
    );
    // The planted error has the largest score (its step response off by about its own
    // size), whatever its harm.
    let channels = json["channels"].as_array().unwrap();
    let top = channels
        .iter()
        .max_by(|a, b| {
            a["score"]
                .as_f64()
                .unwrap()
                .total_cmp(&b["score"].as_f64().unwrap())
        })
        .unwrap();
    assert_eq!(
        (top["cv"].as_str(), top["mv"].as_str()),
        (Some("TI205.PV"), Some("FC102.OP"))
    );
    assert!(top["score"].as_f64().unwrap() > 0.5);
    // What to change: the planted channel, its gain doubled within ±15 % (the table holds
    // the model's channel to its end, so its shape is the model's); a channel proposed
    // for change states every term with an interval.
    let proposal = &json["proposal"];
    let changed: Vec<&serde_json::Value> = proposal["channels"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|c| c["changed"].as_bool().unwrap())
        .collect();
    let planted = changed
        .iter()
        .find(|c| c["cv"] == "TI205.PV" && c["mv"] == "FC102.OP")
        .unwrap_or_else(|| panic!("{proposal:#}"));
    let ratio = planted["gain_ratio"].as_f64().unwrap();
    assert!((ratio / 2.0 - 1.0).abs() <= 0.15, "{planted:#}");
    let interval = planted["gain_ratio_interval"].as_array().unwrap();
    assert!(interval[0].as_f64().unwrap() <= ratio && ratio <= interval[1].as_f64().unwrap());
    assert!(proposal["harm_shown"].as_bool().unwrap());
}
