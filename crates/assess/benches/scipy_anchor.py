"""The numpy/scipy anchor for benches/nominal_output.rs, on the same machine.

The same pipeline as the bench: y_hat = lfilter(G0, u), e = y - y_hat,
y0 = y - lfilter(S0, e), over 1e6 samples, for S0 of order 2, 8 and 61 (a dense random
stable denominator for 8; for 61 the DMC-like S0 = 1 - G_fir·Q with a first-order Q, as a
transfer function of numerator order 61 over (1 - 0.8 z^-1)), and a bare stream
y0 = y - u (read two, write one). Prints samples per second.
Run: python3 scipy_anchor.py
"""
import time

import numpy as np
from scipy import signal

rng = np.random.default_rng(85)
n = 1_000_000
u = rng.uniform(-1, 1, n)
y = rng.uniform(-1, 1, n)
out = np.empty(n)


def best(f, repeat=7):
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    return n / min(times)


ts = 15.0
a = np.exp(-ts / 63.1)
b = 3.04 * (1 - a)
g_num, g_den = [0.0, b], [1.0, -a]


def pipeline(s_num, s_den):
    def run():
        e = y - signal.lfilter(g_num, g_den, u)
        np.subtract(y, signal.lfilter(s_num, s_den, e), out=out)

    return run


ki = 0.08
loop_den = np.convolve(g_den, [1.0, -1.0])
s2 = (loop_den, loop_den + np.pad(np.convolve(g_num, [ki]), (0, 1)))
poles = np.concatenate([0.9 * np.exp(1j * np.array([0.2, 0.5, 1.0, 2.0]))])
den8 = np.real(np.poly(np.concatenate([poles, poles.conj()])))
s8 = (np.concatenate([[1.0], 0.1 * rng.normal(size=8)]), den8)
h = np.diff(signal.lfilter(g_num, g_den, np.ones(62)))[:60]
fir = np.concatenate([[0.0], h])
alpha = 0.8
q_num, q_den = np.array([1 - alpha, -(1 - alpha) * a]) / b, [1.0, -alpha]
s61 = (np.pad(q_den, (0, 61)) - np.pad(np.convolve(fir, q_num), (0, 1)), q_den)

for name, (s_num, s_den) in [("order 2", s2), ("order 8", s8), ("order 61", s61)]:
    print(f"scipy pipeline, S0 {name}: {best(pipeline(s_num, s_den)) / 1e6:.1f} M samples/s")
print(f"lfilter alone, FIR order 60: {best(lambda: signal.lfilter(fir, [1.0], u)) / 1e6:.1f} M samples/s")
print(f"stream y - u: {best(lambda: np.subtract(y, u, out=out)) / 1e6:.1f} M samples/s")
