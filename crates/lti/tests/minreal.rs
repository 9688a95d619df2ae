//! Minimal realisation: the order never increases, the impulse response is kept to 1e-10
//! (relative ℓ1 over the whole decay), and what is not needed goes.

mod common;

use common::*;
use nomsens_lti::{
    DMatrix, Discrete, DiscreteSs, DiscreteTf, Error, MINREAL_TOLERANCE, StateSpace,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The proptest seed (stored: the cases are the same on every run).
const SEED: u64 = 0x6d69_6e72;

/// Relative ℓ1 tolerance on the impulse responses before and after.
const IMPULSE_L1_RTOL: f64 = 1e-10;

/// Reduces `sys`, checks order and impulse response over `n_samples`, returns
/// (reduced order, relative ℓ1 error).
fn check(sys: &DiscreteSs, n_samples: usize) -> (usize, f64) {
    let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
    assert!(reduced.n_states() <= sys.n_states());
    assert_eq!(reduced.n_inputs(), sys.n_inputs());
    assert_eq!(reduced.n_outputs(), sys.n_outputs());
    let err = relative_l1_error(
        &impulse_matrix(&reduced, n_samples),
        &impulse_matrix(sys, n_samples),
    );
    assert!(err <= IMPULSE_L1_RTOL, "ℓ1 error {err:e}");
    (reduced.n_states(), err)
}

fn domain() -> Discrete {
    Discrete::new(1.0).unwrap()
}

#[test]
fn pole_zero_cancellation_goes() {
    // (1 − 0.5 z⁻¹)/((1 − 0.5 z⁻¹)(1 − 0.8 z⁻¹)) realised with both poles.
    let h = DiscreteTf::new(vec![0.0, 1.0, -0.5], vec![1.0, -1.3, 0.4], 1.0).unwrap();
    let sys = h.to_ss().unwrap();
    assert_eq!(sys.n_states(), 2);
    // Measured ℓ1 error 9e-16.
    let (order, _) = check(&sys, 300);
    assert_eq!(order, 1);
}

#[test]
fn unstable_uncontrollable_and_unobservable_modes_go() {
    // Modes 1.5 (uncontrollable), 0.5 (kept), 2.0 (unobservable): the staircase alone.
    let a = DMatrix::from_row_slice(3, 3, &[1.5, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 2.0]);
    let b = DMatrix::from_row_slice(3, 1, &[0.0, 1.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 3, &[1.0, 1.0, 0.0]);
    let sys = StateSpace::new(a, b, c, DMatrix::zeros(1, 1), domain()).unwrap();
    let (order, _) = check(&sys, 60);
    assert_eq!(order, 1);
    // An unstable mode that is needed stays.
    let a = DMatrix::from_row_slice(2, 2, &[1.5, 0.0, 0.0, 0.5]);
    let b = DMatrix::from_row_slice(2, 1, &[1.0, 1.0]);
    let c = DMatrix::from_row_slice(1, 2, &[1.0, 1.0]);
    let sys = StateSpace::new(a, b, c, DMatrix::zeros(1, 1), domain()).unwrap();
    let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
    assert_eq!(reduced, sys, "nothing to remove: the same matrices");
}

#[test]
fn a_system_minus_itself_is_its_direct_term() {
    let g = DiscreteTf::new(vec![0.0, 0.3, 0.1], vec![1.0, -1.2, 0.5], 1.0)
        .unwrap()
        .to_ss()
        .unwrap();
    // [G, −G] in parallel: A = diag(A, A), B = [B; B], C = [C, −C], D = 0.7.
    let n = g.n_states();
    let mut a = DMatrix::zeros(2 * n, 2 * n);
    a.view_mut((0, 0), (n, n)).copy_from(g.a());
    a.view_mut((n, n), (n, n)).copy_from(g.a());
    let mut b = DMatrix::zeros(2 * n, 1);
    b.view_mut((0, 0), (n, 1)).copy_from(g.b());
    b.view_mut((n, 0), (n, 1)).copy_from(g.b());
    let mut c = DMatrix::zeros(1, 2 * n);
    c.view_mut((0, 0), (1, n)).copy_from(g.c());
    c.view_mut((0, n), (1, n)).copy_from(&(-g.c()));
    let sys = StateSpace::new(a, b, c, DMatrix::from_element(1, 1, 0.7), domain()).unwrap();
    let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
    assert_eq!(reduced.n_states(), 0);
    assert_eq!(reduced.d()[(0, 0)], 0.7);
}

#[test]
fn realisations_of_the_columns_are_already_minimal_or_shrink() {
    // (table, T, samples to decay, compact order, minimal order); measured ℓ1 errors 0,
    // 0, 4e-14, 2e-15. Wood–Berry's compact realisation is minimal; the Shell's is not:
    // rows whose elements share a delay could share an output-side register (the Shell's
    // elements sharing a row and a time constant already share a block).
    for (table, ts, n_samples, compact, minimal) in [
        (wood_berry_table(), 1.0, 600, 14, 14),
        (wood_berry_table(), 4.0, 200, 7, 7),
        (shell_table(), 1.0, 2600, 90, 74),
        (shell_table(), 4.0, 700, 29, 25),
    ] {
        let sys = first_order_matrix(&table).zoh(ts).unwrap().to_ss().unwrap();
        assert_eq!(sys.n_states(), compact);
        let (order, _) = check(&sys, n_samples);
        assert_eq!(order, minimal);
    }
}

/// The DMC-like S0 of order 61 (a 60-tap FIR model closed under a first-order law, as
/// `crates/assess/tests/common/mod.rs::dmc_like_loop(60)` builds it): its truncated FIR
/// tail is 0.788⁶⁰ ≈ 6e-7 of the model, so it is not order 2 to 1e-10; the order found is
/// reported and the response kept. The paper's DMC S0 → order 2 is in
/// `crates/mpc/tests/minreal_s0.rs`.
#[test]
fn dmc_like_sensitivity_keeps_its_response() {
    let model =
        DiscreteTf::new(vec![0.0, 0.6432], vec![1.0, -(-15.0f64 / 63.1).exp()], 15.0).unwrap();
    let (a, b) = (-model.den()[1], model.num()[1]);
    let impulse = model.impulse(61);
    let domain = Discrete::new(15.0).unwrap();
    let n = 60;
    let shift = DMatrix::from_fn(n, n, |i, j| if i == j + 1 { 1.0 } else { 0.0 });
    let input = DMatrix::from_fn(n, 1, |i, _| if i == 0 { 1.0 } else { 0.0 });
    let taps = DMatrix::from_fn(1, n, |_, j| impulse[j + 1]);
    let fir = StateSpace::new(shift, input, taps, DMatrix::zeros(1, 1), domain).unwrap();
    let alpha = 0.8;
    let q = DiscreteTf::new(
        vec![(1.0 - alpha) / b, -(1.0 - alpha) * a / b],
        vec![1.0, -alpha],
        15.0,
    )
    .unwrap()
    .to_ss()
    .unwrap();
    let s0 = q.series(&fir).unwrap().one_minus().unwrap();
    assert_eq!(s0.n_states(), 61);
    // Measured: order 60 (one state exactly removable), ℓ1 error 3e-13; σ₂/σ₁ ≈ 1.1e-6.
    let (order, _) = check(&s0, 400);
    assert_eq!(order, 60);
    let sigma = s0.hankel_singular_values().unwrap();
    assert!(sigma[1] > 1e-7 * sigma[0], "{sigma:?}");
}

#[test]
fn bad_tolerance_and_unstable_gramians_are_errors() {
    let sys = DiscreteTf::new(vec![0.0, 1.0], vec![1.0, -1.5], 1.0)
        .unwrap()
        .to_ss()
        .unwrap();
    for tol in [-1.0, 1.0, f64::NAN] {
        assert!(matches!(
            sys.minreal(tol),
            Err(Error::InvalidTolerance { field: "tol", .. })
        ));
    }
    assert!(matches!(
        sys.hankel_singular_values(),
        Err(Error::NotStable { spectral_radius, .. }) if (spectral_radius - 1.5).abs() < 1e-12
    ));
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 64,
        rng_seed: RngSeed::Fixed(SEED),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// Random 2–4 × 2–4 transfer matrices, elements of order 1–3 with random delays: the
    /// minimal realisation of the compact one keeps every impulse response.
    #[test]
    fn minreal_keeps_the_impulse_response(g in random_matrix()) {
        let sys = g.zoh(1.0).unwrap().to_ss().unwrap();
        let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
        prop_assert!(reduced.n_states() <= sys.n_states());
        // Time constants up to 20 (up to triple poles): decayed below 1e-16 by 1500 samples.
        let err = relative_l1_error(&impulse_matrix(&reduced, 1500), &impulse_matrix(&sys, 1500));
        prop_assert!(err <= IMPULSE_L1_RTOL, "ℓ1 error {:e}, order {} → {}", err, sys.n_states(), reduced.n_states());
    }

    /// Random discrete matrices with direct feedthrough, FIR-like elements and zero
    /// elements (poles within ±0.9: decayed by 400 samples).
    #[test]
    fn minreal_keeps_the_impulse_response_of_discrete_matrices(h in random_discrete_matrix()) {
        let sys = h.to_ss().unwrap();
        let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
        prop_assert!(reduced.n_states() <= sys.n_states());
        let err = relative_l1_error(&impulse_matrix(&reduced, 400), &impulse_matrix(&sys, 400));
        prop_assert!(err <= IMPULSE_L1_RTOL, "ℓ1 error {:e}, order {} → {}", err, sys.n_states(), reduced.n_states());
    }
}

/// A pole within 1e-8 of the unit circle (as a DMC's redundant MV direction gives, here
/// 1 − 1e-13) takes the scaled route rather than 2⁵⁰ terms of Gramian series: it is kept
/// with its residue, and the modes the input or the output does not see go.
#[test]
fn a_pole_next_to_the_unit_circle_is_kept_and_the_rest_reduced() {
    let slow = 1.0 - 1e-13;
    // 1/(z − slow) + a pole at 0.5 cancelled by a zero at 0.5: order 3 before, 1 after.
    let a = DMatrix::from_row_slice(3, 3, &[slow, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.3]);
    let b = DMatrix::from_row_slice(3, 1, &[1.0, 1.0, 0.0]);
    let c = DMatrix::from_row_slice(1, 3, &[1.0, 0.0, 1.0]);
    let sys = StateSpace::new(a, b, c, DMatrix::zeros(1, 1), domain()).unwrap();
    let reduced = sys.minreal(MINREAL_TOLERANCE).unwrap();
    assert_eq!(reduced.n_states(), 1);
    let pole = reduced.a()[(0, 0)];
    assert!((pole - slow).abs() <= 1e-15, "pole {pole}");
    let gain = reduced.c()[(0, 0)] * reduced.b()[(0, 0)];
    assert!((gain - 1.0).abs() <= 1e-12, "residue {gain}");
}

/// A stable base transfer function (real poles and zeros in ±0.9, one to three of each,
/// gain 0.1–10, delay 0–3) and a near pair: a pole p in ±0.95 (real, or a complex pair
/// p, p̄ of modulus ≤ 0.95) with a zero δ·(cos θ, sin θ) from it, δ < 0.9·√tol.
fn base_with_near_pair() -> impl Strategy<Value = (DiscreteTf, DiscreteTf, f64)> {
    let roots = || proptest::collection::vec(-0.9..0.9f64, 1..=3);
    (
        roots(),
        roots(),
        0.1..10.0f64,
        0usize..=3,
        (-0.95..0.95f64, 0.0..0.6f64, any::<bool>()),
        (0.0..0.9f64, 0.0..std::f64::consts::TAU),
    )
        .prop_map(
            |(zeros, poles, gain, delay, (re, im, complex), (share, angle))| {
                let delta = share * MINREAL_TOLERANCE.sqrt();
                let poly = |roots: &[f64]| {
                    roots.iter().fold(vec![1.0], |acc, &r| {
                        let mut next = acc.clone();
                        next.push(0.0);
                        for (i, c) in acc.iter().enumerate() {
                            next[i + 1] -= r * c;
                        }
                        next
                    })
                };
                // Ascending powers of z⁻¹ are the descending powers of z of the same roots.
                let times_pair = |p: Vec<f64>, re: f64, im: f64| -> Vec<f64> {
                    let factor = if complex {
                        vec![1.0, -2.0 * re, re * re + im * im]
                    } else {
                        vec![1.0, -re]
                    };
                    let mut out = vec![0.0; p.len() + factor.len() - 1];
                    for (i, a) in p.iter().enumerate() {
                        for (j, b) in factor.iter().enumerate() {
                            out[i + j] += a * b;
                        }
                    }
                    out
                };
                let num0: Vec<f64> = poly(&zeros).iter().map(|c| c * gain).collect();
                let den0 = poly(&poles);
                let scale = 0.95 / (re * re + im * im).sqrt().max(0.95);
                let (pr, pi) = if complex {
                    (re * scale, im * scale)
                } else {
                    (re, 0.0)
                };
                let (zr, zi) = if complex {
                    (pr + delta * angle.cos(), pi + delta * angle.sin())
                } else {
                    (pr + delta * angle.cos().signum(), 0.0)
                };
                let base = DiscreteTf::new(num0.clone(), den0.clone(), 1.0)
                    .unwrap()
                    .with_delay(delay);
                let with_pair =
                    DiscreteTf::new(times_pair(num0, zr, zi), times_pair(den0, pr, pi), 1.0)
                        .unwrap()
                        .with_delay(delay);
                let radius = (pr * pr + pi * pi).sqrt();
                // Each factor (z − z₁)/(z − p) = 1 + (p − z₁)/(z − p) is within δ/(1 − |p|) of 1 in ℓ1.
                let factor = 1.0 + delta / (1.0 - radius);
                (
                    base,
                    with_pair,
                    if complex {
                        factor * factor - 1.0
                    } else {
                        factor - 1.0
                    },
                )
            },
        )
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 128,
        rng_seed: RngSeed::Fixed(SEED),
        failure_persistence: None,
        ..ProptestConfig::default()
    })]

    /// A zero within √tol of a pole cancels (a complex pair with its conjugate): the order
    /// drops by the pair's, and the impulse response moves by at most the pair's share of
    /// the base's ℓ1 norm: δ/(1 − |p|) for a real pair (H·(z − p − δ)/(z − p) − H =
    /// −δ·H/(z − p)), (1 + δ/(1 − |p|))² − 1 for a complex one; plus 1e-10 for the second
    /// step.
    #[test]
    fn a_zero_within_root_distance_of_a_pole_cancels((base, with_pair, share) in base_with_near_pair()) {
        let reduced = with_pair.minreal(MINREAL_TOLERANCE).unwrap();
        let pair = with_pair.den().len() - base.den().len();
        prop_assert!(reduced.order() + pair <= with_pair.order(), "order {} → {}", with_pair.order(), reduced.order());
        // Poles in ±0.95 and base poles in ±0.9, up to double: decayed below 1e-16 by 1500.
        let h = with_pair.impulse(1500);
        let r = reduced.impulse(1500);
        let norm: f64 = base.impulse(1500).iter().map(|v| v.abs()).sum();
        let err: f64 = h.iter().zip(&r).map(|(a, b)| (a - b).abs()).sum();
        prop_assert!(err <= share * norm * (1.0 + 1e-6) + 1e-10 * norm, "ℓ1 error {:e}, bound {:e}", err, share * norm);
    }
}
