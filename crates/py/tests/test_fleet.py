"""The fleet: 200 generated loops (a few bad) on a LocalCluster of 2 workers."""

import multiprocessing

import numpy as np
import pandas as pd
import pytest

import nomsens
from nomsens.fleet import COLUMNS, assess_fleet, main

TS = 15.0
A = float(np.exp(-TS / 63.1))
B = 3.04 * (1 - A)
KI = 0.1
N_LOOPS = 200
N_SAMPLES = 600

CONFIG = """sample_time = 15.0
[data]
path = "{data}"
[model]
num = [3.04]
den = [63.1, 1.0]
[nominal]
source = "given"
[nominal.given]
kind = "s0"
num = [{num}]
den = [{den}]
[assess]
bootstrap_replicates = 50
"""

# Loop index → how it is broken (and what its error says).
BAD = {
    13: ("a cell that is not a number", '"abc" is not a number'),
    57: ("a missing data file", "cannot read"),
    101: ("an unstable S0", "is not stable"),
    150: ("a missing column", 'no column "y"'),
    199: ("too short a record", "needs at least"),
}


def simulate(gain, rng):
    r = np.repeat(rng.choice([-1.0, 1.0], size=N_SAMPLES // 50), 50)
    r[:50] = 0.0
    y, u = np.zeros(N_SAMPLES), np.zeros(N_SAMPLES)
    noise = 0.01 * rng.standard_normal(N_SAMPLES)
    for k in range(N_SAMPLES):
        y_prev, u_prev = (y[k - 1], u[k - 1]) if k else (0.0, 0.0)
        y[k] = A * y_prev + gain * B * u_prev
        u[k] = u_prev + KI * (r[k] - y[k] - noise[k])
    return pd.DataFrame({"r": r, "u": u, "y": y + noise})


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    root = tmp_path_factory.mktemp("fleet")
    rng = np.random.default_rng(2026)
    s0_num = np.convolve([1.0, -A], [1.0, -1.0])
    s0_den = s0_num + np.array([0.0, KI * B, 0.0])
    lines = []
    for index in range(N_LOOPS):
        name = f"loop{index:03d}"
        frame = simulate(rng.uniform(0.6, 1.8), rng)
        den = s0_den
        data = f"{name}.csv"
        if index == 199:
            frame = frame.iloc[:80]
        if index == 150:
            frame = frame.rename(columns={"y": "PV"})
        frame.to_csv(root / data, index=False, float_format="%.17g")
        if index == 13:
            text = (root / data).read_text().splitlines()
            text[300] = text[300].rsplit(",", 1)[0] + ",abc"
            (root / data).write_text("\n".join(text) + "\n")
        if index == 57:
            data = "missing.csv"
        if index == 101:
            den = np.array([1.0, -2.5, 1.2])
        config = CONFIG.format(
            data=data,
            num=", ".join(repr(float(c)) for c in s0_num),
            den=", ".join(repr(float(c)) for c in den),
        )
        (root / f"{name}.toml").write_text(config)
        lines.append(f'[[loop]]\nname = "{name}"\nconfig = "{name}.toml"\n')
    manifest = root / "fleet.toml"
    manifest.write_text("\n".join(lines))
    return root, manifest


def test_the_fleet_equals_the_serial_results(fleet, capsys):
    root, manifest = fleet
    out = root / "out"
    summary = assess_fleet(manifest, workers=2, out=out)
    assert list(summary.columns) == COLUMNS
    assert len(summary) == N_LOOPS
    assert list(summary["loop"]) == [f"loop{i:03d}" for i in range(N_LOOPS)]
    progress = capsys.readouterr().err
    assert f"{N_LOOPS}/{N_LOOPS} loops, {len(BAD)} failed" in progress

    for table in (summary, pd.read_parquet(out / "summary.parquet"), pd.read_csv(out / "summary.csv")):
        for index, row in table.iterrows():
            config = root / f"{row['loop']}.toml"
            if index in BAD:
                assert row["status"] == "failed"
                with pytest.raises((ValueError, OSError)) as raised:
                    nomsens.assess_config(config)
                assert row["error"] == str(raised.value)
                assert BAD[index][1] in row["error"]
            else:
                serial = nomsens.assess_config(config)
                assert row["status"] == "ok", row["error"]
                assert row["ivar"] == serial.ivar
                assert row["matched_ivar"] == serial.matched_ivar["index"]
                assert row["effect"] == serial.effect
                assert row["n_samples"] == N_SAMPLES
    # The LocalCluster's worker processes are gone.
    assert multiprocessing.active_children() == []


def test_the_command_line(fleet, tmp_path):
    root, _ = fleet
    manifest = tmp_path / "small.toml"
    manifest.write_text(
        "".join(
            f'[[loop]]\nname = "{name}"\nconfig = "{root / name}.toml"\n'
            for name in ("loop000", "loop013", "loop001")
        )
    )
    out = tmp_path / "out"
    assert main([str(manifest), "--workers", "1", "--out", str(out)]) == 1
    summary = pd.read_parquet(out / "summary.parquet")
    assert list(summary["status"]) == ["ok", "failed", "ok"]
    # A running cluster by its scheduler's address, with each loop's reports.
    from distributed import LocalCluster

    with LocalCluster(n_workers=1, threads_per_worker=1, dashboard_address=None) as cluster:
        out = tmp_path / "remote"
        args = [str(manifest), "--scheduler", cluster.scheduler_address, "--out", str(out), "--reports"]
        assert main(args) == 1
    remote = pd.read_csv(out / "summary.csv")
    assert list(remote["ivar"].iloc[[0, 2]]) == list(summary["ivar"].iloc[[0, 2]])
    assert (out / "loop000" / "report.html").exists()
    assert not (out / "loop013" / "report.json").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text("[[loop]]\nname = \"x\"\n")
    assert main([str(bad), "--out", str(tmp_path / "bad")]) == 2
