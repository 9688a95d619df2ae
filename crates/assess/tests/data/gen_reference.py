"""Reference vectors for nomsens-assess, computed with numpy/scipy.

Writes reference.json with
- `nominal_output`: two cases of y0 = y - S0·(y - G0·u) (eq. 4) by scipy.signal.lfilter,
  a second-order S0 (the paper's model 3.04/(63.1 s + 1) at 15 s under integral control)
  and a random stable S0 of order 20 with a third-order G0 (the blocked kernel);
- `indices`: Ivar (eq. 14, population variances), the biased ACF up to lag 25 and SQR
  (sum and mean) of random signals.
Run: python3 gen_reference.py (numpy, scipy).
"""
import json

import numpy as np
from scipy import signal

rng = np.random.default_rng(20261212)
N = 2500


def poly_from_roots(roots):
    return np.real(np.poly(roots))


def random_stable_den(order):
    roots = []
    while len(roots) < order:
        if order - len(roots) >= 2 and rng.random() < 0.6:
            m = rng.uniform(0.3, 0.95)
            w = rng.uniform(0.1, 2.5)
            roots += [m * np.exp(1j * w), m * np.exp(-1j * w)]
        else:
            roots.append(rng.uniform(-0.6, 0.95))
    return poly_from_roots(roots)


def case_paper():
    ts = 15.0
    a = np.exp(-ts / 63.1)
    b = 3.04 * (1 - a)
    # G0 = b z^-1 / (1 - a z^-1); integral controller C = ki / (1 - z^-1).
    g_num, g_den = np.array([0.0, b]), np.array([1.0, -a])
    ki = 0.08
    c_num, c_den = np.array([ki]), np.array([1.0, -1.0])
    loop_num = np.convolve(g_num, c_num)
    loop_den = np.convolve(g_den, c_den)
    # S0 = 1 / (1 + G0 C) = loop_den / (loop_den + loop_num).
    s_den = loop_den + np.pad(loop_num, (0, len(loop_den) - len(loop_num)))
    s_num = loop_den
    return "paper_second_order", g_num, g_den, s_num, s_den


def case_high_order():
    g_den = random_stable_den(3)
    g_num = np.concatenate([[0.0], rng.normal(size=3)])
    s_den = random_stable_den(20)
    s_num = np.concatenate([[1.0], 0.3 * rng.normal(size=20)])
    return "random_order_20", g_num, g_den, s_num, s_den


cases = []
for name, g_num, g_den, s_num, s_den in (case_paper(), case_high_order()):
    u = np.cumsum(rng.normal(size=N)) * 0.1 + rng.normal(size=N)
    y = signal.lfilter(g_num * 1.2, g_den, u) + 0.1 * rng.normal(size=N)
    y_hat = signal.lfilter(g_num, g_den, u)
    y0 = y - signal.lfilter(s_num, s_den, y - y_hat)
    cases.append(
        dict(
            name=name,
            model_num=list(g_num),
            model_den=list(g_den),
            sensitivity_num=list(s_num),
            sensitivity_den=list(s_den),
            input=list(u),
            output=list(y),
            model_output=list(y_hat),
            nominal_output=list(y0),
        )
    )

n = 1000
r = np.repeat(rng.uniform(-1, 1, size=10), n // 10)
y = r + signal.lfilter([0.3], [1, -1.6, 0.8], rng.normal(size=n))
y0 = r + signal.lfilter([0.3], [1, -0.7], rng.normal(size=n))
base = y0 + 0.01 * rng.normal(size=n)
max_lag = 25
e = y - r
ec = e - e.mean()
acf = [float(np.dot(ec[: n - k], ec[k:]) / np.dot(ec, ec)) for k in range(max_lag + 1)]
indices = dict(
    set_point=list(r),
    output=list(y),
    nominal_output=list(y0),
    base_output=list(base),
    ivar=float(np.var(y - r) / np.var(y0 - r)),
    max_lag=max_lag,
    acf_output=acf,
    acf_band=1.96 / np.sqrt(n),
    sqr_sum=float(np.sum((y0 - base) ** 2)),
    sqr_mean=float(np.mean((y0 - base) ** 2)),
)

with open("reference.json", "w") as f:
    json.dump(dict(nominal_output=cases, indices=indices), f)
