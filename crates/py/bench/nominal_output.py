"""Benchmarks of the Python bindings (a script that reports, not a test that asserts).

    python crates/py/bench/nominal_output.py [--samples 10000000] [--rounds 2]

1. y0 = y - S0 (y - G0 u) over 1e7 samples: ``nomsens.nominal_output`` (one pass, the GIL
   released) against the numpy/scipy pipeline of two ``scipy.signal.lfilter`` calls, each
   best of 3, the comparison run ``--rounds`` times in the same process. The models are
   the M2F example's: G0 = 3.04/(63.1 s + 1) at 15 s and the exact S0 of its DMC.
2. The Python overhead of one small ``nomsens.assess`` call (600 samples): the wall time
   of the call minus the time the Rust assessment itself took (measured inside the
   binding around the numerics), median of 2000 calls.

Build the module in release first (``maturin develop --release`` in crates/py).
"""

import argparse
import statistics
import time

import numpy as np
from scipy.signal import lfilter

import nomsens


def best_of(n, f):
    times = []
    for _ in range(n):
        start = time.perf_counter()
        result = f()
        times.append(time.perf_counter() - start)
    return min(times), result


def models():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=15.0)
    dmc = nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=550.0,
                      move_suppression=15778.794187655858, weight_convention="linear")
    return g0, dmc.sensitivity()


def scipy_nominal_output(u, y, g0, s0):
    g_num = np.concatenate([np.zeros(g0.delay), g0.num])
    s_num = np.concatenate([np.zeros(s0.delay), s0.num])
    yhat = lfilter(g_num, g0.den, u)
    return y - lfilter(s_num, s0.den, y - yhat)


def nominal_output_bench(n_samples, rounds):
    g0, s0 = models()
    rng = np.random.default_rng(1)
    u = np.cumsum(rng.standard_normal(n_samples)) * 1e-3
    y = lfilter(np.concatenate([np.zeros(g0.delay), g0.num]), g0.den, 1.2 * u)
    y += 0.01 * rng.standard_normal(n_samples)
    print(f"nominal output over {n_samples:.0e} samples (S0 of order {len(s0.den) - 1}, "
          f"G0 of order {len(g0.den) - 1}), best of 3:")
    for round_index in range(rounds):
        t_nomsens, y0 = best_of(3, lambda: nomsens.nominal_output(u, y, g0, s0))
        t_scipy, y0_scipy = best_of(3, lambda: scipy_nominal_output(u, y, g0, s0))
        error = np.max(np.abs(y0 - y0_scipy)) / np.max(np.abs(y0_scipy))
        print(f"  round {round_index + 1}: nomsens {t_nomsens * 1e3:8.1f} ms "
              f"({n_samples / t_nomsens / 1e6:6.1f} M samples/s), scipy lfilter x2 "
              f"{t_scipy * 1e3:8.1f} ms ({n_samples / t_scipy / 1e6:6.1f} M samples/s): "
              f"{t_scipy / t_nomsens:4.1f}x; max relative difference {error:.1e}")


def overhead_bench(calls):
    g0, s0 = models()
    rng = np.random.default_rng(2)
    n = 600
    r = np.repeat(rng.choice([-1.0, 1.0], size=n // 50), 50)
    r[:50] = 0.0
    a, b = float(g0.den[1]) * -1, float(g0.num[0])
    y, u = np.zeros(n), np.zeros(n)
    for k in range(1, n):
        y[k] = a * y[k - 1] + 1.1 * b * u[k - 1]
        u[k] = u[k - 1] + 0.1 * (r[k] - y[k])
    kwargs = dict(bootstrap_replicates=50)
    nomsens.assess(r, u, y, g0, s0, **kwargs)  # warm up
    overheads, walls = [], []
    for _ in range(calls):
        start = time.perf_counter()
        result = nomsens.assess(r, u, y, g0, s0, **kwargs)
        wall = time.perf_counter() - start
        walls.append(wall)
        overheads.append(wall - result._compute_seconds)
    print(f"one small assess call ({n} samples, {kwargs['bootstrap_replicates']} bootstrap "
          f"replicates), median of {calls}: wall {statistics.median(walls) * 1e6:.0f} µs, "
          f"Rust {statistics.median(walls) * 1e6 - statistics.median(overheads) * 1e6:.0f} µs, "
          f"Python overhead {statistics.median(overheads) * 1e6:.1f} µs "
          f"(10th-90th percentile {np.percentile(overheads, 10) * 1e6:.1f}-"
          f"{np.percentile(overheads, 90) * 1e6:.1f} µs)")


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=float, default=1e7)
    parser.add_argument("--rounds", type=int, default=2)
    parser.add_argument("--calls", type=int, default=2000)
    args = parser.parse_args()
    nominal_output_bench(int(args.samples), args.rounds)
    overhead_bench(args.calls)


if __name__ == "__main__":
    main()
