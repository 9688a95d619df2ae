"""Multivariable loops from arrays: nomsens.nominal_output and nomsens.assess of 2-D signals
equal what `nomsens assess` reports for the same loop's config (the real TCLab runs), to
1e-12 relative, and bad shapes raise ValueError."""

import math
import tomllib

import numpy as np
import pandas as pd
import pytest

import nomsens
from conftest import EXAMPLES
from test_examples import assert_close

RTOL = 1e-12
TCLAB = EXAMPLES / "tclab"
STABLE_RUNS = ["sp_aug_pca", "sp_cons_ml1", "dist_aug_arx", "dist_cons_ml2"]
COLUMNS = {"r": ["T1_sp", "T2_sp"], "u": ["Q1", "Q2"], "y": ["T1", "T2"]}


def tclab_loop(run):
    """The run's model (a StateSpace) and controller, built from its config's matrices as a
    Python user would build them, with the recorded data as a DataFrame."""
    config = tomllib.loads((TCLAB / f"{run}.toml").read_text())
    model, lq = config["model"], config["nominal"]["offset_free_lq"]
    a, b, c = (np.array(model[k]) for k in ("a", "b", "c"))
    g0 = nomsens.StateSpace(a, b, c, np.zeros((c.shape[0], b.shape[1])), config["sample_time"])
    controller = nomsens.OffsetFreeLq(
        a, b, c, lq["bd"], lq["cd"],
        kalman_gain=lq["kalman_gain"],
        output_weight=lq["output_weight"],
        input_weight=lq["input_weight"],
        sample_time=config["sample_time"],
        u_offset=model["u_offset"],
        y_offset=model["y_offset"],
        u_min=lq["u_min"],
        u_max=lq["u_max"],
    )
    frame = pd.read_csv(TCLAB / config["data"]["path"])
    return g0, controller, frame, config


@pytest.mark.parametrize("run", STABLE_RUNS)
def test_assess_of_arrays_equals_the_cli_report(run, cli_report):
    g0, controller, frame, config = tclab_loop(run)
    expected, _ = cli_report(TCLAB / f"{run}.toml")
    result = nomsens.assess(
        frame, model=g0, sensitivity=controller.sensitivity(), columns=COLUMNS,
        acf_lags=config["assess"]["acf_lags"],
    )
    assert isinstance(result, nomsens.MultivariableAssessment)
    report = result.to_dict()
    for key in ("cvs", "mvs", "verdict", "channels", "localisation", "proposal", "data_quality",
                "controller_replay", "nominal", "g0", "n_samples", "notes", "warnings"):
        assert_close(report[key], expected[key], key)
    assert result.cvs == ["T1", "T2"] and result.mvs == ["Q1", "Q2"]
    if run.startswith("dist"):
        assert result.ivar == [None, None]


def test_separate_frames_name_the_channels_and_match_the_config(cli_report):
    """r, u and y as separate DataFrames (their headers name the CVs and MVs), the
    offsets and limits given explicitly rather than taken from the controller."""
    g0, controller, frame, config = tclab_loop("sp_aug_pca")
    expected, _ = cli_report(TCLAB / "sp_aug_pca.toml")
    lq = config["nominal"]["offset_free_lq"]
    result = nomsens.assess(
        frame[COLUMNS["r"]], frame[COLUMNS["u"]], frame[COLUMNS["y"]],
        model=g0, sensitivity=controller.sensitivity(), acf_lags=60,
        u_offset=config["model"]["u_offset"], y_offset=config["model"]["y_offset"],
        u_min=lq["u_min"], u_max=lq["u_max"],
    )
    assert_close(result.to_dict()["cvs"], expected["cvs"], "cvs")
    assert [ch["mv"] for ch in result.channels] == [ch["mv"] for ch in expected["channels"]]


def test_nominal_output_of_arrays_equals_the_cli_y0(cli_report):
    g0, controller, frame, config = tclab_loop("sp_cons_ml1")
    _, out = cli_report(TCLAB / "sp_cons_ml1.toml")
    cli_y0 = pd.read_csv(out / "y0.csv")
    u0 = np.array(config["model"]["u_offset"])
    y_off = np.array(config["model"]["y_offset"])
    u = frame[COLUMNS["u"]].to_numpy() - u0
    y = frame[COLUMNS["y"]].to_numpy() - y_off
    s0 = controller.sensitivity()
    assert s0.shape == (2, 2)
    one_pass = nomsens.nominal_output(u, y, g0, s0)
    assert one_pass.shape == (len(frame), 2)
    r = frame[COLUMNS["r"]].to_numpy() - y_off
    y0, yhat = nomsens.nominal_output(u, y, g0, s0, r=r, return_model_output=True)
    for i, cv in enumerate(COLUMNS["y"]):
        expected_y0 = cli_y0[f"y0_{cv}"].to_numpy() - y_off[i]
        expected_yhat = cli_y0[f"yhat_{cv}"].to_numpy() - y_off[i]
        scale = np.abs(y[:, i]).max()
        # y0.csv holds 17 significant digits of the absolute values (about 50 °C).
        tol = RTOL * (scale + abs(y_off[i])) + 1e-13
        np.testing.assert_allclose(y0[:, i], expected_y0, rtol=0, atol=tol)
        np.testing.assert_allclose(yhat[:, i], expected_yhat, rtol=0, atol=tol)
        np.testing.assert_allclose(one_pass[:, i], y0[:, i], rtol=0, atol=1e-12 * scale)


def test_a_one_by_one_state_space_loop_is_the_siso_loop():
    """A SISO loop given in state space (the multivariable path, 1 x 1) gives the y0 of the
    SISO path with its DiscreteModel, one-dimensional."""
    g0 = nomsens.discretize([3.04], [63.1, 1.0], 0.0, ts=15.0)
    controller = nomsens.LinearController(
        [[0.0]], [[0.0]], [[0.0]], [[0.0]], [[0.05]], [[-0.05]], model=g0
    )
    rng = np.random.default_rng(7)
    u = rng.standard_normal(500)
    y = rng.standard_normal(500)
    siso = nomsens.nominal_output(u, y, g0, controller.sensitivity())
    mimo = nomsens.nominal_output(u, y, g0.to_state_space(), controller.sensitivity())
    assert mimo.shape == (500,)
    np.testing.assert_allclose(mimo, siso, rtol=0, atol=1e-12 * np.abs(siso).max())


def test_given_s0_state_space_reports_no_controller_orders():
    g0, controller, frame, _ = tclab_loop("sp_aug_pca")
    s0 = nomsens.Sensitivity.from_state_space(controller.nominal_loop().output_sensitivity)
    assert s0.shape == (2, 2) and "given" in s0.source
    result = nomsens.assess(frame, model=g0, sensitivity=s0, columns=COLUMNS, acf_lags=60,
                            u_offset=[50.0, 50.0], y_offset=[54.736, 47.904])
    nominal = result.to_dict()["nominal"]
    assert nominal["t_r_order"] is None and nominal["full_order"] is None
    assert all(v is None or math.isfinite(v) for v in result.ivar)
    with pytest.raises(ValueError, match="2 × 2"):
        s0.num


def test_bad_multivariable_inputs_raise_value_errors():
    g0, controller, frame, _ = tclab_loop("sp_aug_pca")
    s0 = controller.sensitivity()
    u = frame[COLUMNS["u"]].to_numpy()
    y = frame[COLUMNS["y"]].to_numpy()
    r = frame[COLUMNS["r"]].to_numpy()
    with pytest.raises(ValueError, match="u"):
        nomsens.nominal_output(u[:, :1], y, g0, s0)  # one MV short
    with pytest.raises(ValueError, match="differ in length"):
        nomsens.nominal_output(u[:-1], y, g0, s0)
    with pytest.raises(ValueError, match="u_offset"):
        nomsens.assess(r, u, y, g0, s0, u_offset=[50.0])
    with pytest.raises(ValueError, match="u_min"):
        nomsens.assess(r, u, y, g0, s0, u_min=[0.0, 0.0])
    with pytest.raises(ValueError, match="columns"):
        nomsens.assess(frame, model=g0, sensitivity=s0)
    with pytest.raises(ValueError, match="acf_lags = 30"):
        nomsens.assess(r[:50], u[:50], y[:50], g0, s0)
    bad = y.copy()
    bad[100, 1] = np.nan
    with pytest.raises(ValueError, match="100"):
        nomsens.assess(r, u, bad, g0, s0)
    siso_model = nomsens.discretize([1.0], [10.0, 1.0], ts=1.0)
    with pytest.raises(ValueError, match="2 × 2"):
        nomsens.assess(r[:, 0], u[:, 0], y[:, 0], siso_model, s0)
    with pytest.raises(ValueError, match="3-D|2-D"):
        nomsens.nominal_output(u[:, :, None], y, g0, s0)


WOOD_BERRY = {
    "num": [[[12.8], [-18.9]], [[6.6], [-19.4]]],
    "den": [[[16.7, 1.0], [21.0, 1.0]], [[10.9, 1.0], [14.4, 1.0]]],
    "dead_time": [[1.0, 3.0], [7.0, 3.0]],
}
DMC_TUNING = dict(prediction_horizon=30, control_horizon=5, settling_tolerance=1e-3,
                  cv_weight=[1.0, 2.0], move_suppression=[2.0, 3.0],
                  weight_convention="linear", u_min=[-10.0, -10.0], u_max=[10.0, 10.0])


def _wood_berry_config(set_points, zones=""):
    """The config of the Wood–Berry DMC of ``DMC_TUNING`` on ``run.csv``: set-points
    ``set_points`` (a TOML list), ``zones`` (TOML tables) after the data."""
    lists = lambda key: str(DMC_TUNING[key])
    return (
        'sample_time = 1.0\n[data]\npath = "run.csv"\ntime = "t"\n'
        f'r = {set_points}\nu = ["u1", "u2"]\ny = ["y1", "y2"]\n{zones}'
        f'[model]\nnum = {WOOD_BERRY["num"]}\nden = {WOOD_BERRY["den"]}\n'
        f'dead_time = {WOOD_BERRY["dead_time"]}\n'
        '[nominal]\nsource = "dmc"\n[nominal.dmc]\nprediction_horizon = 30\n'
        'control_horizon = 5\nsettling_tolerance = 1e-3\n'
        f'cv_weight = {lists("cv_weight")}\nmove_suppression = {lists("move_suppression")}\n'
        f'weight_convention = "linear"\nu_min = {lists("u_min")}\nu_max = {lists("u_max")}\n'
        '[assess]\nacf_lags = 30\n'
    )


def test_multivariable_dmc_assess_equals_the_cli_on_the_same_record(tmp_path, cli):
    """A Wood–Berry loop under the multivariable DMC: the CLI's config (transfer matrix,
    [nominal.dmc] with lists) and the Python classes on the same CSV give one report."""
    rng = np.random.default_rng(2024)
    n = 1500
    r = np.zeros((n, 2))
    r[100:, 0], r[600:, 1], r[1100:, 0] = 1.0, -0.5, 0.3
    # Any record is assessed by the same arithmetic; a smooth one keeps it plausible.
    u = np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.05
    y = r + 0.1 * np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.05
    frame = pd.DataFrame({"t": np.arange(n, dtype=float), "r1": r[:, 0], "r2": r[:, 1],
                          "u1": u[:, 0], "u2": u[:, 1], "y1": y[:, 0], "y2": y[:, 1]})
    frame.to_csv(tmp_path / "run.csv", index=False, float_format="%.17g")
    (tmp_path / "loop.toml").write_text(_wood_berry_config('["r1", "r2"]'))
    code, _, stderr = cli("assess", tmp_path / "loop.toml", "-o", tmp_path / "out")
    assert code == 0, stderr
    expected = __import__("json").loads((tmp_path / "out" / "report.json").read_text())

    g0 = nomsens.discretize(WOOD_BERRY["num"], WOOD_BERRY["den"], WOOD_BERRY["dead_time"], ts=1.0)
    dmc = nomsens.MultivariableDmc(g0, **DMC_TUNING)
    assert dmc.sensitivity().shape == (2, 2) and 0 < dmc.spectral_radius < 1
    result = nomsens.assess(frame[["r1", "r2"]], frame[["u1", "u2"]], frame[["y1", "y2"]],
                            g0, dmc.sensitivity())
    report = result.to_dict()
    for key in ("cvs", "mvs", "verdict", "data_quality", "channels", "localisation",
                "proposal", "controller_replay", "warnings"):
        assert_close(report[key], expected[key], key)
    for key in ("spectral_radius", "s0_order", "t_r_order", "full_order"):
        assert_close(report["nominal"][key], expected["nominal"][key], key)
    # What to change, as a dict: every channel of the model with its terms and intervals;
    # a channel not changed keeps the model's terms, inside its intervals unless its error
    # is resolved on a loop that shows no harm.
    proposal = result.proposal
    assert proposal == report["proposal"]
    assert [(c["cv"], c["mv"]) for c in proposal["channels"]] == [
        ("y1", "u1"), ("y1", "u2"), ("y2", "u1"), ("y2", "u2")]
    for c in proposal["channels"]:
        if not c["changed"]:
            assert (c["gain_ratio"], c["dead_time_samples"], c["time_constant_ratio"]) == (1, 0, 1)
        if not c["resolved"]:
            lo, hi = c["gain_ratio_interval"]
            assert lo <= 1 <= hi
        assert c["changed"] <= (c["resolved"] and proposal["harm_shown"])


def test_multivariable_dmc_refuses_bad_tunings():
    g0 = nomsens.discretize(WOOD_BERRY["num"], WOOD_BERRY["den"], WOOD_BERRY["dead_time"], ts=1.0)
    bad = dict(DMC_TUNING, cv_weight=[1.0])
    with pytest.raises(ValueError, match="cv_weight|CV"):
        nomsens.MultivariableDmc(g0, **bad)
    with pytest.raises(ValueError, match=r"u_min\[1\]"):
        nomsens.MultivariableDmc(g0, **dict(DMC_TUNING, u_min=[-10.0, 20.0]))
    with pytest.raises(ValueError, match="weight_convention"):
        nomsens.MultivariableDmc(g0, **dict(DMC_TUNING, weight_convention="both"))


def _without_names(value):
    """``value`` without the keys that name a zone's sources (a config names its columns,
    the array call its arrays) and the sentences that repeat them."""
    if isinstance(value, dict):
        return {k: _without_names(v) for k, v in value.items()
                if k not in ("set_point", "low", "high", "sentences")}
    if isinstance(value, list):
        return [_without_names(v) for v in value]
    return value


def test_zones_in_the_array_call_equal_the_configs(tmp_path, cli):
    """The first CV of a Wood–Berry DMC in a zone (its low a column, its high a constant):
    ``assess(..., zones=...)`` and the config's ``[zones]`` give one report, the zone's
    sources aside; bad zones raise ValueError."""
    rng = np.random.default_rng(7)
    n = 1500
    r = np.zeros((n, 2))
    r[600:, 1], r[1100:, 1] = -0.5, 0.3
    low = np.where(np.arange(n) >= 300, 0.4, -0.2)
    u = np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.05
    y = 0.1 * np.cumsum(rng.standard_normal((n, 2)), axis=0) * 0.05
    frame = pd.DataFrame({"t": np.arange(n, dtype=float), "r1": r[:, 0], "r2": r[:, 1],
                          "lo1": low, "u1": u[:, 0], "u2": u[:, 1],
                          "y1": y[:, 0], "y2": y[:, 1]})
    frame.to_csv(tmp_path / "run.csv", index=False, float_format="%.17g")
    (tmp_path / "loop.toml").write_text(
        _wood_berry_config('["r2"]', '[zones.y1]\nlow = "lo1"\nhigh = 0.6\n'))
    code, _, stderr = cli("assess", tmp_path / "loop.toml", "-o", tmp_path / "out")
    assert code == 0, stderr
    expected = __import__("json").loads((tmp_path / "out" / "report.json").read_text())
    assert expected["cvs"][0]["zone"]["low"] == "lo1"

    g0 = nomsens.discretize(WOOD_BERRY["num"], WOOD_BERRY["den"], WOOD_BERRY["dead_time"], ts=1.0)
    dmc = nomsens.MultivariableDmc(g0, **DMC_TUNING)
    signals = (frame[["r1", "r2"]], frame[["u1", "u2"]], frame[["y1", "y2"]], g0, dmc.sensitivity())
    report = nomsens.assess(*signals, zones={"y1": (low, 0.6)}).to_dict()
    assert report["cvs"][0]["zone"]["high"] == "0.6"
    assert report["cvs"][1]["zone"] is None
    for key in ("cvs", "mvs", "verdict", "data_quality", "channels", "controller_replay"):
        assert_close(_without_names(report[key]), _without_names(expected[key]), key)
    # By index, the same.
    by_index = nomsens.assess(*signals, zones={0: (low, 0.6)}).to_dict()
    assert_close(by_index["cvs"], report["cvs"], "cvs")
    for zones, words in [({"y9": (0.0, 1.0)}, "not a CV"), ({"y1": (None, None)}, "neither"),
                         ({"y1": (1.0, 0.0)}, "low ≤ high"), ({"y1": (low[:10], 1.0)}, "samples"),
                         ({5: (0.0, 1.0)}, "CV index")]:
        with pytest.raises(ValueError, match=words):
            nomsens.assess(*signals, zones=zones)


def test_a_siso_zone_equals_the_configs(tmp_path, cli):
    """The M2F loop's CV judged in a zone around its set-point (low a column, high a
    constant above the record): the SISO call's ``zones={"y": ...}`` and the config's
    ``[zones.y]`` give one report, the zone's sources aside."""
    from test_examples import m2f_loop

    data, g0, dmc = m2f_loop()
    frame = data.assign(lo=data["r"] - 0.5)
    frame.to_csv(tmp_path / "data.csv", index=False, float_format="%.17g")
    (tmp_path / "loop.toml").write_text(
        'sample_time = 15.0\n[data]\npath = "data.csv"\n[zones.y]\nlow = "lo"\nhigh = 1e6\n'
        '[model]\nnum = [3.04]\nden = [63.1, 1.0]\n[nominal]\nsource = "dmc"\n'
        '[nominal.dmc]\nprediction_horizon = 32\ncontrol_horizon = 8\ncv_weight = 550.0\n'
        'move_suppression = 15778.794187655858\nweight_convention = "linear"\n'
        '[assess]\nacf_lags = 40\n'
    )
    code, _, stderr = cli("assess", tmp_path / "loop.toml", "-o", tmp_path / "out")
    assert code == 0, stderr
    expected = __import__("json").loads((tmp_path / "out" / "report.json").read_text())
    report = nomsens.assess(frame["r"], frame["u"], frame["y"], model=g0,
                            sensitivity=dmc.sensitivity(), acf_lags=40,
                            zones={"y": (frame["lo"].to_numpy(), 1e6)}).to_dict()
    assert report["cvs"][0]["zone"]["time_outside"] == expected["cvs"][0]["zone"]["time_outside"]
    for key in ("cvs", "verdict", "data_quality", "controller_replay"):
        assert_close(_without_names(report[key]), _without_names(expected[key]), key)
