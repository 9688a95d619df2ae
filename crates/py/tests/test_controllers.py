"""The controllers' S0 and T_r: against closed forms and a simulated closed loop."""

import numpy as np
import pytest

import nomsens

TS = 15.0
A = float(np.exp(-TS / 63.1))
B = 3.04 * (1 - A)
KI = 0.1


def integral_controller():
    """u(k) = u(k-1) + ki (r(k) - y(k)): state x(k) = u(k-1)."""
    return dict(a=[[1.0]], b_r=[[KI]], b_y=[[-KI]], c=[[1.0]], d_r=[[KI]], d_y=[[-KI]])


def closed_form_s0():
    """S0 = 1/(1 + G0 C) with G0 = b z^-1/(1 - a z^-1) and C = ki/(1 - z^-1)."""
    num = np.convolve([1.0, -A], [1.0, -1.0])
    den = num + np.array([0.0, KI * B, 0.0])
    return nomsens.Sensitivity(num, den, TS)


def run(gain, r):
    n = len(r)
    y, u = np.zeros(n), np.zeros(n)
    for k in range(n):
        y_prev, u_prev = (y[k - 1], u[k - 1]) if k else (0.0, 0.0)
        y[k] = A * y_prev + gain * B * u_prev
        u[k] = u_prev + KI * (r[k] - y[k])
    return y, u


def test_the_discretized_model_is_the_closed_form():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=TS)
    assert g0.delay == 1
    np.testing.assert_allclose(g0.num, [B], rtol=1e-14)
    np.testing.assert_allclose(g0.den, [1.0, -A], rtol=1e-14)


def test_linear_controller_s0_is_the_closed_form_and_y0_the_nominal_loop():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=TS)
    controller = nomsens.LinearController(**integral_controller(), model=g0)
    assert 0 < controller.spectral_radius < 1
    r = np.where(np.arange(400) < 10, 0.0, 1.0)
    y, u = run(1.2, r)
    y_nominal, _ = run(1.0, r)
    y0 = nomsens.nominal_output(u, y, g0, controller.sensitivity())
    np.testing.assert_allclose(y0, y_nominal, rtol=0, atol=1e-12)
    y0_closed_form = nomsens.nominal_output(u, y, g0, closed_form_s0())
    np.testing.assert_allclose(y0_closed_form, y_nominal, rtol=0, atol=1e-12)
    # T_r: its steady state is one (integral action), S0's zero.
    t_r = controller.set_point_response()
    assert t_r.n_inputs == 1 and t_r.n_outputs == 1
    gain = t_r.c @ np.linalg.solve(np.eye(t_r.n_states) - t_r.a, t_r.b) + t_r.d
    assert gain[0, 0] == pytest.approx(1.0, abs=1e-9)


def test_assess_sees_the_mismatch():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=TS)
    rng = np.random.default_rng(7)
    r = np.repeat(rng.choice([-1.0, 1.0], size=40), 50)
    r[:50] = 0.0
    s0 = nomsens.LinearController(**integral_controller(), model=g0).sensitivity()
    y, u = run(1.0, r)
    matched = nomsens.assess(r, u, y, g0, s0)
    assert matched.ivar == pytest.approx(1.0, abs=1e-9)
    # This slow integral loop is slower still with less plant gain, faster with more.
    y, u = run(0.4, r)
    slower = nomsens.assess(r, u, y, g0, s0)
    assert slower.ivar > 1.05
    assert slower.effect == "degrades"
    y, u = run(2.5, r)
    faster = nomsens.assess(r, u, y, g0, s0)
    assert faster.ivar < 0.95
    assert faster.effect == "helps"


def test_offset_free_lq_is_offset_free():
    mpc = nomsens.OffsetFreeLq(
        [[A]], [[B]], [[1.0]], [[0.0]], [[1.0]],
        output_weight=[[1.0]], input_weight=[[0.1]], sample_time=TS,
        process_noise=np.diag([0.01, 0.01]), measurement_noise=[[1.0]],
        u_offset=[30.0], y_offset=[60.0], u_min=[0.0], u_max=[100.0],
    )
    assert 0 < mpc.spectral_radius < 1
    t_r = mpc.set_point_response()
    gain = t_r.c @ np.linalg.solve(np.eye(t_r.n_states) - t_r.a, t_r.b) + t_r.d
    assert gain[0, 0] == pytest.approx(1.0, abs=1e-9)
    s0 = mpc.sensitivity()
    assert s0.spectral_radius == pytest.approx(mpc.spectral_radius, abs=1e-9) or s0.spectral_radius < 1
    loop = mpc.nominal_loop()
    assert loop.output_sensitivity.n_outputs == 1
    assert loop.full_order >= 1


def test_mimo_lq_gives_its_mimo_s0():
    mpc = nomsens.OffsetFreeLq(
        [[0.95, 0.01], [0.02, 0.9]], [[0.05, 0.0], [0.01, 0.08]], np.eye(2), np.zeros((2, 2)), np.eye(2),
        output_weight=np.eye(2), input_weight=0.1 * np.eye(2), sample_time=1.0,
        process_noise=0.01 * np.eye(4), measurement_noise=np.eye(2),
    )
    s0 = mpc.nominal_loop().output_sensitivity
    assert (s0.n_inputs, s0.n_outputs) == (2, 2)
    np.testing.assert_allclose(s0.d, np.eye(2), atol=1e-12)
    sensitivity = mpc.sensitivity()
    assert sensitivity.shape == (2, 2)
    assert sensitivity.order == s0.n_states
    assert sensitivity.spectral_radius == pytest.approx(s0.spectral_radius, rel=1e-12)
    with pytest.raises(ValueError, match="S0 is 2 × 2"):
        sensitivity.num


def test_dmc_s0_reports_its_source_and_preview_does_not_change_it():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=TS)
    tuning = dict(prediction_horizon=32, control_horizon=8, cv_weight=550.0,
                  move_suppression=15778.794187655858, weight_convention="linear")
    plain = nomsens.Dmc(g0, **tuning)
    preview = nomsens.Dmc(g0, preview=True, **tuning)
    assert plain.sensitivity().description.startswith("dmc: exact")
    assert "preview does not change S0" in preview.sensitivity().description
    np.testing.assert_array_equal(plain.sensitivity().num, preview.sensitivity().num)
    # S0 is the minimal realisation of v → y: its poles are among the nominal loop's, which
    # also has modes only the set-point reaches (0.926 is the loop on the M2F plant, not G0).
    assert plain.sensitivity().spectral_radius <= plain.spectral_radius + 1e-9
    assert 0.5 < plain.sensitivity().spectral_radius
    assert plain.spectral_radius < 1


WOOD_BERRY = dict(
    num=[[[12.8], [-18.9]], [[6.6], [-19.4]]],
    den=[[[16.7, 1.0], [21.0, 1.0]], [[10.9, 1.0], [14.4, 1.0]]],
    dead_time=[[1.0, 3.0], [7.0, 3.0]],
)


def test_a_transfer_matrix_is_its_elements_discretized():
    g = nomsens.discretize(**WOOD_BERRY, ts=1.0)
    assert isinstance(g, nomsens.DiscreteModelMatrix)
    assert g.shape == (2, 2) and g.sample_time == 1.0
    np.testing.assert_allclose(g.dc_gain, [[12.8, -18.9], [6.6, -19.4]], rtol=1e-12)
    for i in range(2):
        for j in range(2):
            element = nomsens.discretize(WOOD_BERRY["num"][i][j], WOOD_BERRY["den"][i][j],
                                         WOOD_BERRY["dead_time"][i][j], ts=1.0)
            np.testing.assert_array_equal(g.element(i, j).num, element.num)
            np.testing.assert_array_equal(g.element(i, j).den, element.den)
            assert g.element(i, j).delay == element.delay
    ss = g.to_state_space()
    assert (ss.n_outputs, ss.n_inputs) == (2, 2)
    with pytest.raises(IndexError):
        g.element(2, 0)
    scalar = nomsens.discretize(WOOD_BERRY["num"], WOOD_BERRY["den"], 0.0, ts=1.0)
    assert scalar.element(1, 1).delay == 1


def test_a_bad_transfer_matrix_names_its_element():
    bad = dict(WOOD_BERRY, num=[[[12.8], [-18.9]], [[6.6, 1.0, 2.0], [-19.4]]])
    with pytest.raises(ValueError, match=r"element \(1, 0\) of the transfer matrix"):
        nomsens.discretize(**bad, ts=1.0)
    with pytest.raises(ValueError, match="same shape"):
        nomsens.discretize([[[1.0], [2.0]]], [[[1.0, 1.0]]], ts=1.0)


def level_loop(gain, r, g0, kp, seed):
    """A level G0·gain under u = kp (r - y), with an integrated inflow and noise at y."""
    rng = np.random.default_rng(seed)
    num, den, d = np.asarray(g0.num) * gain, np.asarray(g0.den), g0.delay
    n = len(r)
    inflow = np.zeros(n)
    for k in range(1, n):
        inflow[k] = 0.98 * inflow[k - 1] + 0.002 * rng.standard_normal()
    v = np.cumsum(inflow) + 0.01 * rng.standard_normal(n)
    x, u, y = np.zeros(n), np.zeros(n), np.zeros(n)
    for k in range(n):
        acc = sum(num[i] * u[k - d - i] for i in range(len(num)) if k - d - i >= 0)
        acc -= sum(den[j] * x[k - j] for j in range(1, len(den)) if k - j >= 0)
        x[k] = acc
        y[k] = x[k] + v[k]
        u[k] = kp * (r[k] - y[k])
    return y, u


def test_a_level_is_judged_on_its_rate():
    """G0 = 0.2/(s (5 s + 1)) at 1 min integrates: the Python route finds it, as the
    config does, and judges the level on its rate (a P controller, S0 zero at z = 1)."""
    g0 = nomsens.discretize([0.2], [5.0, 1.0, 0.0], ts=1.0)
    kp = 1.5
    controller = nomsens.LinearController(
        a=[[0.0]], b_r=[[0.0]], b_y=[[0.0]], c=[[0.0]], d_r=[[kp]], d_y=[[-kp]], model=g0
    )
    s0 = controller.sensitivity()
    r = np.repeat(np.random.default_rng(3).uniform(-1, 1, size=40), 250)
    r[:250] = 0.0
    y, u = level_loop(1.0, r, g0, kp, 1)
    perfect = nomsens.assess(r, u, y, g0, s0)
    assert perfect.effect in ("negligible", "inconclusive"), perfect.matched_ivar
    matched = perfect.matched_ivar
    assert matched["lower"] <= 1.0 <= matched["upper"], matched
    y, u = level_loop(0.5, r, g0, kp, 1)
    weak = nomsens.assess(r, u, y, g0, s0)
    assert weak.effect == "degrades", weak.matched_ivar
