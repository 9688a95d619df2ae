"""Python results equal the CLI's on the shipped SISO examples, to 1e-12 relative."""

import math

import numpy as np
import pandas as pd
import pytest

import nomsens
from conftest import EXAMPLES

CONFIGS = [
    EXAMPLES / "m2f" / "m2f.toml",
    EXAMPLES / "m2f" / "m2f-identify.toml",
    EXAMPLES / "historian" / "fic101.toml",
]
RTOL = 1e-12

# Fields that name where the run happened rather than what it computed.
UNCOMPARED = {"config", "data"}


def assert_close(python, cli, where="report"):
    """Every number of `python` equals the CLI's to RTOL (relative to the larger of the two
    or, inside arrays, to the array's largest magnitude); every other value equals."""
    if isinstance(cli, dict):
        assert isinstance(python, dict), where
        assert set(python) == set(cli), f"{where}: keys {set(python) ^ set(cli)}"
        for key in cli:
            if key not in UNCOMPARED:
                assert_close(python[key], cli[key], f"{where}.{key}")
    elif isinstance(cli, list):
        assert isinstance(python, list) and len(python) == len(cli), where
        if cli and all(isinstance(v, (int, float)) for v in cli):
            np.testing.assert_allclose(python, cli, rtol=0, atol=RTOL * max(map(abs, cli)), err_msg=where)
        else:
            for index, (p, c) in enumerate(zip(python, cli)):
                assert_close(p, c, f"{where}[{index}]")
    elif isinstance(cli, float) and not isinstance(cli, bool):
        assert math.isclose(python, cli, rel_tol=RTOL, abs_tol=0.0), f"{where}: {python} != {cli}"
    else:
        assert python == cli, f"{where}: {python!r} != {cli!r}"


@pytest.mark.parametrize("config", CONFIGS, ids=lambda p: p.name)
def test_assess_config_equals_the_cli_report(config, cli_report):
    expected, _ = cli_report(config)
    result = nomsens.assess_config(config)
    assert_close(result.to_dict(), expected)
    if isinstance(result, nomsens.Assessment):
        assert result.ivar == pytest.approx(expected["cvs"][0]["ivar"], rel=RTOL)
    assert result.effect == expected["verdict"]["effect"]


def test_assess_config_writes_the_cli_files(tmp_path, cli_report):
    config = EXAMPLES / "m2f" / "m2f.toml"
    expected, cli_out = cli_report(config)
    nomsens.assess_config(config, out=tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(p.name for p in cli_out.iterdir())
    assert (tmp_path / "y0.csv").read_text() == (cli_out / "y0.csv").read_text()
    html_python = (tmp_path / "report.html").read_text()
    assert html_python == (cli_out / "report.html").read_text().replace(str(cli_out), str(tmp_path))


def m2f_loop():
    data = pd.read_csv(EXAMPLES / "m2f" / "data.csv")
    g0 = nomsens.discretize([3.04], [63.1, 1.0], 0.0, ts=15.0)
    dmc = nomsens.Dmc(
        g0,
        prediction_horizon=32,
        control_horizon=8,
        cv_weight=550.0,
        move_suppression=15778.794187655858,
        weight_convention="linear",
        estimator="bias",
    )
    return data, g0, dmc


def test_assess_of_arrays_equals_the_cli_on_m2f(cli_report):
    expected, cli_out = cli_report(EXAMPLES / "m2f" / "m2f.toml")
    data, g0, dmc = m2f_loop()
    result = nomsens.assess(data, model=g0, sensitivity=dmc.sensitivity(), acf_lags=40)
    report = result.to_dict()
    # The config adds a base case (SQR): every other number is the CLI's.
    for cv in expected["cvs"]:
        cv["sqr"] = None
    for key in ("cvs", "mvs", "verdict", "g0", "nominal", "n_samples", "data_quality",
                "controller_replay", "acf_lags", "sample_time", "warnings", "notes"):
        assert_close(report[key], expected[key], key)
    # The signals: y0 and ŷ as y0.csv holds them (the CLI writes shortest round-trip text).
    written = pd.read_csv(cli_out / "y0.csv")
    np.testing.assert_allclose(result.nominal_output, written["y0"], rtol=RTOL, atol=0)
    np.testing.assert_allclose(result.model_output, written["yhat"], rtol=RTOL, atol=0)


def test_the_same_loop_from_arrays_series_and_frames():
    data, g0, dmc = m2f_loop()
    s0 = dmc.sensitivity()
    frame = nomsens.assess(data, model=g0, sensitivity=s0, acf_lags=40)
    renamed = data.rename(columns={"r": "SP", "u": "OP", "y": "PV"})
    by_name = nomsens.assess(renamed, model=g0, sensitivity=s0, acf_lags=40,
                             columns={"r": "SP", "u": "OP", "y": "PV"})
    arrays = nomsens.assess(data["r"].to_numpy(), data["u"].to_numpy(), data["y"].to_numpy(),
                            g0, s0, acf_lags=40)
    series = nomsens.assess(data["r"], data["u"], data["y"], g0, s0, acf_lags=40)
    for other in (by_name, arrays, series):
        assert other.to_dict() == frame.to_dict()


def test_nominal_output_one_pass_equals_the_cli_path(cli_report):
    _, cli_out = cli_report(EXAMPLES / "m2f" / "m2f.toml")
    data, g0, dmc = m2f_loop()
    s0 = dmc.sensitivity()
    written = pd.read_csv(cli_out / "y0.csv")
    y0 = nomsens.nominal_output(data["u"], data["y"], g0, s0)
    scale = np.abs(written["y0"]).max()
    np.testing.assert_allclose(y0, written["y0"], rtol=0, atol=RTOL * scale)
    y0_cli, yhat = nomsens.nominal_output(data, model=g0, sensitivity=s0, return_model_output=True)
    np.testing.assert_allclose(y0_cli, written["y0"], rtol=RTOL, atol=0)
    np.testing.assert_allclose(yhat, written["yhat"], rtol=RTOL, atol=0)


def test_discretize_equals_the_cli(cli):
    import json

    code, stdout, stderr = cli("discretize", "--num", "3.04", "--den", "63.1", "1", "--dead-time", "40", "--ts", "15")
    assert code == 0, stderr
    expected = json.loads(stdout)
    model = nomsens.discretize([3.04], [63.1, 1.0], 40.0, ts=15.0)
    np.testing.assert_allclose(model.num, expected["num"], rtol=RTOL, atol=0)
    np.testing.assert_allclose(model.den, expected["den"], rtol=RTOL, atol=0)
    assert model.delay == expected["delay"]
    assert model.sample_time == expected["sample_time"]
    assert model.dc_gain == pytest.approx(expected["dc_gain"], rel=RTOL)
    assert model.stable is expected["stable"]


def test_to_html_writes_the_cli_page(tmp_path, cli_report):
    data, g0, dmc = m2f_loop()
    result = nomsens.assess(data, model=g0, sensitivity=dmc.sensitivity(), acf_lags=40)
    page = tmp_path / "page.html"
    result.to_html(page)
    html = page.read_text()
    assert html.startswith("<!DOCTYPE html>") or html.startswith("<!doctype html>")
    assert "<svg" in html and "<script" not in html
    assert f"{result.ivar:.4f}"[:5] in html


@pytest.mark.parametrize("given", [True, False], ids=["offsets given", "offsets estimated"])
def test_assess_of_arrays_equals_the_cli_at_an_operating_point(given, tmp_path, cli_report):
    """The M2F record around u = 30, y = 60: with the offsets stated, and settled at them
    without (the CLI then takes the record's first samples as the operating point)."""
    data, g0, dmc = m2f_loop()
    shifted = data.assign(r=data["r"] + 60.0, u=data["u"] + 30.0, y=data["y"] + 60.0)
    shifted.to_csv(tmp_path / "data.csv", index=False, float_format="%.17g")
    text = (EXAMPLES / "m2f" / "m2f.toml").read_text().replace('base = "nominal.csv"', "")
    if given:
        text = text.replace("dead_time = 0.0", "dead_time = 0.0\nu_offset = 30.0\ny_offset = 60.0")
    (tmp_path / "m2f.toml").write_text(text)
    expected, _ = cli_report(tmp_path / "m2f.toml")
    offsets = dict(u_offset=30.0, y_offset=60.0) if given else {}
    result = nomsens.assess(pd.read_csv(tmp_path / "data.csv"), model=g0,
                            sensitivity=dmc.sensitivity(), acf_lags=40, **offsets)
    report = result.to_dict()
    assert report["data_quality"]["operating_point"] == ("given" if given else "estimated")
    for key in ("cvs", "mvs", "verdict", "data_quality", "nominal", "controller_replay",
                "warnings"):
        assert_close(report[key], expected[key], key)


TCLAB = sorted((EXAMPLES / "tclab").glob("*.toml"))


@pytest.mark.parametrize(
    "config", [c for c in TCLAB if c.stem != "sp_unreg_ml"], ids=lambda p: p.stem
)
def test_tclab_runs_equal_the_cli_report(config, cli_report):
    """The real 2 × 2 runs: every number of report.json as the CLI writes it."""
    expected, _ = cli_report(config)
    result = nomsens.assess_config(config)
    assert isinstance(result, nomsens.MultivariableAssessment)
    assert_close(result.to_dict(), expected)
    assert result.cvs == ["T1", "T2"] and result.mvs == ["Q1", "Q2"]
    for ours, theirs in zip(result.ivar, [cv["ivar"] for cv in expected["cvs"]]):
        assert (ours is None and theirs is None) or ours == pytest.approx(theirs, rel=RTOL)
    assert result.effect == expected["verdict"]["effect"]
    assert [c["cv"] for c in result.channels] == [c["cv"] for c in expected["channels"]]


def test_the_unstable_tclab_loop_raises_the_cli_message(cli, tmp_path):
    config = EXAMPLES / "tclab" / "sp_unreg_ml.toml"
    code, _, stderr = cli("assess", config, "-o", tmp_path)
    assert code == 2
    with pytest.raises(ValueError) as error:
        nomsens.assess_config(config)
    assert "unstable" in str(error.value) and "1.002" in str(error.value)
    assert str(error.value) in stderr
