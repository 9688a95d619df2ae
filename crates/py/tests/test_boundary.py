"""The boundary itself: contiguous float64 signals are read in place, and the GIL is
released while the numerics run."""

import threading
import time

import numpy as np

import nomsens
from nomsens import _signal


def test_contiguous_float64_is_not_copied_and_others_are_converted_once():
    x = np.linspace(0.0, 1.0, 1000)
    assert _signal(x, "u") is x
    column = x.reshape(-1, 1)
    assert np.shares_memory(_signal(column, "u"), x)
    strided = np.linspace(0.0, 1.0, 2000)[::2]
    converted = _signal(strided, "u")
    assert converted.flags["C_CONTIGUOUS"] and not np.shares_memory(converted, strided)
    assert _signal(x.astype(np.float32), "u").dtype == np.float64


def test_the_gil_is_released_during_the_nominal_output():
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=15.0)
    s0 = nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=550.0,
                     move_suppression=15778.794187655858, weight_convention="linear").sensitivity()
    rng = np.random.default_rng(3)
    u, y = rng.standard_normal(5_000_000), rng.standard_normal(5_000_000)
    done = threading.Event()
    span = []

    def work():
        start = time.perf_counter()
        nomsens.nominal_output(u, y, g0, s0)
        span.append((start, time.perf_counter()))
        done.set()

    worker = threading.Thread(target=work)
    ticks = []
    worker.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
    worker.join()
    start, end = span[0]
    inside = [t for t in ticks if start <= t <= end]
    # Holding the GIL, the call would stop this loop for its whole length.
    gaps = np.diff([start, *inside, end])
    assert gaps.max() < 0.5 * (end - start), (gaps.max(), end - start, len(inside))
