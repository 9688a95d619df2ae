//! Transfer matrices: construction and its errors, ZOH element by element against the
//! closed form, the compact realisation against element-wise simulation, d2c.
//!
//! # The closed form (modified z-transform)
//! For G(s) = K e^(−θs)/(τs + 1) at sample time T, write θ = (d + f)·T with d whole and
//! 0 ≤ f < 1, and a = e^(−T/τ). Over one sample the input is u(k − d − 1) for the first
//! f·T seconds and u(k − d) for the remaining (1 − f)·T, so
//! x(k+1) = a·x(k) + K(1 − a^(1−f))·u(k − d) + K(a^(1−f) − a)·u(k − d − 1), y = x, i.e.
//! H(z) = z^(−(d+1))·K[(1 − a^(1−f)) + (a^(1−f) − a)·z⁻¹]/(1 − a z⁻¹)
//! (for f = 0 the second coefficient vanishes: K(1 − a)·z^(−(d+1))/(1 − a z⁻¹)).

mod common;

use common::*;
use nomsens_lti::{ContinuousTf, ContinuousTfm, DMatrix, DiscreteTf, DiscreteTfm, Error};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The proptest seed (stored: the cases are the same on every run).
const SEED: u64 = 0x7466_6d31;

/// Tolerance of every coefficient against the closed form, relative to K.
const CLOSED_FORM_RTOL: f64 = 1e-12;
/// Tolerance of the realisation's responses against element-wise simulation (first-order
/// elements: both sides round alike, measured below 4e-15).
const RESPONSE_RTOL: f64 = 1e-12;
/// The same for random elements up to order 3 with poles up to e^(−1/20): a triple pole
/// near 0.95 amplifies the rounding of both sides (which sum in different orders); the
/// largest difference measured over the 64 cases is about 1.2e-12.
const RANDOM_RESPONSE_RTOL: f64 = 1e-10;

/// The closed form above: (delay, numerator, denominator).
fn closed_form(k: f64, tau: f64, theta: f64, ts: f64) -> (usize, Vec<f64>, Vec<f64>) {
    let q = theta / ts;
    let (d, f) = if (q - q.round()).abs() <= 1e-9 * q.max(1.0) {
        (q.round(), 0.0)
    } else {
        (q.floor(), q - q.floor())
    };
    let a = (-ts / tau).exp();
    let a_late = (-(1.0 - f) * ts / tau).exp();
    let num = if f == 0.0 {
        vec![k * (1.0 - a)]
    } else {
        vec![k * (1.0 - a_late), k * (a_late - a)]
    };
    (d as usize + 1, num, vec![1.0, -a])
}

fn check_zoh_against_closed_form(table: &FirstOrderTable, ts: f64) -> f64 {
    let h = first_order_matrix(table).zoh(ts).unwrap();
    let mut worst = 0.0f64;
    for (i, row) in table.iter().enumerate() {
        for (j, &(k, tau, theta)) in row.iter().enumerate() {
            let e = h.element(i, j);
            let (delay, num, den) = closed_form(k, tau, theta, ts);
            assert_eq!(e.delay(), delay, "({i}, {j}) at {ts}");
            assert_eq!(e.num().len(), num.len(), "({i}, {j}) at {ts}");
            assert_eq!(e.den().len(), 2, "({i}, {j}) at {ts}");
            for (x, y) in e.num().iter().zip(&num).chain(e.den().iter().zip(&den)) {
                worst = worst.max((x - y).abs() / k.abs());
            }
        }
    }
    assert!(
        worst <= CLOSED_FORM_RTOL,
        "closed form error {worst:e} at {ts}"
    );
    worst
}

#[test]
fn zoh_matches_the_modified_z_transform() {
    // Measured: at most 1e-16 of K (a few ulp) at every sample time.
    for ts in [1.0, 4.0, 0.7] {
        check_zoh_against_closed_form(&wood_berry_table(), ts);
        check_zoh_against_closed_form(&shell_table(), ts);
    }
}

/// Realisation against element-wise simulation, step and impulse, and the DC gains.
fn check_realisation(table: &FirstOrderTable, ts: f64, n_samples: usize) -> (usize, f64) {
    let h = first_order_matrix(table).zoh(ts).unwrap();
    let sys = h.to_ss().unwrap();
    assert_eq!(sys.n_outputs(), table.len());
    assert_eq!(sys.n_inputs(), table[0].len());
    let mut worst = 0.0f64;
    for j in 0..h.n_inputs() {
        for step in [false, true] {
            let ours = ss_response(&sys, j, n_samples, step);
            let reference = tfm_response(&h, j, n_samples, step);
            worst = worst.max(relative_max_error(&ours, &reference));
        }
    }
    assert!(
        worst <= RESPONSE_RTOL,
        "realisation error {worst:e} at {ts}"
    );
    // DC gain: the matrix's is K to rounding; the realisation's C(I − A)⁻¹B + D too.
    let k = DMatrix::from_fn(table.len(), table[0].len(), |i, j| table[i][j].0);
    let dc = h.dc_gain();
    let n = sys.n_states();
    let x = (DMatrix::<f64>::identity(n, n) - sys.a())
        .lu()
        .solve(sys.b())
        .unwrap();
    let dc_ss = sys.c() * x + sys.d();
    for i in 0..k.nrows() {
        for j in 0..k.ncols() {
            let kij = k[(i, j)];
            assert!((dc[(i, j)] - kij).abs() <= 1e-13 * kij.abs(), "{dc} vs {k}");
            assert!(
                (dc_ss[(i, j)] - kij).abs() <= 1e-11 * kij.abs(),
                "{dc_ss} vs {k}"
            );
        }
    }
    (n, worst)
}

#[test]
fn wood_berry_realisation() {
    let mut orders = Vec::new();
    for (ts, n_samples) in [(1.0, 400), (4.0, 120), (0.7, 600)] {
        // Measured: at most 2.2e-15 (0 at T = 1).
        let (order, _) = check_realisation(&wood_berry_table(), ts, n_samples);
        orders.push(order);
    }
    // Σ_j max_i ⌈θ_ij/T⌉ + one state per element (see `shell_realisation`).
    assert_eq!(orders, vec![7 + 3 + 4, 2 + 1 + 4, 10 + 5 + 4]);
}

#[test]
fn shell_realisation() {
    let mut orders = Vec::new();
    for (ts, n_samples) in [(1.0, 800), (4.0, 200), (0.7, 1000)] {
        // Measured: at most 3.7e-15.
        let (order, _) = check_realisation(&shell_table(), ts, n_samples);
        orders.push(order);
    }
    // Element (i, j) reads its column's register at tap ⌈θ_ij/T⌉ (the hold's sample of
    // delay is free inside a first-order element), so the order is Σ_j max_i ⌈θ_ij/T⌉ plus
    // one state per block of a row's elements that share a denominator: 27 + 28 + 27,
    // 7 + 7 + 7 and 39 + 40 + 39, plus 8 (two elements of one row share a time constant).
    // `tests/minreal.rs` finds 74 and 25 at 1 and 4 min: rows whose elements share delays
    // (row y1: 27, 28, 27) could share a register on the output side instead.
    assert_eq!(orders, vec![82 + 8, 21 + 8, 118 + 8]);
}

#[test]
fn siso_is_the_one_by_one_case() {
    let g = ContinuousTf::new(vec![3.04], vec![63.1, 1.0])
        .unwrap()
        .with_dead_time(20.0)
        .unwrap();
    let gd = g.zoh(15.0).unwrap();
    let m = ContinuousTfm::try_from(g.clone()).unwrap();
    assert_eq!(m.shape(), (1, 1));
    assert_eq!(m.element(0, 0), &g);
    let md = m.zoh(15.0).unwrap();
    assert_eq!(md.element(0, 0), &gd);
    assert_eq!(DiscreteTfm::from(gd.clone()), md);
    // The realisation of the 1 × 1 matrix has the SISO response.
    let sys = md.to_ss().unwrap();
    let ours = ss_response(&sys, 0, 100, true);
    let siso = gd.step(100);
    let reference = DMatrix::from_column_slice(100, 1, &siso);
    assert!(relative_max_error(&ours, &reference) <= RESPONSE_RTOL);
    assert_eq!(sys.n_states(), 3);
}

#[test]
fn d2c_inverts_the_zoh_elementwise() {
    for ts in [1.0, 4.0, 0.7] {
        for table in [wood_berry_table(), shell_table()] {
            let g = first_order_matrix(&table);
            let back = g.zoh(ts).unwrap().d2c().unwrap();
            assert_eq!(back.shape(), g.shape());
            for (i, row) in table.iter().enumerate() {
                for (j, &(k, tau, theta)) in row.iter().enumerate() {
                    let e = back.element(i, j);
                    let (num, den) = (e.num(), e.den());
                    assert_eq!(num.len(), 1, "({i}, {j}) at {ts}: {e:?}");
                    assert_eq!(den.len(), 2, "({i}, {j}) at {ts}: {e:?}");
                    let (k_back, tau_back) = (num[0] / den[1], den[0] / den[1]);
                    assert!((k_back - k).abs() <= 1e-8 * k.abs(), "K at {ts}: {e:?}");
                    assert!((tau_back - tau).abs() <= 1e-8 * tau, "τ at {ts}: {e:?}");
                    assert!(
                        (e.dead_time() - theta).abs() <= 1e-8 * ts,
                        "θ at {ts}: {e:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn d2c_second_order_and_refusals() {
    // Two real poles and a zero, dead time 2.5 at T = 1.
    let g = ContinuousTf::new(vec![2.0, 1.0], vec![6.0, 5.0, 1.0])
        .unwrap()
        .with_dead_time(2.5)
        .unwrap();
    let back = g.zoh(1.0).unwrap().d2c().unwrap();
    let lead = back.den()[0];
    let scaled: Vec<f64> = back.den().iter().map(|c| c / lead * 6.0).collect();
    for (x, y) in scaled.iter().zip(g.den()) {
        assert!((x - y).abs() <= 1e-8, "{back:?}");
    }
    assert!((back.dead_time() - 2.5).abs() <= 1e-8, "{back:?}");
    // An integrator with a lag, 1/(s(2s + 1)), dead time 0.3 at T = 1.
    let g = ContinuousTf::new(vec![1.0], vec![2.0, 1.0, 0.0])
        .unwrap()
        .with_dead_time(0.3)
        .unwrap();
    let back = g.zoh(1.0).unwrap().d2c().unwrap();
    let lead = back.den()[0];
    assert!((back.den()[1] / lead - 0.5).abs() <= 1e-8, "{back:?}");
    assert!((back.den()[2] / lead).abs() <= 1e-8, "{back:?}");
    assert!(
        (back.num().last().unwrap() / lead - 0.5).abs() <= 1e-8,
        "{back:?}"
    );
    assert!((back.dead_time() - 0.3).abs() <= 1e-8, "{back:?}");
    // A pole on the negative real axis has no real logarithm.
    let h = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, 0.5], 1.0).unwrap();
    assert!(matches!(
        h.d2c(),
        Err(Error::NoContinuousEquivalent { value, .. }) if value == -0.5
    ));
    // A numerator longer than the denominator: poles at z = 0.
    let fir = DiscreteTf::new(vec![1.0, 0.5, 0.25], vec![1.0, -0.5], 1.0).unwrap();
    assert!(matches!(
        fir.d2c(),
        Err(Error::NoContinuousEquivalent { .. })
    ));
    // In a matrix the refusal names the element.
    let m = DiscreteTfm::new(vec![vec![
        DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -0.5], 1.0).unwrap(),
        h,
    ]])
    .unwrap();
    match m.d2c() {
        Err(Error::InvalidElement {
            row: 0,
            column: 1,
            source,
        }) => {
            assert!(matches!(*source, Error::NoContinuousEquivalent { .. }))
        }
        other => panic!("{other:?}"),
    }
}

/// Asserts that `result` is `InvalidElement` at (row, column) and hands over the source.
fn element_error<T: std::fmt::Debug>(result: Result<T, Error>, row: usize, column: usize) -> Error {
    match result {
        Err(Error::InvalidElement {
            row: r,
            column: c,
            source,
        }) if (r, c) == (row, column) => {
            let message = Error::InvalidElement {
                row,
                column,
                source: source.clone(),
            }
            .to_string();
            assert!(message.contains(&format!("({row}, {column})")), "{message}");
            *source
        }
        other => panic!("expected InvalidElement at ({row}, {column}), got {other:?}"),
    }
}

#[test]
fn bad_input_is_a_typed_error_naming_the_element() {
    let ok = || (vec![1.0], vec![1.0, 1.0], 0.0);
    // Ragged.
    assert_eq!(
        ContinuousTfm::from_parts(vec![vec![ok(), ok()], vec![ok()]]),
        Err(Error::RaggedTransferMatrix {
            row: 1,
            expected: 2,
            found: 1
        })
    );
    assert_eq!(
        DiscreteTfm::from_parts(vec![vec![(vec![1.0], vec![1.0], 0)], vec![]], 1.0),
        Err(Error::RaggedTransferMatrix {
            row: 1,
            expected: 1,
            found: 0
        })
    );
    // Empty.
    assert_eq!(
        ContinuousTfm::new(vec![]),
        Err(Error::EmptyTransferMatrix {
            n_outputs: 0,
            n_inputs: 0
        })
    );
    assert_eq!(
        ContinuousTfm::new(vec![vec![]]),
        Err(Error::EmptyTransferMatrix {
            n_outputs: 1,
            n_inputs: 0
        })
    );
    // Zero denominator.
    let source = element_error(
        ContinuousTfm::from_parts(vec![
            vec![ok(), ok()],
            vec![ok(), (vec![1.0], vec![0.0, 0.0], 0.0)],
        ]),
        1,
        1,
    );
    assert_eq!(source, Error::ZeroPolynomial { field: "den" });
    let source = element_error(
        DiscreteTfm::from_parts(
            vec![vec![(vec![1.0], vec![0.0], 0), (vec![1.0], vec![1.0], 0)]],
            1.0,
        ),
        0,
        0,
    );
    assert_eq!(source, Error::ZeroPolynomial { field: "den" });
    // Improper element.
    let source = element_error(
        ContinuousTfm::from_parts(vec![
            vec![ok()],
            vec![(vec![1.0, 0.0, 0.0], vec![1.0, 1.0], 0.0)],
        ]),
        1,
        0,
    );
    assert_eq!(
        source,
        Error::Improper {
            num_degree: 2,
            den_degree: 1
        }
    );
    // Negative and NaN dead time.
    let source = element_error(
        ContinuousTfm::from_parts(vec![vec![ok(), (vec![1.0], vec![1.0, 1.0], -1.0)]]),
        0,
        1,
    );
    assert_eq!(source, Error::InvalidDeadTime { value: -1.0 });
    let source = element_error(
        ContinuousTfm::from_parts(vec![vec![ok(), (vec![1.0], vec![1.0, 1.0], f64::NAN)]]),
        0,
        1,
    );
    assert!(matches!(source, Error::InvalidDeadTime { value } if value.is_nan()));
    // Non-finite coefficient.
    let source = element_error(
        ContinuousTfm::from_parts(vec![vec![(vec![f64::INFINITY], vec![1.0, 1.0], 0.0)]]),
        0,
        0,
    );
    assert!(matches!(
        source,
        Error::NonFinite {
            field: "num",
            index: 0,
            ..
        }
    ));
    // Sample times that differ.
    let source = element_error(
        DiscreteTfm::new(vec![vec![
            DiscreteTf::gain(1.0, 1.0).unwrap(),
            DiscreteTf::gain(1.0, 2.0).unwrap(),
        ]]),
        0,
        1,
    );
    assert_eq!(
        source,
        Error::SampleTimeMismatch {
            left: 1.0,
            right: 2.0
        }
    );
    // A ZOH failure names its element too (a sample time far too short for τ = 1e20).
    let g = ContinuousTfm::from_parts(vec![vec![ok(), (vec![1.0], vec![1e20, 1.0], 0.0)]]).unwrap();
    assert!(matches!(
        element_error(g.zoh(1e-10), 0, 1),
        Error::SampleTimeTooShort { .. }
    ));
    assert_eq!(g.zoh(-1.0), Err(Error::InvalidSampleTime { value: -1.0 }));
}

/// Random elements as in `common::element`, with time constants τ₁ < τ₂ < τ₃ at least a
/// ratio 1.5 apart.
fn separated_matrix() -> impl Strategy<Value = ContinuousTfm> {
    let element = (
        0.5f64..4.0,
        prop::collection::vec(1.5f64..3.0, 0..=2),
        prop::collection::vec(-2.0f64..2.0, 1..=3),
        0.0f64..8.0,
    )
        .prop_map(|(tau0, ratios, num, theta)| {
            let mut tau = tau0;
            let mut den = vec![tau, 1.0];
            for r in &ratios {
                tau *= r;
                den = nomsens_lti::poly::mul(&den, &[tau, 1.0]);
            }
            let mut num = num;
            num.truncate(ratios.len() + 1);
            (num, den, theta)
        });
    (2usize..=3, 2usize..=3)
        .prop_flat_map(move |(p, m)| {
            prop::collection::vec(prop::collection::vec(element.clone(), m), p)
        })
        .prop_map(|rows| ContinuousTfm::from_parts(rows).unwrap())
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(SEED),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    #[test]
    fn realisation_matches_elementwise_simulation(g in random_matrix()) {
        let h = g.zoh(1.0).unwrap();
        let sys = h.to_ss().unwrap();
        for j in 0..h.n_inputs() {
            for step in [false, true] {
                let ours = ss_response(&sys, j, 200, step);
                let reference = tfm_response(&h, j, 200, step);
                let err = relative_max_error(&ours, &reference);
                prop_assert!(err <= RANDOM_RESPONSE_RTOL, "error {:e}", err);
            }
        }
    }

    #[test]
    fn realisation_of_any_discrete_matrix(h in random_discrete_matrix()) {
        let sys = h.to_ss().unwrap();
        for j in 0..h.n_inputs() {
            for step in [false, true] {
                let ours = ss_response(&sys, j, 60, step);
                let reference = tfm_response(&h, j, 60, step);
                let err = relative_max_error(&ours, &reference);
                prop_assert!(err <= RANDOM_RESPONSE_RTOL, "error {:e}", err);
            }
        }
    }

    /// d2c inverts the ZOH on random matrices with well separated poles (time constants
    /// at least 1.5 apart in ratio: a pole of multiplicity r is defective, and its
    /// logarithm, like its roots, is accurate only to about ε^(1/r)): the same dead time
    /// (fractional ones included) and, discretised again, the same coefficients.
    #[test]
    fn d2c_inverts_random_matrices(g in separated_matrix()) {
        let h = g.zoh(1.0).unwrap();
        let back = h.d2c().unwrap();
        for (index, (original, recovered)) in g.elements().iter().zip(back.elements()).enumerate() {
            let again = recovered.zoh(1.0).unwrap();
            let (x, y) = (again.delayed_num().unwrap(), h.elements()[index].delayed_num().unwrap());
            let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            prop_assert_eq!(x.len(), y.len());
            for (a, b) in x.iter().zip(&y) {
                prop_assert!((a - b).abs() <= 1e-9 * scale, "{:?} vs {:?}", x, y);
            }
            // The dead time is unique only up to the choice d2c documents: several strictly
            // proper forms can sample alike, and the minimum-phase one is returned.
            let minimum_phase = original
                .zeros()
                .unwrap()
                .iter()
                .all(|z| z.re <= 1e-9 * (1.0 + z.norm()));
            if original.num().iter().any(|&c| c != 0.0) && minimum_phase {
                prop_assert!(
                    (recovered.dead_time() - original.dead_time()).abs() <= 1e-8,
                    "{:?} from {:?}", recovered, original
                );
            }
        }
    }
}

/// `compact_ss` of an FIR transfer matrix (the impulse responses of first-order-plus-
/// dead-time elements over 300 samples, as a DMC's step-response table holds them): each
/// row's impulse response within the tolerance (ℓ1, relative, summed over the row's
/// inputs) of the FIRs'. With time constants up to 12 samples the FIRs have settled to
/// 1e-10 by their end, and a few states per element remain, not the 300 of each FIR; with
/// one of 30 samples (the FIR cut where the response is still 4e-5 of its size) the cut
/// itself needs its states, and they are kept.
#[test]
fn the_compact_realisation_of_an_fir_matrix_keeps_its_impulse_responses() {
    let fopdt = |k: f64, tau: f64, dead: f64| {
        ContinuousTf::new(vec![k], vec![tau, 1.0])
            .unwrap()
            .with_dead_time(dead)
            .unwrap()
            .zoh(1.0)
            .unwrap()
    };
    let n = 300;
    let fir = |g: DiscreteTf| {
        let h = g.impulse(n + 1);
        DiscreteTf::new(h[1..].to_vec(), vec![1.0], 1.0)
            .unwrap()
            .with_delay(1)
    };
    let tol = 1e-9;
    for (slowest, most_states) in [(12.0, 40), (30.0, 900)] {
        let elements = [
            [
                fopdt(2.0, 12.0, 1.0),
                fopdt(-1.5, slowest, 4.0),
                fopdt(0.7, 5.0, 0.0),
            ],
            [
                fopdt(0.4, 8.0, 2.0),
                fopdt(1.1, 10.0, 0.0),
                fopdt(0.0, 1.0, 0.0),
            ],
        ];
        let rows: Vec<Vec<DiscreteTf>> = elements
            .iter()
            .map(|row| row.iter().cloned().map(fir).collect())
            .collect();
        let tfm = DiscreteTfm::new(rows).unwrap();
        let compact = tfm.compact_ss(tol).unwrap();
        assert!(
            compact.n_states() <= most_states,
            "τ {slowest}: {} states",
            compact.n_states()
        );
        let length = 2 * n;
        for i in 0..2 {
            let (mut error, mut size) = (0.0, 0.0);
            for j in 0..3 {
                let mut pulse = DMatrix::zeros(length, 3);
                pulse[(0, j)] = 1.0;
                let got = compact
                    .simulate_mimo(&pulse, &vec![0.0; compact.n_states()])
                    .unwrap();
                let want = tfm.element(i, j).impulse(length);
                for k in 0..length {
                    error += (got[(k, i)] - want[k]).abs();
                    size += want[k].abs();
                }
            }
            assert!(
                error <= 1.01 * tol * size,
                "τ {slowest}, row {i}: ℓ1 error {error} of {size}"
            );
        }
    }
}
