"""Bad input raises ValueError (OSError for files) with the CLI's message; odd arrays
(dtype, strides, shape, NaN) never crash the interpreter."""

import shutil

import numpy as np
import pandas as pd
import pytest

import nomsens
from conftest import EXAMPLES


@pytest.mark.parametrize(
    "num, den, dead_time, ts",
    [
        ([1.0, 2.0, 3.0], [1.0, 1.0], 0.0, 15.0),  # improper
        ([3.04], [63.1, 1.0], 0.0, -1.0),  # negative sample time
        ([3.04], [0.0], 0.0, 15.0),  # zero denominator
        ([3.04], [63.1, 1.0], -5.0, 15.0),  # negative dead time
        ([float("nan")], [63.1, 1.0], 0.0, 15.0),  # NaN coefficient
    ],
)
def test_discretize_errors_are_the_cli_messages(num, den, dead_time, ts, cli_error):
    args = ["discretize", "--num", *num, "--den", *den, "--dead-time", dead_time, "--ts", ts]
    expected = cli_error(*args)
    with pytest.raises(ValueError) as raised:
        nomsens.discretize(num, den, dead_time, ts=ts)
    assert str(raised.value) == expected


def config_copy(tmp_path, edit):
    """examples/m2f copied into tmp_path with m2f.toml edited by `edit`."""
    for name in ("data.csv", "nominal.csv"):
        shutil.copy(EXAMPLES / "m2f" / name, tmp_path / name)
    text = (EXAMPLES / "m2f" / "m2f.toml").read_text()
    config = tmp_path / "m2f.toml"
    config.write_text(edit(text))
    return config


CONFIG_EDITS = {
    "misspelled key": lambda t: t.replace('path = "data.csv"', 'pth = "data.csv"'),
    "bad weight convention": lambda t: t.replace('"linear"', '"cubic"'),
    "control horizon above P": lambda t: t.replace("control_horizon = 8", "control_horizon = 40"),
    "too many lags": lambda t: t.replace("acf_lags = 40", "acf_lags = 4000"),
    "unknown column": lambda t: t.replace('path = "data.csv"', 'path = "data.csv"\ny = "PV"'),
    "TOML syntax": lambda t: t.replace("sample_time = 15.0", "sample_time = = 15.0"),
}


@pytest.mark.parametrize("edit", CONFIG_EDITS.values(), ids=CONFIG_EDITS.keys())
def test_config_errors_are_the_cli_messages(edit, tmp_path, cli_error):
    config = config_copy(tmp_path, edit)
    expected = cli_error("assess", config, "--out", tmp_path / "out")
    with pytest.raises(ValueError) as raised:
        nomsens.assess_config(config)
    assert str(raised.value) == expected


def test_a_missing_data_file_is_an_os_error_with_the_cli_message(tmp_path, cli_error):
    config = config_copy(tmp_path, lambda t: t.replace('"data.csv"', '"missing.csv"'))
    expected = cli_error("assess", config, "--out", tmp_path / "out")
    with pytest.raises(OSError) as raised:
        nomsens.assess_config(config)
    assert str(raised.value) == expected


def test_a_bad_cell_is_the_cli_message(tmp_path, cli_error):
    config = config_copy(tmp_path, lambda t: t)
    lines = (tmp_path / "data.csv").read_text().splitlines()
    lines[9] = lines[9].rsplit(",", 1)[0] + ",abc"
    (tmp_path / "data.csv").write_text("\n".join(lines) + "\n")
    expected = cli_error("assess", config, "--out", tmp_path / "out")
    assert 'line 10, column "y": "abc" is not a number' in expected
    with pytest.raises(ValueError) as raised:
        nomsens.assess_config(config)
    assert str(raised.value) == expected


def test_a_bad_manifest_is_the_cli_message(tmp_path, cli_error):
    manifest = tmp_path / "batch.toml"
    manifest.write_text('[[loop]]\nname = "a"\nconfig = "a.toml"\n[[loop]]\nname = "a"\nconfig = "b.toml"\n')
    expected = cli_error("assess-batch", manifest, "--out", tmp_path / "out")
    with pytest.raises(ValueError) as raised:
        nomsens.read_manifest(manifest)
    assert str(raised.value) == expected


@pytest.fixture(scope="module")
def loop():
    data = pd.read_csv(EXAMPLES / "m2f" / "data.csv")
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=15.0)
    dmc = nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=550.0,
                      move_suppression=15778.794187655858, weight_convention="linear")
    return data, g0, dmc.sensitivity()


def test_nan_raises_value_error(loop):
    data, g0, s0 = loop
    y = data["y"].to_numpy().copy()
    y[100] = np.nan
    with pytest.raises(ValueError, match="not finite|NaN|finite"):
        nomsens.assess(data["r"], data["u"], y, g0, s0)
    with pytest.raises(ValueError, match="not finite|NaN|finite"):
        nomsens.nominal_output(data["u"], y, g0, s0)
    with pytest.raises(ValueError, match="not finite|NaN|finite"):
        nomsens.nominal_output(data["u"], y, g0, s0, return_model_output=True)


def test_other_dtypes_and_strides_give_the_same_result(loop):
    data, g0, s0 = loop
    u = data["u"].to_numpy()
    y = data["y"].to_numpy()
    expected = nomsens.nominal_output(u, y, g0, s0)
    # float32 and integer input are converted; a strided view is copied once.
    assert np.array_equal(nomsens.nominal_output(u.tolist(), y.tolist(), g0, s0), expected)
    doubled = np.repeat(np.stack([u, y]), 2, axis=1)
    np.testing.assert_array_equal(nomsens.nominal_output(doubled[0, ::2], doubled[1, ::2], g0, s0), expected)
    assert not doubled[0, ::2].flags["C_CONTIGUOUS"]
    fortran = np.asfortranarray(np.stack([u, y], axis=1))
    np.testing.assert_array_equal(nomsens.nominal_output(fortran[:, 0], fortran[:, 1], g0, s0), expected)
    column = u.reshape(-1, 1)
    np.testing.assert_array_equal(nomsens.nominal_output(column, y, g0, s0), expected)
    small = nomsens.nominal_output(np.arange(200, dtype=np.int32), np.zeros(200, dtype=np.float32), g0, s0)
    assert small.dtype == np.float64 and small.shape == (200,)


@pytest.mark.parametrize(
    "bad, message",
    [
        (np.zeros((600, 2)), "shape \\(600, 2\\): one column per channel"),
        (np.zeros((2, 3, 100)), "must be a 1-D array"),
        (np.array(1.0), "must be a 1-D array"),
        (np.array(["a"] * 600), "must hold real numbers"),
        (np.array([1 + 2j] * 600), "must hold real numbers"),
        (np.array([None] * 600), "must hold real numbers"),
        (np.zeros(599), "differ in length"),
    ],
)
def test_bad_shapes_and_dtypes_raise_value_error(loop, bad, message):
    data, g0, s0 = loop
    r, u = data["r"].to_numpy(), data["u"].to_numpy()
    with pytest.raises(ValueError, match=message):
        nomsens.assess(r, u, bad, g0, s0)
    with pytest.raises(ValueError, match=message):
        nomsens.nominal_output(u, bad, g0, s0)


def test_a_missing_frame_column_names_the_columns(loop):
    data, g0, s0 = loop
    with pytest.raises(ValueError, match='no column "PV" \\(y\\).*"t", "r", "u", "y"'):
        nomsens.assess(data, model=g0, sensitivity=s0, columns={"y": "PV"})


def test_too_short_a_record_is_value_error(loop):
    data, g0, s0 = loop
    short = data.iloc[:100]
    with pytest.raises(ValueError, match="100 samples, but acf_lags = 30 .* needs at least 120"):
        nomsens.assess(short, model=g0, sensitivity=s0)


def test_bad_controller_settings_raise_value_error():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=15.0)
    with pytest.raises(ValueError, match="weight_convention"):
        nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=1.0,
                    move_suppression=1.0, weight_convention="cubic")
    with pytest.raises(ValueError):
        nomsens.Dmc(g0, prediction_horizon=8, control_horizon=32, cv_weight=1.0,
                    move_suppression=1.0, weight_convention="linear")
    with pytest.raises(ValueError, match="filtered_bias"):
        nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=1.0,
                    move_suppression=1.0, weight_convention="linear", estimator="filtered_bias")
    with pytest.raises(ValueError, match="stable|unstable|Unstable"):
        nomsens.Sensitivity([1.0], [1.0, -1.5], 15.0)
    with pytest.raises(ValueError):
        nomsens.LinearController([[0.5]], [[1.0]], [[-1.0]], [[1.0, 2.0]], [[0.0]], [[0.0]], model=g0)
