//! python-control's minimal-realisation tests, ported (cases and python-control's results
//! written by `data/gen_python_control_cases.py` into `data/python_control_minreal.json`).
//!
//! nomsens reduces discrete systems only ([`nomsens_lti::StateSpace::minreal`],
//! [`nomsens_lti::DiscreteTf::minreal`]), so a continuous case of python-control's is
//! ported through its exact ZOH image: sampling keeps controllability, observability and
//! exact cancellations (the poles map by e^(λT), no two of these coincide), so the
//! minimal order is the continuous one. Each case names its source test as
//! file::Class::function in python-control's control/tests/.
//!
//! Where nomsens differs, by design:
//! - `unit_circle_near_cancellation` (xferfcn_test.py::TestXferFcn::test_minreal_4):
//!   nomsens agrees with python-control's transfer-function minreal (order 0, gain 1) by
//!   the same mechanism, the distance between a zero and a pole (√tol = 1e-5 at the
//!   default; python-control 1000·√ε); the residue at z = −1, 1.0000001e-10 of the direct
//!   term, is just above the state-space reduction's tolerance, so
//!   [`nomsens_lti::StateSpace::minreal`] keeps both states, as python-control's own
//!   state-space minreal does.
//! - No case is left out of the tests these come from, except
//!   xferfcn_test.py::TestXferFcn::test_matrix_array_multiply: it checks the product of a
//!   transfer matrix with a constant matrix, an operation nomsens does not have.

mod common;
mod python_control;

use common::{impulse_matrix, relative_l1_error};
use nomsens_lti::{Complex, ContinuousTf, DiscreteSs, MINREAL_TOLERANCE};
use python_control::*;
use serde_json::Value;

fn all_cases() -> Vec<Value> {
    cases(include_str!("data/python_control_minreal.json"))
}

fn case(name: &str) -> Value {
    all_cases()
        .into_iter()
        .find(|c| c["name"] == name)
        .unwrap_or_else(|| panic!("case {name}"))
}

/// Frequencies (fractions of the Nyquist frequency) at which reduced and original
/// responses are compared.
const NYQUIST_FRACTIONS: [f64; 5] = [0.0, 0.01, 0.1, 0.5, 0.99];

fn frequencies(ts: f64) -> Vec<f64> {
    NYQUIST_FRACTIONS
        .iter()
        .map(|f| f * std::f64::consts::PI / ts)
        .collect()
}

/// The largest relative difference of two SISO frequency responses.
fn response_error(ours: &[Complex<f64>], reference: &[Complex<f64>]) -> f64 {
    let scale = reference.iter().fold(0.0f64, |m, h| m.max(h.norm()));
    ours.iter()
        .zip(reference)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).norm()))
        / scale
}

#[test]
fn every_case_is_checked() {
    // The names below, one test each: a case added to the generator must get a check.
    let mut names: Vec<String> = all_cases()
        .iter()
        .map(|c| c["name"].as_str().unwrap().to_string())
        .collect();
    names.sort();
    assert_eq!(
        names,
        [
            "brute_force_random",
            "feedback_cancellation",
            "near_cancellation_1e-11",
            "static_gain",
            "unit_circle_near_cancellation",
            "unit_ratio",
            "unit_ratio_discrete",
            "unobservable_third_state",
            "useless_states",
        ]
    );
}

/// minreal_test.py::TestMinreal::testMinrealSS and statesp_test.py::TestStateSpace::
/// test_minreal: the third state is unobservable (C's third column is zero); two states
/// stay, with the eigenvalues of the leading 2 × 2 block.
#[test]
fn the_unobservable_state_goes() {
    let c = case("unobservable_third_state");
    let what = what(&c);
    let ts = c["ts"].as_f64().unwrap();
    let sys = continuous_ss(&c["system"]).zoh(ts).unwrap();
    let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
    assert_eq!(
        reduced.n_states(),
        c["peer_order"].as_u64().unwrap() as usize,
        "{what}"
    );
    assert_eq!(reduced.n_states(), 2, "{what}");
    let poles = sorted(reduced.poles().unwrap());
    // The block [[−2, 0.5], [0.5, −0.3]] has eigenvalues (−2.3 ± √3.89)/2 (trace −2.3,
    // determinant 0.35); sampled, e^(λT). The reduction is exact (a zero column of C), so
    // the poles keep the eigenvalue solver's accuracy: 1e-12.
    let exact: Vec<f64> = [-1.0, 1.0]
        .iter()
        .map(|sign| ((-2.3 + sign * 3.89f64.sqrt()) / 2.0 * ts).exp())
        .collect();
    let peer = sorted(complexes(&c["peer_poles"]));
    let literal = f64s(&c["literal_continuous_poles"]);
    for (k, p) in poles.iter().enumerate() {
        assert!(
            p.im == 0.0 && (p.re - exact[k]).abs() <= 1e-12,
            "{what}: pole {p} vs {}",
            exact[k]
        );
        assert!(
            (p - peer[k]).norm() <= 1e-12,
            "{what}: pole {p} vs python-control's {}",
            peer[k]
        );
    }
    // The test's literal continuous eigenvalues carry 7 significant digits.
    let mut continuous: Vec<f64> = poles.iter().map(|p| p.re.ln() / ts).collect();
    continuous.sort_by(f64::total_cmp);
    let mut literal = literal;
    literal.sort_by(f64::total_cmp);
    for (ours, theirs) in continuous.iter().zip(&literal) {
        assert!(
            (ours - theirs).abs() <= 5e-7 * theirs.abs(),
            "{what}: {ours} vs {theirs}"
        );
    }
    // The input–output behaviour is kept: every channel at five frequencies, 1e-12 relative
    // (an exact projection, so rounding only).
    let w = frequencies(ts);
    let (full, red) = (
        sys.frequency_response(&w).unwrap(),
        reduced.frequency_response(&w).unwrap(),
    );
    for (a, b) in red.iter().zip(&full) {
        let e = relative_complex_error(a, b);
        assert!(e <= 1e-12, "{what}: frequency response {e:e}");
    }
}

/// minreal_test.py::TestMinreal::testMinrealBrute: 60 random systems (rss, the test's
/// seed 5 and order of draws), of which python-control reduces exactly two; the others
/// keep their poles and zeros. Here the ZOH images at T = 0.1 s.
#[test]
fn random_systems_reduce_as_python_control_reduces_them() {
    let c = case("brute_force_random");
    let what = what(&c);
    let ts = c["ts"].as_f64().unwrap();
    let batch = c["batch"].as_array().unwrap();
    assert_eq!(batch.len(), 60, "{what}");
    let mut reductions = 0;
    for (k, entry) in batch.iter().enumerate() {
        let sys = discrete_ss(&entry["discrete"], ts);
        let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
        let expected = entry["peer_discrete_order"].as_u64().unwrap() as usize;
        assert_eq!(
            expected,
            entry["peer_order"].as_u64().unwrap() as usize,
            "{what} #{k}: python-control's orders, continuous and sampled"
        );
        assert_eq!(reduced.n_states(), expected, "{what} #{k}: order");
        if reduced.n_states() < sys.n_states() {
            reductions += 1;
            // Reduced exactly (python-control's rss zeroes entries of B and C): the
            // response is kept to rounding. 4000 samples = 400 s, past the slowest decay
            // of these systems to below 1e-12 of the peak; 1e-12 relative ℓ1.
            let err =
                relative_l1_error(&impulse_matrix(&reduced, 4000), &impulse_matrix(&sys, 4000));
            assert!(err <= 1e-12, "{what} #{k}: ℓ1 error {err:e}");
        } else {
            // Nothing removed: the same matrices (python-control checks poles and zeros).
            assert_eq!(reduced, sys, "{what} #{k}: unchanged");
        }
    }
    assert_eq!(
        reductions, 2,
        "{what}: python-control's count of reduced systems"
    );
}

/// Continuous transfer functions with a cancellation, through their ZOH image: the
/// reduced order is python-control's (the literal expectation's degree), and the
/// frequency response is python-control's reduced system's, sampled.
///
/// - xferfcn_test.py::TestXferFcn::test_minreal (also minreal_test.py::testMinrealtf):
///   (s + 1)(s + 2.00000000001)/((s + 2)(s² + s + 1)), a residue of 1e-11 at s = −2.
/// - xferfcn_test.py::TestXferFcn::test_minreal_2: 6205(s + 5)/(s³ + 13s² + 1281s +
///   6205), the closed loop of 6205/(s(s² + 13s + 1281)) divided by 1/(s + 5): the cubic is
///   (s + 5)(s² + 8s + 1241), an exact cancellation.
/// - xferfcn_test.py::TestXferFcn::test_minreal_3: (s + 1)/(s + 1) = 1.
#[test]
fn continuous_cancellations_go_in_their_zoh_image() {
    for name in [
        "near_cancellation_1e-11",
        "feedback_cancellation",
        "unit_ratio",
    ] {
        let c = case(name);
        let what = what(&c);
        let ts = c["ts"].as_f64().unwrap();
        let g = ContinuousTf::new(f64s(&c["tf"]["num"]), f64s(&c["tf"]["den"])).unwrap();
        let gd = g.zoh(ts).unwrap();
        let reduced = gd.minreal(MINREAL_TOLERANCE).unwrap();
        let literal_order = f64s(&c["literal_reduced"]["den"]).len() - 1;
        assert_eq!(
            f64s(&c["peer_reduced"]["den"]).len() - 1,
            literal_order,
            "{what}: python-control"
        );
        assert_eq!(reduced.order(), literal_order, "{what}: order");
        let w = frequencies(ts);
        let peer = discrete_tf(&c["peer_reduced_zoh"], ts).freq_response(&w);
        // The reduced response against python-control's reduced system, sampled by
        // python-control: what is cut is at most 1e-11 of the response (the residue), and
        // the two ZOHs agree to rounding, so 1e-10 relative.
        let e = response_error(&reduced.freq_response(&w), &peer);
        assert!(
            e <= 1e-10,
            "{what}: reduced response vs python-control's, {e:e}"
        );
        let e = response_error(&reduced.freq_response(&w), &gd.freq_response(&w));
        assert!(
            e <= 1e-10,
            "{what}: reduced response vs the original's, {e:e}"
        );
    }
}

/// r₂ = lim (z + 1)·H(z) at z = −1 of (z − a)(z + b)/(z² − 1): (−1 − a)(b − 1)/(−2).
fn residue_at_minus_one(a: f64, b: f64) -> f64 {
    (-1.0 - a) * (b - 1.0) / -2.0
}

/// xferfcn_test.py::TestXferFcn::test_minreal_4: (z − 1.00000000001)(z + 1.0000000001)
/// /(z² − 1), T = 0.01, two near-cancellations on the unit circle: python-control expects
/// the static gain 1 from the transfer function's minreal, and its state-space minreal
/// keeps both states. nomsens gives both answers, for the same reasons (module header).
#[test]
fn unit_circle_near_cancellation_goes_by_root_distance() {
    let c = case("unit_circle_near_cancellation");
    let what = what(&c);
    let ts = c["ts"].as_f64().unwrap();
    let h = discrete_tf(&c["tf"], ts);
    let peer = discrete_tf(&c["peer_reduced"], ts);
    let (peer_num, peer_den) = ascending_coefficients(&peer, 1);
    for tol in [MINREAL_TOLERANCE, 1e-9] {
        let reduced = h.minreal(tol).unwrap();
        assert_eq!(reduced.order(), 0, "{what}: order at tol {tol:e}");
        let (num, den) = ascending_coefficients(&reduced, 1);
        // The gain is the numerator's leading coefficient, exactly.
        assert!(
            relative_error(&num, &peer_num) <= 1e-14,
            "{what}: num {num:?} at tol {tol:e}"
        );
        assert_eq!(den, peer_den, "{what}: den at tol {tol:e}");
    }
    // tol = 0: only coincident roots cancel, and these are 1e-11 and 1e-10 apart.
    assert_eq!(h.minreal(0.0).unwrap().order(), 2, "{what}: tol 0");
    // By residues alone the one at −1 (1.0000001e-10) stays at the default tolerance and
    // goes at 1e-9.
    let residue = residue_at_minus_one(1.00000000001, 1.0000000001);
    assert!(
        residue > MINREAL_TOLERANCE && residue < 1.1e-10,
        "{what}: residue {residue:e}"
    );
    let sys = h.to_ss().unwrap();
    assert_eq!(
        sys.minreal(MINREAL_TOLERANCE).unwrap().n_states(),
        2,
        "{what}: state space at tol 1e-10"
    );
    assert_eq!(
        sys.minreal(1e-9).unwrap().n_states(),
        0,
        "{what}: state space at tol 1e-9"
    );
    assert_eq!(
        c["peer_ss_order"].as_u64(),
        Some(2),
        "{what}: python-control's own state-space minreal keeps both states"
    );
}

/// xferfcn_test.py::TestXferFcn::test_minreal_3 in discrete time: (z + 1)/(z + 1), an
/// exact cancellation on the unit circle, at any tolerance.
#[test]
fn exact_cancellation_on_the_unit_circle_goes() {
    let c = case("unit_ratio_discrete");
    let what = what(&c);
    let ts = c["ts"].as_f64().unwrap();
    let h = discrete_tf(&c["tf"], ts);
    assert_eq!(
        c["peer_ss_order"].as_u64(),
        Some(0),
        "{what}: python-control"
    );
    for tol in [0.0, MINREAL_TOLERANCE] {
        let reduced = h.minreal(tol).unwrap();
        assert_eq!(reduced.order(), 0, "{what}: tol {tol:e}");
        let (num, den) = ascending_coefficients(&reduced, 1);
        assert!(
            relative_error(&num, &[1.0]) <= 1e-15 && den == [1.0],
            "{what}: {num:?}/{den:?}"
        );
    }
}

/// statesp_test.py::TestStateSpace::test_minreal_static_gain and test_remove_useless_states:
/// a system without states stays as it is, and one whose A, B and C are zero loses every
/// state and keeps its shape and D.
#[test]
fn static_gains_and_useless_states() {
    for name in ["static_gain", "useless_states"] {
        let c = case(name);
        let what = what(&c);
        let sys: DiscreteSs = discrete_ss(&c["system"], c["ts"].as_f64().unwrap());
        let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
        assert_eq!(
            reduced.n_states(),
            c["peer_order"].as_u64().unwrap() as usize,
            "{what}"
        );
        assert_eq!(reduced.n_states(), 0, "{what}");
        assert_eq!(
            (reduced.n_outputs(), reduced.n_inputs()),
            (sys.n_outputs(), sys.n_inputs()),
            "{what}"
        );
        assert_eq!(reduced.d(), sys.d(), "{what}: D");
    }
}
