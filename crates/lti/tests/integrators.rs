//! Integrators of a discrete transfer function: `poles_at_one` counts the poles at z = 1
//! (the ZOH of 1/s^k has k), and `rate` divides one out: the rate's step response is the
//! system's impulse response (to 1e-12 of its size), for pure and lagged integrators with
//! delays; a system with none or two has no rate.

use nomsens_lti::{ContinuousTf, DiscreteTf};
use proptest::prelude::*;

proptest! {
    #[test]
    fn the_rate_steps_as_the_system_pulses(
        gain in 0.01f64..5.0,
        tau in 0.5f64..40.0,
        dead in 0usize..4,
        ts in 0.2f64..5.0,
    ) {
        let level = ContinuousTf::new(vec![gain], vec![tau, 1.0, 0.0])
            .unwrap()
            .zoh(ts)
            .unwrap()
            .with_delay(dead);
        prop_assert_eq!(level.poles_at_one(), 1);
        let rate = level.rate().unwrap();
        prop_assert_eq!(rate.poles_at_one(), 0);
        prop_assert_eq!(rate.delay(), level.delay());
        let n = 200;
        let (impulse, step) = (level.impulse(n), rate.step(n));
        let scale = impulse.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
        for k in 0..n {
            prop_assert!((impulse[k] - step[k]).abs() <= 1e-12 * scale, "{k}: {} {}", impulse[k], step[k]);
        }
        // The rate settles to the integrator's gain per sample.
        prop_assert!((rate.dc_gain() - gain * ts).abs() <= 1e-9 * gain * ts);
    }
}

#[test]
fn only_one_integrator_has_a_rate() {
    let lag = DiscreteTf::new(vec![0.0, 0.3], vec![1.0, -0.7], 1.0).unwrap();
    assert_eq!(lag.poles_at_one(), 0);
    assert!(lag.rate().is_none());
    let double = DiscreteTf::new(vec![0.0, 0.1], vec![1.0, -2.0, 1.0], 1.0).unwrap();
    assert_eq!(double.poles_at_one(), 2);
    assert!(double.rate().is_none());
    let integrator = DiscreteTf::new(vec![0.0, 0.5], vec![2.0, -2.0], 1.0).unwrap();
    assert_eq!(integrator.rate().unwrap().den(), &[1.0]);
}

/// The compact realisation of a transfer matrix with an integrating row (a level fed by
/// two FIR-like channels beside a settling row, as a DMC's table of a level gives): its
/// step responses are the exact ones over 400 samples, the ramp included, to 1e-6 of
/// their size, and the level's row holds one integrator, not one per element.
#[test]
fn the_compact_realisation_keeps_a_levels_ramp() {
    let fir = |c: &[f64]| DiscreteTf::new(c.to_vec(), vec![1.0], 1.0).unwrap();
    let integrating = |c: &[f64]| DiscreteTf::new(c.to_vec(), vec![1.0, -1.0], 1.0).unwrap();
    let level_in: Vec<f64> = (0..40)
        .map(|k| {
            if k == 0 {
                0.0
            } else {
                0.02 * 0.9f64.powi(k - 1)
            }
        })
        .collect();
    let level_out: Vec<f64> = (0..30)
        .map(|k| {
            if k < 3 {
                0.0
            } else {
                -0.015 * 0.8f64.powi(k - 3)
            }
        })
        .collect();
    let tfm = nomsens_lti::DiscreteTfm::new(vec![
        vec![integrating(&level_in), integrating(&level_out)],
        vec![fir(&[0.0, 0.3, 0.2, 0.1]), fir(&[0.0, 0.0, 0.5, 0.25])],
    ])
    .unwrap();
    let compact = tfm.compact_ss(1e-9).unwrap();
    let n = 400;
    for j in 0..2 {
        let mut u = nalgebra::DMatrix::zeros(n, 2);
        u.column_mut(j).fill(1.0);
        let y = compact
            .simulate_mimo(&u, &vec![0.0; compact.n_states()])
            .unwrap();
        for i in 0..2 {
            let exact = tfm.element(i, j).step(n);
            let scale = exact.iter().fold(1e-300f64, |m, v| m.max(v.abs()));
            for k in 0..n {
                assert!(
                    (y[(k, i)] - exact[k]).abs() <= 1e-6 * scale,
                    "({i}, {j}) at {k}: {} {}",
                    y[(k, i)],
                    exact[k]
                );
            }
        }
    }
    let at_one = compact
        .poles()
        .unwrap()
        .iter()
        .filter(|p| (p.re - 1.0).abs() < 1e-9 && p.im.abs() < 1e-9)
        .count();
    assert_eq!(at_one, 1);
}
