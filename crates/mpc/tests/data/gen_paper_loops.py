"""Closed-loop spectral radius of the paper's six loops (Tables 1-3) under both weight
conventions with the literal Table 2 numbers; writes paper_loops.json.

Independent of the Rust crate's realisation: the DMC is written in the past-*input* form.
With the impulse coefficients h_n = s_n - s_{n-1} (n = 1..N, zero beyond N) and the future
input held at u(k-1), the free response is f_i = sum_n h_n u_pred(k+i-n) and the model
output yhat(k) = sum_n h_n u(k-n); the bias law is du = K (r - f - (y - yhat)). The law is
linear in [u(k-1), ..., u(k-N), y, r], so its coefficients are found by evaluating it on
unit vectors; the closed loop has states [plant x, u(k-1..k-N)] and its eigenvalues come
from numpy.linalg.eigvals. N is derived as the crate documents it: the smallest n from
which |s_m - s_inf| <= tol * max|s| holds, tol = 1e-9.
Run: python3 gen_paper_loops.py  (numpy, scipy).
"""
import json

import numpy as np
import scipy.signal as sig

TS = 15.0
TOL = 1e-9
MODELS = {
    "model1": ([3.04], [63.1, 1.0]),
    "model2": ([3.04], [960.0, 33.0, 1.0]),
    "model3": ([4.0], [80.0, 1.0]),
}
SCENARIOS = [("bs", 50000.0, "model1"), ("bf", 100.0, "model1"), ("m2s", 50000.0, "model2"),
             ("m2f", 100.0, "model2"), ("m3s", 50000.0, "model3"), ("m3f", 100.0, "model3")]


def zoh_ss(name):
    num, den = MODELS[name]
    a, b, c, d, _ = sig.cont2discrete(sig.tf2ss(num, den), TS, method="zoh")
    return a, b, c


def model_horizon(a, b, c):
    # Step response long enough to be far past settling (as in the crate: 2*ln(tol*1e-3)/ln(rho)).
    rho = max(abs(np.linalg.eigvals(a)))
    length = a.shape[0] + 2 + 2 * int(np.ceil(np.log(TOL * 1e-3) / np.log(rho)))
    x = np.zeros((a.shape[0], 1))
    s = []
    for _ in range(length + 1):
        s.append(float((c @ x)[0, 0]))
        x = a @ x + b
    s = np.array(s)
    final = float((c @ np.linalg.solve(np.eye(a.shape[0]) - a, b))[0, 0])
    scale = max(abs(final), max(abs(s)))
    bad = np.nonzero(abs(s - final) > TOL * scale)[0]
    return int(bad[-1]) + 1, s


def law(s, n, p, m, q, lam):
    h = np.diff(s[: n + 1])  # h[n-1] = s_n - s_{n-1}, n = 1..N
    A = np.zeros((p, m))
    for i in range(1, p + 1):
        for j in range(m):
            if i - j >= 1:
                A[i - 1, j] = s[min(i - j, n)]
    K = np.linalg.solve(q * A.T @ A + lam * np.eye(m), q * A.T)[0]

    def du(past_u, y, r):
        # past_u[t-1] = u(k-t), t = 1..N.
        def u_at(offset):  # u(k + offset), offset < 0 known, offset >= 0 held at u(k-1)
            return past_u[-offset - 1] if offset < 0 else past_u[0]
        f = np.array([sum(h[t - 1] * u_at(i - t) for t in range(1, n + 1)) for i in range(1, p + 1)])
        yhat = sum(h[t - 1] * past_u[t - 1] for t in range(1, n + 1))
        return float(K @ (r - f - (y - yhat)))

    coef_u = np.array([du(np.eye(n)[t], 0.0, 0.0) for t in range(n)])
    coef_y = du(np.zeros(n), 1.0, 0.0)
    return coef_u, coef_y


def spectral_radius(plant, coef_u, coef_y, n):
    a, b, c = zoh_ss(plant)
    npl = a.shape[0]
    big = np.zeros((npl + n, npl + n))
    # u(k) = u(k-1) + coef_u . U + coef_y * y, y = c x.
    u_row = np.zeros(npl + n)
    u_row[:npl] = coef_y * c[0]
    u_row[npl:] = coef_u
    u_row[npl] += 1.0
    big[:npl, :npl] = a
    big[:npl, :] += np.outer(b[:, 0], u_row)
    big[npl, :] = u_row
    for t in range(1, n):
        big[npl + t, npl + t - 1] = 1.0
    return float(max(abs(np.linalg.eigvals(big))))


def main():
    a, b, c = zoh_ss("model1")
    n, s = model_horizon(a, b, c)
    out = {"model_horizon": n}
    for convention in ["linear", "squared"]:
        for name, move_suppression, plant in SCENARIOS:
            q, lam = 550.0, move_suppression
            if convention == "squared":
                q, lam = q * q, lam * lam
            coef_u, coef_y = law(s, n, 32, 8, q, lam)
            out[f"{convention}_{name}"] = spectral_radius(plant, coef_u, coef_y, n)
    with open("paper_loops.json", "w") as f:
        json.dump(out, f, indent=1)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
