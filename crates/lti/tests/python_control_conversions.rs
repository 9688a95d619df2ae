//! python-control's state-space ↔ transfer-function conversion tests, ported (cases and
//! python-control's results written by `data/gen_python_control_cases.py` into
//! `data/python_control_conversions.json`; the closed-form cases are written out here).
//!
//! nomsens converts SISO systems ([`nomsens_lti::StateSpace::to_tf`],
//! [`nomsens_lti::ContinuousTf::to_ss`]) and realises discrete transfer matrices
//! ([`nomsens_lti::DiscreteTfm::to_ss`]); a MIMO state-space system is converted here
//! element by element (its SISO subsystems), and a continuous transfer matrix through its
//! ZOH image, where python-control's test is about the realisation's shape or poles.
//!
//! Sources in python-control's control/tests/: convert_test.py::TestConvert::testConvert
//! (random systems, round trips, frequency responses), testTf2ssStaticSiso,
//! testTf2ssStaticMimo, testSs2tfStaticSiso, testSs2tfStaticMimo, testTf2SsDuplicatePoles,
//! test_tf2ss_robustness, testConvertMIMO, test_tf2ss_nonproper;
//! xferfcn_test.py::TestXferFcn::test_ss2tf, test_convert_to_transfer_function,
//! test_state_space_conversion_mimo.
//!
//! Where nomsens differs, by design: test_tf2ss_nonproper's second case has a denominator
//! with a leading zero, [0, 1], which python-control trims; nomsens refuses it
//! ([`Error::LeadingZero`]): a leading zero is a degree the caller did not mean, and
//! silently changing it would change which systems are proper. testConvert skips the
//! random systems that are not minimal; they are checked here like the others.
//!
//! Tolerances: coefficients 1e-12 relative to the largest (the characteristic polynomial
//! and Markov parameters of a system of at most three states lose a few digits at most);
//! frequency responses 1e-10 relative per frequency (the round trip goes through
//! polynomial coefficients, whose evaluation near a lightly damped pole amplifies their
//! rounding; python-control asserts 5 decimals).

mod python_control;

use nomsens_lti::{Complex, ContinuousTf, ContinuousTfm, DMatrix, DiscreteTf, DiscreteTfm, Error};
use python_control::*;
use serde_json::Value;

/// `p` padded with leading zeros to `len` (descending powers).
fn left_padded(p: &[f64], len: usize) -> Vec<f64> {
    let mut out = vec![0.0; len.saturating_sub(p.len())];
    out.extend_from_slice(p);
    out
}

/// num/den normalised to a monic denominator, both padded to the denominator's length.
fn monic(num: &[f64], den: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let lead = den[0];
    let len = den.len().max(num.len());
    (
        left_padded(&num.iter().map(|c| c / lead).collect::<Vec<_>>(), len),
        left_padded(&den.iter().map(|c| c / lead).collect::<Vec<_>>(), len),
    )
}

fn coefficient_error(ours: &ContinuousTf, num: &[f64], den: &[f64]) -> f64 {
    let (a_num, a_den) = monic(ours.num(), ours.den());
    let (b_num, b_den) = monic(num, den);
    if a_den.len() != b_den.len() {
        return f64::INFINITY;
    }
    relative_error(&a_num, &b_num).max(relative_error(&a_den, &b_den))
}

fn check_ss2tf(case: &Value) {
    let what = what(case);
    let sys = continuous_ss(&case["system"]);
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    for i in 0..p {
        for j in 0..m {
            let tf = siso(&sys, i, j).to_tf().unwrap();
            let num = f64s(&case["literal_num"][i][j]);
            let den = f64s(&case["literal_den"][i][j]);
            let e = coefficient_error(&tf, &num, &den);
            assert!(
                e <= 1e-12,
                "{what} [{i}, {j}]: {:?}/{:?}, {e:e}",
                tf.num(),
                tf.den()
            );
        }
    }
    // The whole matrix at one frequency: D for the static systems, the elements otherwise.
    let h = sys.frequency_response(&[1.0]).unwrap();
    for i in 0..p {
        for j in 0..m {
            let num = f64s(&case["literal_num"][i][j]);
            let den = f64s(&case["literal_den"][i][j]);
            let expected = ContinuousTf::new(num, den).unwrap().freq_response(&[1.0])[0];
            let e = (h[0][(i, j)] - expected).norm() / expected.norm().max(1.0);
            assert!(e <= 1e-12, "{what} [{i}, {j}] at ω = 1: {e:e}");
        }
    }
}

fn check_round_trip(case: &Value) {
    let what = what(case);
    let sys = continuous_ss(&case["system"]);
    let omega = f64s(&case["omega"]);
    let full = sys.frequency_response(&omega).unwrap();
    let peer: Vec<DMatrix<Complex<f64>>> = case["peer_response"]
        .as_array()
        .unwrap()
        .iter()
        .map(complex_matrix)
        .collect();
    for (k, (ours, theirs)) in full.iter().zip(&peer).enumerate() {
        let e = relative_complex_error(ours, theirs);
        assert!(
            e <= 1e-10,
            "{what}: state-space response at ω = {} vs python-control, {e:e}",
            omega[k]
        );
    }
    let (p, m) = (sys.n_outputs(), sys.n_inputs());
    for i in 0..p {
        for j in 0..m {
            let element = siso(&sys, i, j);
            let tf = element.to_tf().unwrap();
            let back = tf.to_ss().unwrap();
            let peer_tf =
                ContinuousTf::new(f64s(&case["peer_num"][i][j]), f64s(&case["peer_den"][i][j]))
                    .unwrap();
            // python-control's element may cancel a different pole (slycot's tb04ad: the
            // static element −1.755 of random_1states_2in_3out comes back as −1.755s/s,
            // nomsens' as −1.755(s + 5.42)/(s + 5.42)); compared as responses always, as
            // coefficients when the denominators agree.
            let (_, ours_den) = monic(tf.num(), tf.den());
            let (_, peer_den) = monic(peer_tf.num(), peer_tf.den());
            if ours_den.len() == peer_den.len() && relative_error(&ours_den, &peer_den) <= 1e-10 {
                let e = coefficient_error(&tf, peer_tf.num(), peer_tf.den());
                assert!(
                    e <= 1e-10,
                    "{what} [{i}, {j}]: coefficients vs python-control, {e:e}"
                );
            }
            let reference: Vec<Complex<f64>> = full.iter().map(|h| h[(i, j)]).collect();
            for (name, response) in [
                ("transfer function", tf.freq_response(&omega)),
                (
                    "python-control's transfer function",
                    peer_tf.freq_response(&omega),
                ),
                ("round trip", back.freq_response(&omega).unwrap()),
            ] {
                for (k, (a, b)) in response.iter().zip(&reference).enumerate() {
                    let e = (a - b).norm() / b.norm().max(f64::MIN_POSITIVE);
                    assert!(
                        e <= 1e-10,
                        "{what} [{i}, {j}] {name} at ω = {}: {e:e}",
                        omega[k]
                    );
                }
            }
            if p == 1 && m == 1 {
                let states = case["peer_round_trip_states"].as_u64().unwrap() as usize;
                assert_eq!(
                    back.n_states(),
                    states,
                    "{what}: states after the round trip"
                );
            }
        }
    }
}

#[test]
fn python_control_conversion_cases() {
    let cases = cases(include_str!("data/python_control_conversions.json"));
    // 4 ss2tf cases; testConvert's 3 × 4 × 4 grid of random systems.
    assert_eq!(cases.len(), 4 + 48);
    for case in &cases {
        match case["kind"].as_str().unwrap() {
            "ss2tf" => check_ss2tf(case),
            "round_trip" => check_round_trip(case),
            other => panic!("{}: kind {other}", what(case)),
        }
    }
}

/// convert_test.py::TestConvert::testTf2ssStaticSiso and testTf2ssStaticMimo: a static
/// gain has no states and D = num/den.
#[test]
fn static_transfer_functions_have_no_states() {
    let siso = ContinuousTf::new(vec![23.0], vec![46.0])
        .unwrap()
        .to_ss()
        .unwrap();
    assert_eq!(siso.n_states(), 0);
    assert_eq!(siso.d()[(0, 0)], 0.5);
    // The 2 × 3 matrix, in discrete time (nomsens realises discrete transfer matrices).
    let num = [[23.0, 3.0, 5.0], [-1.0, 0.125, 101.3]];
    let den = [[46.0, 0.1, 80.0], [2.0, -0.1, 1.0]];
    let rows = (0..2)
        .map(|i| {
            (0..3)
                .map(|j| DiscreteTf::new(vec![num[i][j]], vec![den[i][j]], 1.0).unwrap())
                .collect()
        })
        .collect();
    let sys = DiscreteTfm::new(rows).unwrap().to_ss().unwrap();
    assert_eq!((sys.n_states(), sys.n_outputs(), sys.n_inputs()), (0, 2, 3));
    let expected = DMatrix::from_row_slice(2, 3, &[0.5, 30.0, 0.0625, -0.5, -1.25, 101.3]);
    // One division per entry, as python-control's: within one rounding.
    let e = (sys.d() - &expected).abs().max() / expected.abs().max();
    assert!(e <= f64::EPSILON, "D {}", sys.d());
}

/// convert_test.py::TestConvert::testTf2SsDuplicatePoles (gh-111): diag(1/s, 1/s) keeps
/// both integrators; here its ZOH image at T = 1, diag(z⁻¹/(1 − z⁻¹)), two poles at 1.
#[test]
fn duplicate_poles_are_both_realised() {
    let one_over_s = || ContinuousTf::new(vec![1.0], vec![1.0, 0.0]).unwrap();
    let zero = || ContinuousTf::new(vec![0.0], vec![1.0]).unwrap();
    let g =
        ContinuousTfm::new(vec![vec![one_over_s(), zero()], vec![zero(), one_over_s()]]).unwrap();
    let sys = g.zoh(1.0).unwrap().to_ss().unwrap();
    let poles = sys.poles().unwrap();
    assert_eq!(poles.len(), 2, "{poles:?}");
    for p in poles {
        assert!((p - Complex::new(1.0, 0.0)).norm() <= 1e-12, "{p}");
    }
}

/// convert_test.py::TestConvert::test_tf2ss_robustness (gh-240): [[0, 1/(s + 1)],
/// [1/(s + 4), 0]] and the same with 1/(1e-10 s² + s + 1), whose second pole is at
/// about −1e10. The realisation's poles are the transfer functions'; here the ZOH images
/// at T = 0.1, poles e^(pT), the stiff one at e^(−1e9) = 0.
#[test]
fn a_stiff_pole_is_realised() {
    for lead in [None, Some(1e-10)] {
        let slow_den = match lead {
            None => vec![1.0, 1.0],
            Some(eps) => vec![eps, 1.0, 1.0],
        };
        let zero = || ContinuousTf::new(vec![0.0], vec![1.0]).unwrap();
        let g = ContinuousTfm::new(vec![
            vec![
                zero(),
                ContinuousTf::new(vec![1.0], slow_den.clone()).unwrap(),
            ],
            vec![
                ContinuousTf::new(vec![1.0], vec![1.0, 4.0]).unwrap(),
                zero(),
            ],
        ])
        .unwrap();
        let sys = g.zoh(0.1).unwrap().to_ss().unwrap();
        let mut expected: Vec<Complex<f64>> = ContinuousTf::new(vec![1.0], slow_den)
            .unwrap()
            .poles()
            .unwrap()
            .into_iter()
            .chain([Complex::new(-4.0, 0.0)])
            .map(|p| (p * 0.1).exp())
            .collect();
        expected = sorted(expected);
        let poles = sorted(sys.poles().unwrap());
        assert_eq!(poles.len(), expected.len(), "lead {lead:?}: {poles:?}");
        // The stiff element's companion matrix times T has norm 1e9, and the matrix
        // exponential's rounding grows with it: its slow pole e^(−0.10000000001) =
        // 0.90483741802691 comes out 1.3e-9 high (scipy's cont2discrete: 1.4e-9 high, at
        // 0.9048374194586). 1e-8 there, 1e-12 for the well-scaled system.
        let tol = if lead.is_some() { 1e-8 } else { 1e-12 };
        for (a, b) in poles.iter().zip(&expected) {
            assert!((a - b).norm() <= tol, "lead {lead:?}: pole {a} vs {b}");
        }
    }
}

/// convert_test.py::TestConvert::testConvertMIMO (gh-120): a 1 × 3 transfer matrix with
/// an integrator, a double integrator and a biproper element is realised with 3 inputs
/// and 1 output; here its ZOH image at T = 0.01, whose realisation also keeps each
/// element's response.
#[test]
fn a_one_by_three_matrix_has_three_inputs_and_one_output() {
    let num = [
        vec![-235.0, 1.146e4],
        vec![-235.0, 1.146e4],
        vec![-235.0, 1.146e4, 0.0],
    ];
    let den = [
        vec![1.0, 48.78, 0.0],
        vec![1.0, 48.78, 0.0, 0.0],
        vec![0.008, 1.39, 48.78],
    ];
    let row: Vec<ContinuousTf> = (0..3)
        .map(|j| ContinuousTf::new(num[j].clone(), den[j].clone()).unwrap())
        .collect();
    let gd = ContinuousTfm::new(vec![row]).unwrap().zoh(0.01).unwrap();
    let sys = gd.to_ss().unwrap();
    assert_eq!((sys.b().ncols(), sys.c().nrows()), (3, 1));
    let omega = [0.1, 1.0, 10.0, 100.0];
    let h = sys.frequency_response(&omega).unwrap();
    for j in 0..3 {
        let element = gd.element(0, j).freq_response(&omega);
        for (k, expected) in element.iter().enumerate() {
            // At ωT = 1e-3 the double integrator's (1 − z⁻¹)² is 1e-6, and both
            // evaluations (the polynomials', the realisation's) lose that factor to
            // cancellation: 1e-8 relative (measured 6.3e-10).
            let e = (h[k][(0, j)] - expected).norm() / expected.norm();
            assert!(e <= 1e-8, "element {j} at ω = {}: {e:e}", omega[k]);
        }
    }
}

/// convert_test.py::TestConvert::test_tf2ss_nonproper: s/1 cannot be realised; with a
/// leading zero in the denominator nomsens refuses the transfer function itself (module
/// header: differs by design).
#[test]
fn improper_transfer_functions_are_errors() {
    let improper = ContinuousTf::new(vec![1.0, 0.0], vec![1.0]).unwrap();
    assert!(matches!(
        improper.to_ss(),
        Err(Error::Improper {
            num_degree: 1,
            den_degree: 0
        })
    ));
    assert!(matches!(
        ContinuousTf::new(vec![1.0, 0.0], vec![0.0, 1.0]),
        Err(Error::LeadingZero { field: "den" })
    ));
}

/// xferfcn_test.py::TestXferFcn::test_state_space_conversion_mimo: H = [h; s·h] with h =
/// (0.5s² + 0.1s + 0.2)/(s³ + 3.6s² + 6.3s + 2.3) (s·h biproper) survives tf → ss → tf
/// (element by element here), to 1e-12 in the coefficients.
#[test]
fn a_single_input_two_output_round_trip() {
    let den = vec![1.0, 3.6, 6.3, 2.3];
    for num in [vec![0.5, 0.1, 0.2], vec![0.5, 0.1, 0.2, 0.0]] {
        let h = ContinuousTf::new(num.clone(), den.clone()).unwrap();
        let back = h.to_ss().unwrap().to_tf().unwrap();
        let e = coefficient_error(&back, &num, &den);
        assert!(
            e <= 1e-12,
            "{num:?}: {:?}/{:?}, {e:e}",
            back.num(),
            back.den()
        );
    }
}
