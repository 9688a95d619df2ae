"""A fleet of loops on a Dask LocalCluster against `nomsens assess-batch` on the same loops.

    python crates/py/bench/fleet.py [--loops 1000] [--samples 100000] [--workers 2]

Writes a temporary directory of SISO loops (an integral controller on a first-order plant
with a plant gain drawn per loop, white measurement noise; 20 data files shared by the
loops' configs, each config its own loop), then times `nomsens assess-batch` (the binary in
$NOMSENS_CLI or target/release/nomsens) and `nomsens.fleet.assess_fleet` with the same
number of worker processes, and checks that both give the same Ivar for every loop. Not a
test: the times depend on the machine and its load.
"""

import argparse
import os
import subprocess
import tempfile
import time
from pathlib import Path

import numpy as np
import pandas as pd

from nomsens.fleet import assess_fleet

A, B, KI, TS = 0.8, 0.2, 0.1, 15.0


def simulate(n, gain, rng):
    r = np.repeat(rng.choice([-1.0, 1.0], size=n // 200 + 1), 200)[:n]
    r[:100] = 0.0
    noise = 0.01 * rng.standard_normal(n)
    y, u = np.zeros(n), np.zeros(n)
    y_prev = u_prev = 0.0
    for k in range(n):
        y[k] = A * y_prev + gain * B * u_prev
        u[k] = u_prev + KI * (r[k] - y[k] - noise[k])
        y_prev, u_prev = y[k], u[k]
    return pd.DataFrame({"r": r, "u": u, "y": y + noise})


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--loops", type=int, default=1000)
    parser.add_argument("--samples", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    repo = Path(__file__).resolve().parents[3]
    binary = os.environ.get("NOMSENS_CLI", str(repo / "target" / "release" / "nomsens"))
    s0_num = np.convolve([1.0, -A], [1.0, -1.0])
    s0_den = s0_num + np.array([0.0, KI * B, 0.0])
    with tempfile.TemporaryDirectory() as scratch:
        root = Path(scratch)
        rng = np.random.default_rng(2026)
        for index in range(20):
            simulate(args.samples, rng.uniform(0.7, 1.5), rng).to_csv(
                root / f"data{index:02d}.csv", index=False, float_format="%.17g"
            )
        lines = []
        for index in range(args.loops):
            (root / f"loop{index:04d}.toml").write_text(
                f'sample_time = {TS}\n[data]\npath = "data{index % 20:02d}.csv"\n'
                "[model]\ndomain = \"discrete\"\nnum = [0.0, 0.2]\nden = [1.0, -0.8]\n"
                '[nominal]\nsource = "given"\n[nominal.given]\nkind = "s0"\n'
                f"num = [{', '.join(repr(float(c)) for c in s0_num)}]\nden = [{', '.join(repr(float(c)) for c in s0_den)}]\n"
            )
            lines.append(f'[[loop]]\nname = "loop{index:04d}"\nconfig = "loop{index:04d}.toml"\n')
        (root / "fleet.toml").write_text("\n".join(lines))

        started = time.perf_counter()
        subprocess.run(
            [binary, "assess-batch", str(root / "fleet.toml"), "-o", str(root / "batch")],
            capture_output=True,
            env={**os.environ, "RAYON_NUM_THREADS": str(args.workers)},
        )
        batch_seconds = time.perf_counter() - started

        started = time.perf_counter()
        summary = assess_fleet(root / "fleet.toml", workers=args.workers, progress=False)
        fleet_seconds = time.perf_counter() - started

        batch = pd.read_csv(root / "batch" / "summary.csv")
        assert (batch["status"] == "ok").all(), batch[batch["status"] != "ok"]["error"].iloc[0]
        assert (summary["status"] == "ok").all(), summary[summary["status"] != "ok"]
        assert np.allclose(summary["ivar"].to_numpy(), batch["ivar"].to_numpy(), rtol=0, atol=0)
        print(
            f"{args.loops} loops of {args.samples} samples, {args.workers} workers: "
            f"assess-batch {batch_seconds:.1f} s, Dask LocalCluster {fleet_seconds:.1f} s "
            f"(Dask / batch = {fleet_seconds / batch_seconds:.2f})"
        )


if __name__ == "__main__":
    main()
