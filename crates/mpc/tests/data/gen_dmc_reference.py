"""Independent DMC reference for nomsens-mpc's tests (writes dmc_reference.json).

A textbook DMC written from scratch in numpy: the classic free-response vector
Yhat[j] = yhat(k+j|k), j = 0..N+P, updated by Yhat += s*du then shifted (the last entry
held), the dynamic matrix A[i, j] = s_{i-j+1}, the gain K = first row of
(q A'A + lam I)^-1 q A', and the bias d = y - Yhat[0] (or a filtered bias).
The Rust crate uses a different arithmetic (a closed form over a ring buffer of past
moves), so agreement to 1e-10 checks the algebra, not a transcription.

Models are discretised with scipy's cont2discrete (ZOH) at ts = 15 s; the plant runs its
difference equation. Timing: y(k) measured, then u(k) computed and held.
Run: python3 gen_dmc_reference.py  (numpy, scipy).
"""
import json

import numpy as np
import scipy.signal as sig

TS = 15.0
MODELS = {
    "model1": ([3.04], [63.1, 1.0]),
    "model2": ([3.04], [960.0, 33.0, 1.0]),
    "model3": ([4.0], [80.0, 1.0]),
}


# Dead times, in whole samples, of the delayed variants ("model2_delayed" = Model 2 with
# 30 s = 2 samples of dead time).
DELAYS = {"model2_delayed": ("model2", 2)}


def zoh(name):
    base, delay = DELAYS.get(name, (name, 0))
    num, den = MODELS[base]
    numd, dend, _ = sig.cont2discrete((num, den), TS, method="zoh")
    numd = np.ravel(numd)
    # Pad to the denominator's length: descending powers of z equal ascending powers of z^-1.
    numd = np.concatenate([np.zeros(len(dend) - len(numd)), numd])
    dend = np.asarray(dend, dtype=float)
    # A dead time of d samples multiplies the numerator by z^-d.
    numd = np.concatenate([np.zeros(delay), numd])
    dend = np.concatenate([dend, np.zeros(delay)])
    return numd, dend


class DifferenceEquation:
    """y(k) = sum b[i] u(k-i) - sum_{j>=1} a[j] y(k-j), b[0] = 0 (strictly proper)."""

    def __init__(self, b, a):
        assert b[0] == 0.0
        self.b = b / a[0]
        self.a = a / a[0]
        self.u_hist = np.zeros(len(b))
        self.y_hist = np.zeros(len(a))

    def output(self):
        # u_hist[i] = u(k-i) for i >= 1 once advance() has shifted; y_hist[j] = y(k-j).
        return float(self.b[1:] @ self.u_hist[1:] - self.a[1:] @ self.y_hist[1:])

    def advance(self, y_now, u_now):
        self.u_hist = np.roll(self.u_hist, 1)
        self.u_hist[1] = u_now
        self.u_hist[0] = 0.0
        self.y_hist = np.roll(self.y_hist, 1)
        self.y_hist[1] = y_now
        self.y_hist[0] = 0.0


def step_coefficients(b, a, n):
    return sig.lfilter(b, a, np.ones(n + 1))  # s[0] = 0, s[n] at index n


def dmc_run(case, setpoint, disturbance):
    bm, am = zoh(case["model"])
    bp, ap = zoh(case["plant"])
    P, M, N = case["P"], case["M"], case["N"]
    if case["convention"] == "linear":
        q, lam = case["cv_weight"], case["move_suppression"]
    else:
        q, lam = case["cv_weight"] ** 2, case["move_suppression"] ** 2
    s = step_coefficients(bm, am, N)
    s_ext = np.array([s[min(j, N)] for j in range(N + P + 1)])
    A = np.zeros((P, M))
    for i in range(1, P + 1):
        for j in range(M):
            if i - j >= 1:
                A[i - 1, j] = s[min(i - j, N)]
    K = np.linalg.solve(q * A.T @ A + lam * np.eye(M), q * A.T)[0]

    n = len(setpoint)
    yhat_vec = np.zeros(N + P + 1)
    plant = DifferenceEquation(bp, ap)
    u_prev, d = 0.0, 0.0
    alpha = case["filter_gain"]
    u_rec, y_rec = [], []
    for k in range(n):
        y = plant.output() + disturbance[k]
        if alpha is None:
            d = y - yhat_vec[0]
        else:
            d = d + alpha * (y - yhat_vec[0] - d)
        if case["preview"]:
            target = np.array([setpoint[min(k + i, n - 1)] for i in range(1, P + 1)])
        else:
            target = np.full(P, setpoint[k])
        e = target - yhat_vec[1:P + 1] - d
        du = float(K @ e)
        u = u_prev + du
        yhat_vec = yhat_vec + s_ext * du
        yhat_vec = np.concatenate([yhat_vec[1:], yhat_vec[-1:]])
        plant.advance(y - disturbance[k], u)
        u_prev = u
        u_rec.append(u)
        y_rec.append(y)
    return dict(gain=K.tolist(), step=s[1:].tolist(), input=u_rec, output=y_rec)


def main():
    n = 600
    setpoint = np.zeros(n)
    for start, level in [(10, 1.0), (110, -0.5), (210, 2.0), (330, 0.0), (450, 1.5)]:
        setpoint[start:] = level
    no_disturbance = np.zeros(n)
    step_disturbance = np.zeros(n)
    step_disturbance[380:] = 0.3
    base = dict(P=32, M=8, N=80, cv_weight=550.0, model="model1", filter_gain=None, preview=False)
    cases = [
        dict(base, name="linear_fast_plant1", plant="model1", convention="linear",
             move_suppression=100.0, disturbance=False),
        dict(base, name="linear_fast_plant3_disturbed", plant="model3", convention="linear",
             move_suppression=100.0, disturbance=True),
        dict(base, name="linear_slow_plant2", plant="model2", convention="linear",
             move_suppression=50000.0, disturbance=False),
        dict(base, name="squared_slow_plant2_filtered_preview", plant="model2",
             convention="squared", move_suppression=50000.0, disturbance=True,
             filter_gain=0.5, preview=True),
        dict(base, name="linear_model2_delayed_controller_disturbed", model="model2_delayed",
             plant="model2_delayed", convention="linear", move_suppression=3000.0,
             disturbance=True),
    ]
    out = dict(sample_time=TS, setpoint=setpoint.tolist(), step_disturbance=step_disturbance.tolist(),
               cases=[])
    for case in cases:
        dist = step_disturbance if case["disturbance"] else no_disturbance
        result = dmc_run(case, setpoint, dist)
        out["cases"].append(dict(case, **result))
    with open("dmc_reference.json", "w") as f:
        json.dump(out, f, indent=1)


if __name__ == "__main__":
    main()
