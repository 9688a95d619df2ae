//! python-control's discretisation tests, ported (cases and python-control's results,
//! which its `sample_system` takes from scipy's `cont2discrete`, written by
//! `data/gen_python_control_cases.py` into `data/python_control_c2d.json`).
//!
//! Sources, in python-control's control/tests/discrete_test.py:
//! - TestDiscrete::test_sample_ss: two realisations of the double integrator, ZOH at
//!   h = 0.1, 0.5, 1, 2; A² = 0, so Φ = I + hA and Γ = hB + h²/2·AB exactly.
//! - TestDiscrete::test_sample_tf: 1/s², ZOH: h²/2·(z + 1)/(z² − 2z + 1).
//! - test_c2d_matched: three transfer functions at T = 1 (the test's `dt=True`, a
//!   discrete system of unspecified sample time, sampled at 1 here), 0.1 and 2, by ZOH and
//!   Tustin: the DC gain is kept, and the ZOH poles are e^(pT).
//! - TestDiscrete::test_sample_system: siso_tf1, siso_tf1c and mimo_ss1 by ZOH and
//!   Tustin (the fixture's mimo_ss1d at T = 0.1 too).
//!
//! Left out, with reasons: the `matched`, `euler` and `backward_diff` methods and
//! Tustin's `prewarp_frequency` (test_sample_system_prewarp, _prewarp_warning): nomsens
//! discretises by ZOH and plain Tustin only ([`nomsens_lti::Method`]); the rss-drawn
//! siso_ss1 of test_sample_system: the fixture draws it unseeded, so it is no fixed case;
//! test_sample_system_errors: nomsens' types make a discrete system impossible to
//! discretise again and an unknown method impossible to name; the signal-name tests:
//! nomsens has no signal names.
//!
//! Tolerance: 1e-12 relative to the largest entry for matrices and coefficients; scipy
//! and nomsens compute the same matrix exponential (or the same Tustin solve) by
//! different code, so they agree to rounding, amplified at most by the exponential's
//! condition (‖A·T‖ ≤ 10 here).

mod python_control;

use nomsens_lti::{Complex, ContinuousTf, DMatrix, Method};
use python_control::*;
use serde_json::Value;

const RTOL: f64 = 1e-12;

fn method(case: &Value) -> Method {
    match case["method"].as_str().unwrap() {
        "zoh" => Method::Zoh,
        "tustin" => Method::Tustin,
        other => panic!("method {other}"),
    }
}

fn matrix_error(ours: &DMatrix<f64>, reference: &DMatrix<f64>) -> f64 {
    relative_error(ours.as_slice(), reference.as_slice())
}

fn check_ss(case: &Value) {
    let what = what(case);
    let ts = case["ts"].as_f64().unwrap();
    let sys = continuous_ss(&case["system"]);
    let ours = sys.discretize(ts, method(case)).unwrap();
    let peer = discrete_ss(&case["peer"], ts);
    assert_eq!(ours.sample_time(), ts, "{what}");
    for (name, a, b) in [
        ("A", ours.a(), peer.a()),
        ("B", ours.b(), peer.b()),
        ("C", ours.c(), peer.c()),
        ("D", ours.d(), peer.d()),
    ] {
        let e = matrix_error(a, b);
        assert!(e <= RTOL, "{what}: {name} vs python-control, {e:e}");
    }
    if case["source"].as_str().unwrap().contains("test_sample_ss") {
        // The closed form: A² = 0, so the series of e^(Ah) stops after the linear term.
        let (a, b) = (sys.a(), sys.b());
        let phi = DMatrix::identity(2, 2) + a * ts;
        let gamma = b * ts + a * b * (0.5 * ts * ts);
        // Rounding only: a few ulps of the largest entry (h² ≤ 4).
        for (name, ours, exact) in [("A", ours.a(), &phi), ("B", ours.b(), &gamma)] {
            let e = matrix_error(ours, exact);
            assert!(
                e <= 8.0 * f64::EPSILON,
                "{what}: {name} vs closed form, {e:e}"
            );
        }
        assert_eq!(ours.c(), sys.c(), "{what}: C");
        assert_eq!(ours.d(), sys.d(), "{what}: D");
    }
}

fn check_tf(case: &Value) {
    let what = what(case);
    let ts = case["ts"].as_f64().unwrap();
    let g = ContinuousTf::new(f64s(&case["tf"]["num"]), f64s(&case["tf"]["den"])).unwrap();
    let gd = g.discretize(ts, method(case)).unwrap();
    let peer = discrete_tf(&case["peer"], ts);
    let len = peer.den().len();
    let (num, den) = ascending_coefficients(&gd, len);
    let (peer_num, peer_den) = ascending_coefficients(&peer, len);
    let e = relative_error(&num, &peer_num).max(relative_error(&den, &peer_den));
    assert!(
        e <= RTOL,
        "{what}: {num:?}/{den:?} vs python-control's {peer_num:?}/{peer_den:?}, {e:e}"
    );
    if case["source"].as_str().unwrap().contains("test_sample_tf") {
        // h²/2·(z⁻¹ + z⁻²)/(1 − 2z⁻¹ + z⁻²).
        let half = 0.5 * ts * ts;
        let e =
            relative_error(&num, &[0.0, half, half]).max(relative_error(&den, &[1.0, -2.0, 1.0]));
        assert!(e <= 8.0 * f64::EPSILON, "{what}: vs closed form, {e:e}");
        return;
    }
    // test_c2d_matched: the DC gain is kept (ZOH exactly; Tustin maps z = 1 to s = 0).
    let dc = gd.dc_gain();
    assert!(
        (dc - g.dc_gain()).abs() <= RTOL * g.dc_gain().abs(),
        "{what}: DC gain {dc}"
    );
    let peer_dc = case["peer_dc_gain"].as_f64().unwrap();
    assert!(
        (dc - peer_dc).abs() <= RTOL * peer_dc.abs(),
        "{what}: DC gain vs python-control"
    );
    // Poles: e^(pT) for ZOH, (1 + pT/2)/(1 − pT/2) for Tustin; python-control's too.
    // Simple poles to the root finder's accuracy, 1e-12.
    let mapped: Vec<Complex<f64>> = g
        .poles()
        .unwrap()
        .iter()
        .map(|&p| match method(case) {
            Method::Zoh => (p * ts).exp(),
            _ => (1.0 + p * ts / 2.0) / (1.0 - p * ts / 2.0),
        })
        .collect();
    // The denominator's roots (the delay's poles at z = 0 are not the mapped ones), read
    // at the continuous order: Tustin puts 1/(s + 1) at T = 2 exactly at z = 0.
    let mut den_z = gd.den().to_vec();
    den_z.resize(g.den().len(), 0.0);
    let ours = sorted(nomsens_lti::poly::roots(&den_z, "den").unwrap());
    // A double pole (siso_tf1's (s + 1)²) is found to √ε only: 1e-7 there.
    let double = mapped
        .iter()
        .enumerate()
        .any(|(i, a)| mapped[..i].iter().any(|b| (a - b).norm() < 1e-6));
    let tol = if double { 1e-7 } else { 1e-12 };
    for (expected, name) in [
        (sorted(mapped), "mapped"),
        (sorted(complexes(&case["peer_poles"])), "python-control's"),
    ] {
        assert_eq!(ours.len(), expected.len(), "{what}: {name} poles");
        for (a, b) in ours.iter().zip(&expected) {
            assert!((a - b).norm() <= tol, "{what}: pole {a} vs {name} {b}");
        }
    }
}

#[test]
fn python_control_discretisations() {
    let cases = cases(include_str!("data/python_control_c2d.json"));
    // 8 test_sample_ss, 4 test_sample_tf, 18 test_c2d_matched, 4 + 4 test_sample_system.
    assert_eq!(cases.len(), 38);
    for case in &cases {
        match case["kind"].as_str().unwrap() {
            "ss" => check_ss(case),
            "tf" => check_tf(case),
            other => panic!("{}: kind {other}", what(case)),
        }
    }
}
