//! python-control's frequency-response and DC-gain tests, ported (cases and
//! python-control's results written by `data/gen_python_control_cases.py` into
//! `data/python_control_frequency.json`).
//!
//! Sources in python-control's control/tests/: statesp_test.py::TestStateSpace::test_call,
//! test_freq_resp, test_horner, test_dc_gain_cont, test_dc_gain_discr,
//! test_dc_gain_integrator; xferfcn_test.py::TestXferFcn::test_call_siso, test_call_dtime,
//! test_frequency_response_siso, test_call_mimo, test_freqresp_mimo, test_dcgain_cont,
//! test_dcgain_discr; discrete_test.py::TestDiscrete::test_discrete_bode;
//! freqresp_test.py::test_singular_values_plot, test_discrete, test_dcgain_consistency,
//! test_freqresp_warn_infinite.
//!
//! Where nomsens differs, by design:
//! - A DC gain matrix of a state-space system with a pole at the DC point is
//!   [`Error::IntegratingSystem`] naming the pole, not a matrix of inf
//!   (test_dc_gain_integrator, test_dc_gain_cont's and _discr's integrators, the tf2ss
//!   systems of test_dcgain_consistency): an infinite gain is no number to compute with,
//!   and the error says which pole makes it. A transfer function's `dc_gain` is
//!   num(DC)/den(DC), infinite as python-control's.
//! - A frequency response of a state-space system on a pole is
//!   [`Error::PoleAtFrequency`] (test_freqresp_warn_infinite expects inf + NaN·j with a
//!   warning); nomsens prints nothing, being a library.
//! - Above the Nyquist frequency (test_discrete expects a warning) the response is simply
//!   evaluated: e^(jωT) is periodic, so it repeats the response below, which is checked.
//!
//! Left out: the plotting tests (test_bode_basic, test_nyquist_basic, test_superimpose,
//! test_doubleint, test_bode_margin, test_options, test_initial_phase, test_phase_wrap,
//! the singular-value plots, test_freqresp_omega_limits): nomsens draws nothing and
//! chooses no frequency grid; xferfcn_test.py's dcgain of the summer z − 1: an improper
//! discrete transfer function, which nomsens' z⁻¹ form cannot hold.
//!
//! Tolerances: 1e-12 relative to the largest entry at each frequency against
//! python-control's values (both evaluate C (xI − A)⁻¹ B + D or polynomials in double
//! precision, by different factorisations); the tests' printed literals to their own
//! precision (their `atol` or `decimal`).

mod python_control;

use nomsens_lti::{Complex, ContinuousTf, DMatrix, Error};
use python_control::*;
use serde_json::Value;

const RTOL: f64 = 1e-12;

/// The responses of a case's system at `omega`, one matrix per frequency.
fn responses(case: &Value, omega: &[f64]) -> Vec<DMatrix<Complex<f64>>> {
    let ts = case["ts"].as_f64();
    let one = |h: Vec<Complex<f64>>| -> Vec<DMatrix<Complex<f64>>> {
        h.into_iter()
            .map(|x| DMatrix::from_element(1, 1, x))
            .collect()
    };
    match (case["kind"].as_str().unwrap(), ts) {
        ("ss" | "singular_values", None) => continuous_ss(&case["system"])
            .frequency_response(omega)
            .unwrap(),
        ("ss" | "singular_values", Some(ts)) => discrete_ss(&case["system"], ts)
            .frequency_response(omega)
            .unwrap(),
        ("tf", None) => one(
            ContinuousTf::new(f64s(&case["tf"]["num"]), f64s(&case["tf"]["den"]))
                .unwrap()
                .freq_response(omega),
        ),
        ("tf", Some(ts)) => one(discrete_tf(&case["tf"], ts).freq_response(omega)),
        ("tfm", None) => {
            let (num, den) = (&case["num"], &case["den"]);
            let (p, m) = (
                num.as_array().unwrap().len(),
                num[0].as_array().unwrap().len(),
            );
            let elements: Vec<Vec<Complex<f64>>> = (0..p * m)
                .map(|k| {
                    let (i, j) = (k / m, k % m);
                    ContinuousTf::new(f64s(&num[i][j]), f64s(&den[i][j]))
                        .unwrap()
                        .freq_response(omega)
                })
                .collect();
            (0..omega.len())
                .map(|w| DMatrix::from_fn(p, m, |i, j| elements[i * m + j][w]))
                .collect()
        }
        (kind, _) => panic!("{}: kind {kind}", what(case)),
    }
}

fn matrices(v: &Value) -> Vec<DMatrix<Complex<f64>>> {
    v.as_array().unwrap().iter().map(complex_matrix).collect()
}

/// The difference of two angles, wrapped into [−π, π].
fn angle_difference(a: f64, b: f64) -> f64 {
    let tau = std::f64::consts::TAU;
    (a - b + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI
}

/// The condition of evaluating a discrete transfer function's polynomials at z = e^(jωT):
/// Σ|a_k| / |A(z)| for the denominator (and likewise the numerator), 1 otherwise. Sampled
/// at T = 1e-3 (test_call_siso), the three poles lie within 1e-2 of z = 1 and A(z) is
/// 1e-7 of its coefficients: both python-control and nomsens lose those digits.
fn evaluation_condition(case: &Value, w: f64) -> f64 {
    let (Some(ts), false) = (case["ts"].as_f64(), case["tf"].is_null()) else {
        return 1.0;
    };
    let z = Complex::new(0.0, w * ts).exp();
    ["num", "den"]
        .iter()
        .map(|key| {
            let p = f64s(&case["tf"][key]);
            let size: f64 = p.iter().map(|c| c.abs()).sum();
            size / nomsens_lti::poly::eval_descending(&p, z).norm()
        })
        .fold(1.0, f64::max)
}

fn check_response(case: &Value) {
    let what = what(case);
    let omega = f64s(&case["omega"]);
    let ours = responses(case, &omega);
    for (k, (a, b)) in ours
        .iter()
        .zip(&matrices(&case["peer_response"]))
        .enumerate()
    {
        let e = relative_complex_error(a, b);
        let tol = RTOL * evaluation_condition(case, omega[k]);
        assert!(
            e <= tol,
            "{what}: at ω = {} vs python-control, {e:e} > {tol:e}",
            omega[k]
        );
    }
    if let Some(atol) = case["literal_atol"].as_f64() {
        for (a, b) in ours.iter().zip(&matrices(&case["literal_response"])) {
            let e = (a - b).iter().fold(0.0f64, |m, x| m.max(x.norm()));
            assert!(e <= atol, "{what}: vs the test's literal, {e:e} > {atol:e}");
        }
    }
    if let Some(decimal) = case["literal_decimal"].as_i64() {
        // numpy's assert_almost_equal: |x − y| < 1.5·10^(−decimal).
        let tol = 1.5 * 10f64.powi(-decimal as i32);
        let mag = &case["literal_mag"];
        let phase = &case["literal_phase"];
        for (k, h) in ours.iter().enumerate() {
            for ((i, j), x) in h
                .iter()
                .enumerate()
                .map(|(n, x)| ((n % h.nrows(), n / h.nrows()), x))
            {
                // python-control's arrays are [output][input][frequency] for state space,
                // [frequency][0][0] for the SISO transfer function.
                let (m, p) = if case["kind"] == "ss" {
                    (&mag[i][j][k], &phase[i][j][k])
                } else {
                    (&mag[k][0][0], &phase[k][0][0])
                };
                let (m, p) = (m.as_f64().unwrap(), p.as_f64().unwrap());
                assert!(
                    (x.norm() - m).abs() < tol,
                    "{what}: |H| at ω = {}: {} vs {m}",
                    omega[k],
                    x.norm()
                );
                assert!(
                    angle_difference(x.arg(), p).abs() < tol,
                    "{what}: ∠H at ω = {}: {} vs {p}",
                    omega[k],
                    x.arg()
                );
            }
        }
    }
    if let Some(above) = case["omega_above_nyquist"].as_array() {
        // Periodic in ω with period 2π/T: the response above Nyquist repeats the one below.
        let ts = case["ts"].as_f64().unwrap();
        let above: Vec<f64> = above.iter().map(|x| x.as_f64().unwrap()).collect();
        let folded: Vec<f64> = above
            .iter()
            .map(|w| w - std::f64::consts::TAU / ts)
            .collect();
        for (k, (a, b)) in responses(case, &above)
            .iter()
            .zip(&responses(case, &folded))
            .enumerate()
        {
            let e = relative_complex_error(a, b);
            // e^(jωT) at ω and ω − 2π/T differ by the rounding of ωT ≤ 3.5: 1e-13.
            assert!(
                e <= 1e-13,
                "{what}: above Nyquist at ω = {}, {e:e}",
                above[k]
            );
        }
    }
}

fn check_singular_values(case: &Value) {
    let what = what(case);
    let omega = f64s(&case["omega"]);
    let ranges = match case["ts"].as_f64() {
        None => continuous_ss(&case["system"]).singular_values_over_frequency(&omega),
        Some(ts) => discrete_ss(&case["system"], ts).singular_values_over_frequency(&omega),
    }
    .unwrap();
    let n = f64s(&case["peer_sigma"][0]).len();
    let rows =
        |key: &str| -> Vec<Vec<f64>> { case[key].as_array().unwrap().iter().map(f64s).collect() };
    let (peer, literal) = (rows("peer_sigma"), rows("literal_sigma"));
    assert_eq!(n, omega.len(), "{what}");
    for (k, r) in ranges.iter().enumerate() {
        let (max, min) = (peer[0][k], peer[peer.len() - 1][k]);
        assert!(
            (r.max - max).abs() <= RTOL * max && (r.min - min).abs() <= RTOL * max,
            "{what}: σ at ω = {} vs python-control: {r:?}",
            omega[k]
        );
        // The tests' literals to 7 decimals; the discrete fixture's are python-control's
        // output for its rounded 8-digit matrices, which are the matrices here.
        let (max, min) = (literal[0][k], literal[literal.len() - 1][k]);
        assert!(
            (r.max - max).abs() < 1.5e-7 && (r.min - min).abs() < 1.5e-7,
            "{what}: σ at ω = {} vs the literal: {r:?}",
            omega[k]
        );
    }
}

#[test]
fn python_control_frequency_responses() {
    let cases = cases(include_str!("data/python_control_frequency.json"));
    assert_eq!(cases.len(), 22);
    for case in &cases {
        match case["kind"].as_str().unwrap() {
            "singular_values" => check_singular_values(case),
            _ => check_response(case),
        }
    }
}

/// discrete_test.py::TestDiscrete::test_discrete_bode: 1/(z + 0.5) at T = 1, against the
/// closed form 1/(e^(jω) + 0.5).
#[test]
fn discrete_bode_closed_form() {
    let h = nomsens_lti::DiscreteTf::new(vec![0.0, 1.0], vec![1.0, 0.5], 1.0).unwrap();
    for (w, x) in [1.0, 2.0, 3.0]
        .iter()
        .zip(h.freq_response(&[1.0, 2.0, 3.0]))
    {
        let exact: Complex<f64> = 1.0 / (Complex::new(0.0, *w).exp() + 0.5);
        assert!(
            (x - exact).norm() <= 4.0 * f64::EPSILON * exact.norm(),
            "ω = {w}: {x} vs {exact}"
        );
    }
}

#[test]
fn python_control_dc_gains() {
    let file: Value =
        serde_json::from_str(include_str!("data/python_control_frequency.json")).unwrap();
    let cases = file["dc_gain"].as_array().unwrap();
    assert_eq!(cases.len(), 22);
    for case in cases {
        let what = what(case);
        let peer = case["peer_dc_gain"]
            .as_array()
            .map(|_| matrix(&case["peer_dc_gain"], 0, 0));
        let ts = case["ts"].as_f64();
        if !case["tf"].is_null() {
            let (num, den) = (f64s(&case["tf"]["num"]), f64s(&case["tf"]["den"]));
            let gain = match ts {
                None => ContinuousTf::new(num, den).unwrap().dc_gain(),
                Some(ts) => discrete_tf(&case["tf"], ts).dc_gain(),
            };
            match peer {
                // num(DC)/den(DC) for both: one division, so to the last bit or two.
                Some(k) => assert!(
                    (gain - k[(0, 0)]).abs() <= 2.0 * f64::EPSILON * k[(0, 0)].abs(),
                    "{what}: {gain}"
                ),
                None => assert!(gain.is_infinite(), "{what}: {gain} is an integrator's"),
            }
            continue;
        }
        let result = match ts {
            None => continuous_ss(&case["system"]).dc_gain_matrix(),
            Some(ts) => discrete_ss(&case["system"], ts).dc_gain_matrix(),
        };
        match (peer, result) {
            (Some(k), Ok(ours)) => {
                let e = (&ours - &k).abs().max() / k.abs().max().max(1.0);
                assert!(e <= 4.0 * f64::EPSILON, "{what}: {ours} vs {k}");
            }
            // Differs by design (module header): python-control's inf is an error here.
            (None, Err(Error::IntegratingSystem { point, pole, .. })) => {
                let dc = if ts.is_some() { 1.0 } else { 0.0 };
                assert_eq!(point, dc, "{what}");
                assert!(
                    (pole - Complex::new(dc, 0.0)).norm() <= 1e-7,
                    "{what}: pole {pole}"
                );
            }
            (peer, result) => panic!("{what}: python-control {peer:?}, nomsens {result:?}"),
        }
    }
}

/// freqresp_test.py::test_freqresp_warn_infinite: 1/(s + 0.01) is 100 at ω = 0 as a
/// transfer function and as its realisation; 1/(s² + 0.01s) has a pole there, which the
/// state-space response reports as an error (module header).
#[test]
fn responses_at_and_near_a_pole() {
    let finite = ContinuousTf::new(vec![1.0], vec![1.0, 0.01]).unwrap();
    assert!((finite.freq_response(&[0.0])[0] - Complex::new(100.0, 0.0)).norm() <= 1e-12);
    let h = finite.to_ss().unwrap().frequency_response(&[0.0]).unwrap();
    assert!(
        (h[0][(0, 0)] - Complex::new(100.0, 0.0)).norm() <= 1e-12,
        "{}",
        h[0]
    );
    let infinite = ContinuousTf::new(vec![1.0], vec![1.0, 0.01, 0.0])
        .unwrap()
        .to_ss()
        .unwrap();
    assert!(matches!(
        infinite.frequency_response(&[0.0]),
        Err(Error::PoleAtFrequency { frequency }) if frequency == 0.0
    ));
}
