"""Reference vectors for the regulation check (`tests/whiteness.rs`): the chi-square
survival function from scipy, and Ljung-Box statistics computed with numpy from the
textbook formula Q = n (n + 2) sum_k rho_k^2 / (n - k), rho_k the sample autocorrelation
(mean removed, normalised by the lag-0 sum).

Run from this folder: python3 gen_ljung_box.py (writes ljung_box.json).
"""

import json

import numpy as np
from scipy import stats

cases = []
for dof in [1, 2, 3, 5, 10, 30, 60, 100]:
    for x in [1e-3, 0.5, 1.0, 2.0, 5.0, 10.0, 30.0, 60.0, 100.0, 200.0]:
        cases.append({"x": x, "dof": dof, "survival": float(stats.chi2.sf(x, dof))})

rng = np.random.default_rng(20261215)
series = []
for kind in ["white", "ar1"]:
    n = 500
    e = rng.standard_normal(n)
    if kind == "ar1":
        x = np.zeros(n)
        for k in range(1, n):
            x[k] = 0.6 * x[k - 1] + e[k]
    else:
        x = e
    for lags in [5, 20]:
        d = x - x.mean()
        denominator = np.dot(d, d)
        rho = np.array([np.dot(d[k:], d[: n - k]) / denominator for k in range(1, lags + 1)])
        q = n * (n + 2) * np.sum(rho**2 / (n - np.arange(1, lags + 1)))
        series.append(
            {
                "kind": kind,
                "lags": lags,
                "values": x.tolist(),
                "statistic": float(q),
                "p_value": float(stats.chi2.sf(q, lags)),
            }
        )

with open("ljung_box.json", "w") as f:
    json.dump({"chi_square": cases, "ljung_box": series}, f)
