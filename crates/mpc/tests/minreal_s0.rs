//! `nomsens_lti::StateSpace::minreal` on the paper's DMC S0: the full realisation (plant
//! and controller states, order N + 1 = 61 at N = 60) closed here from
//! `MimoDmc::truncated_linear_controller`, reduced by balanced truncation, and the nominal
//! loop's low-order S0 against it.

mod common;

use common::{model1, paper_config};
use nomsens_lti::{DMatrix, DiscreteSs, MINREAL_TOLERANCE, StateSpace};
use nomsens_mpc::{
    DmcConfig, LinearController, MimoDmc, ModelHorizon, NominalLoop, WeightConvention,
};

/// The move suppression of the case the brief names (the paper's calibrated slow tuning in
/// the linear convention).
const MOVE_SUPPRESSION: f64 = 15778.794187655858;

/// S0 (v → y) of `plant` under the controller with r = 0: y = C_p x_p + v,
/// u = c·x_c + d_y·y.
fn closed_sensitivity(plant: &DiscreteSs, controller: &LinearController) -> DiscreteSs {
    let (np, nc) = (plant.n_states(), controller.n_states());
    let (ap, bp, cp) = (plant.a(), plant.b(), plant.c());
    let (ac, cc) = (controller.a(), controller.c());
    let by = controller.b_y().column(0).into_owned();
    let dy = controller.d_y()[(0, 0)];
    let n = np + nc;
    let mut a = DMatrix::zeros(n, n);
    a.view_mut((0, 0), (np, np)).copy_from(&(ap + bp * cp * dy));
    a.view_mut((0, np), (np, nc)).copy_from(&(bp * cc));
    a.view_mut((np, 0), (nc, np)).copy_from(&(&by * cp));
    a.view_mut((np, np), (nc, nc)).copy_from(ac);
    let mut b = DMatrix::zeros(n, 1);
    b.view_mut((0, 0), (np, 1)).copy_from(&(bp * dy));
    b.view_mut((np, 0), (nc, 1)).copy_from(&by);
    let mut c = DMatrix::zeros(1, n);
    c.view_mut((0, 0), (1, np)).copy_from(cp);
    StateSpace::new(a, b, c, DMatrix::from_element(1, 1, 1.0), plant.domain()).unwrap()
}

fn relative_l1(a: &[f64], b: &[f64]) -> f64 {
    let diff: f64 = a.iter().zip(b).map(|(x, y)| (x - y).abs()).sum();
    diff / b.iter().map(|y| y.abs()).sum::<f64>()
}

/// S0 of the paper's loop (P = 32, M = 8, q = 550, the given λ, linear convention) at the
/// model horizon `horizon`, full order, with the nominal loop.
fn paper_s0(horizon: ModelHorizon, settling_tolerance: f64) -> (DiscreteSs, NominalLoop) {
    let config = DmcConfig {
        model_horizon: horizon,
        settling_tolerance,
        ..paper_config(MOVE_SUPPRESSION, WeightConvention::Linear)
    };
    let dmc = MimoDmc::siso(config, &model1()).unwrap();
    let plant = model1().to_ss().unwrap();
    let s0 = closed_sensitivity(&plant, &dmc.truncated_linear_controller().unwrap());
    assert_eq!(s0.n_states(), dmc.model_horizon() + 1);
    (s0, dmc.nominal_loop().unwrap())
}

/// Reduces with `tol`; returns (order, ℓ1 error against the full S0, against the loop's).
fn reduce(s0: &DiscreteSs, loop_s0: &DiscreteSs, tol: f64) -> (usize, f64, f64) {
    let reduced = s0.minreal(tol).unwrap();
    assert!(reduced.n_states() <= s0.n_states());
    let n_samples = 4000;
    let ours = reduced.impulse(n_samples).unwrap();
    let full = s0.impulse(n_samples).unwrap();
    let theirs = loop_s0.impulse(n_samples).unwrap();
    (
        reduced.n_states(),
        relative_l1(&ours, &full),
        relative_l1(&ours, &theirs),
    )
}

/// A step model settled to 1e-12 (N = 117): the S0 of order 118 is order two to 1e-10
/// (its third Hankel singular value is 1e-12 of the first), and so is the nominal loop's.
#[test]
fn settled_paper_dmc_s0_reduces_to_order_two() {
    let (s0, nominal) = paper_s0(ModelHorizon::Settled, 1e-12);
    let loop_s0 = nominal.output_sensitivity();
    let (order, err_full, err_loop) = reduce(&s0, loop_s0, MINREAL_TOLERANCE);
    assert_eq!(order, 2);
    assert_eq!(loop_s0.n_states(), 2);
    assert!(
        err_full <= 1e-10 && err_loop <= 1e-10,
        "{err_full:e} {err_loop:e}"
    );
}

/// N = 60, the order-61 S0: the truncated step model (0.788⁶⁰ ≈ 6e-7 of its gain) leaves
/// Hankel singular values near 7e-7·σ_max, so no order-two realisation is within 1e-10 and
/// at the default tolerance minreal keeps what it must; at tol = 1e-5 it is order two, with
/// an error of that size. The nominal loop's S0 is of order two too, at the distance from
/// the full S0 that the loop states.
#[test]
fn paper_dmc_s0_at_sixty_coefficients() {
    let (s0, nominal) = paper_s0(ModelHorizon::Fixed(60), 1e-6);
    assert_eq!(s0.n_states(), 61);
    let sigma = s0.hankel_singular_values().unwrap();
    assert!(sigma[2] > 1e-7 * sigma[0], "{sigma:?}");
    let loop_s0 = nominal.output_sensitivity();
    assert_eq!(loop_s0.n_states(), 2);
    let (order, err_full, err_loop) = reduce(&s0, loop_s0, MINREAL_TOLERANCE);
    assert_eq!(order, 60);
    assert!(err_full <= 1e-10, "{err_full:e}");
    let stated = nominal.output_sensitivity_error();
    assert!(
        (err_loop - stated).abs() <= 1e-6 * stated + 1e-12 && stated <= 1e-5,
        "{err_loop:e} against the stated {stated:e}"
    );
    let (order, err_full, _) = reduce(&s0, loop_s0, 1e-5);
    assert_eq!(order, 2);
    assert!(err_full <= 1e-5, "{err_full:e}");
}
