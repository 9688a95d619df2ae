"""The fleet: 200 generated loops (SISO and, every fourth, 2 × 2; a few bad) on a
LocalCluster of 2 workers."""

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


# A 2 × 2 loop: x(k+1) = A2 x + B2 u, y = x, under integral control per CV,
# u(k) = u(k−1) + KI·(r(k) − y(k)), given as a linear controller.
A2 = (0.9, 0.8)
B2 = ((0.1, 0.02), (0.03, 0.15))

CONFIG_2X2 = """sample_time = 1.0
[data]
path = "{data}"
r = ["r1", "r2"]
u = ["u1", "u2"]
y = ["y1", "y2"]
[model]
domain = "discrete"
a = [[{a1}, 0.0], [0.0, {a2}]]
b = [[{b11}, {b12}], [{b21}, {b22}]]
c = [[1.0, 0.0], [0.0, 1.0]]
[nominal]
source = "controller"
[nominal.controller]
a = [[1.0, 0.0], [0.0, 1.0]]
b_r = [[{ki}, 0.0], [0.0, {ki}]]
b_y = [[-{ki}, 0.0], [0.0, -{ki}]]
c = [[1.0, 0.0], [0.0, 1.0]]
d_r = [[{ki}, 0.0], [0.0, {ki}]]
d_y = [[-{ki}, 0.0], [0.0, -{ki}]]
[assess]
bootstrap_replicates = 50
"""
KI2 = 0.3


def simulate_2x2(gain, rng):
    """The 2 × 2 loop with the plant's B2 scaled by `gain` (the model's is not)."""
    r = np.zeros((N_SAMPLES, 2))
    for c in range(2):
        steps = np.repeat(rng.choice([-1.0, 1.0], size=N_SAMPLES // (40 + 20 * c) + 1), 40 + 20 * c)
        r[:, c] = steps[:N_SAMPLES]
        r[: 30 + 10 * c, c] = 0.0
    x, u_prev = np.zeros(2), np.zeros(2)
    b = gain * np.array(B2)
    y, u = np.zeros((N_SAMPLES, 2)), np.zeros((N_SAMPLES, 2))
    noise = 0.01 * rng.standard_normal((N_SAMPLES, 2))
    for k in range(N_SAMPLES):
        y[k] = x + noise[k]
        u[k] = u_prev + KI2 * (r[k] - y[k])
        x = np.array(A2) * x + b @ u[k]
        u_prev = u[k]
    return pd.DataFrame(
        {"r1": r[:, 0], "r2": r[:, 1], "u1": u[:, 0], "u2": u[:, 1], "y1": y[:, 0], "y2": y[:, 1]}
    )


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
        if index % 4 == 2 and index not in BAD:
            frame = simulate_2x2(rng.uniform(0.7, 1.4), rng)
            frame.to_csv(root / f"{name}.csv", index=False, float_format="%.17g")
            (root / f"{name}.toml").write_text(
                CONFIG_2X2.format(
                    data=f"{name}.csv",
                    a1=A2[0],
                    a2=A2[1],
                    b11=B2[0][0],
                    b12=B2[0][1],
                    b21=B2[1][0],
                    b22=B2[1][1],
                    ki=KI2,
                )
            )
            lines.append(f'[[loop]]\nname = "{name}"\nconfig = "{name}.toml"\n')
            continue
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
            elif index % 4 == 2:
                serial = nomsens.assess_config(config).to_dict()
                assert row["status"] == "ok", row["error"]
                ivar = [cv["ivar"] for cv in serial["cvs"]]
                worst = int(np.argmax(ivar))
                assert row["ivar"] == ivar[worst]
                assert row["matched_ivar"] == serial["cvs"][worst]["matched_ivar"]["index"]
                assert row["effect"] == serial["verdict"]["effect"]
                assert row["n_samples"] == N_SAMPLES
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
