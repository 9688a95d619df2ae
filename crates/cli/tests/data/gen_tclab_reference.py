"""Reference for tests/tclab.rs: the nominal output y0 = y - S0 (y - yhat) (eq. 4) and
Ivar per CV of the TCLab set-point runs whose nominal loop is stable, computed here
independently of nomsens.

The offset-free LQ MPC is rebuilt from each run's controller JSON as its data README states
it (Kalman predictor on the disturbance-augmented model, steady-state target, LQR gain from
scipy's solve_discrete_are with state weight C' Qs C and input weight Rs). S0 is never
formed: S0 (y - yhat) is the output of the nominal loop (the controller around its own
model, r = 0) driven by the additive output disturbance v = y - yhat, simulated sample by
sample; yhat is the model driven by the recorded (applied) heater powers. Everything in
deviation variables (u - u_offset, y - y_offset, r - y_offset).

Run from this folder: python3 gen_tclab_reference.py (writes tclab_reference.json).
"""

import json
from pathlib import Path

import numpy as np
from scipy.linalg import solve_discrete_are

RUNS = Path(__file__).resolve().parents[4] / "examples" / "tclab" / "runs"


def controller(c):
    a, b, cc = (np.array(c[k]) for k in ("a", "b", "c"))
    bd, cd = np.array(c["bd"]), np.array(c["cd"])
    n, m = b.shape
    p, nd = cd.shape
    aa = np.block([[a, bd], [np.zeros((nd, n)), np.eye(nd)]])
    ba = np.vstack([b, np.zeros((nd, m))])
    ca = np.hstack([cc, cd])
    k_est = np.array(c["kalman_gain"])
    q = cc.T @ np.array(c["output_weight"]) @ cc
    r = np.array(c["input_weight"])
    x = solve_discrete_are(a, b, q, r)
    k_lqr = np.linalg.solve(r + b.T @ x @ b, b.T @ x @ a)
    target = np.block([[np.eye(n) - a, -b], [cc, np.zeros((p, m))]])

    def law(xa, r_dev):
        x_hat, d_hat = xa[:n], xa[n:]
        rhs = np.concatenate([bd @ d_hat, r_dev - cd @ d_hat])
        s = np.linalg.solve(target, rhs)
        xs, us = s[:n], s[n:]
        return us - k_lqr @ (x_hat - xs)

    def update(xa, u, y):
        return aa @ xa + ba @ u + k_est @ (y - ca @ xa)

    return (a, b, cc), law, update, n + nd


def nominal_response_to_disturbance(model, law, update, na, v):
    """y of the nominal loop (plant = model, r = 0) under the output disturbance v."""
    a, b, cc = model
    x = np.zeros(a.shape[0])
    xa = np.zeros(na)
    out = np.zeros_like(v)
    zero = np.zeros(v.shape[1])
    for k in range(v.shape[0]):
        y = cc @ x + v[k]
        u = law(xa, zero)
        xa = update(xa, u, y)
        x = a @ x + b @ u
        out[k] = y
    return out


def simulate_model(model, u):
    a, b, cc = model
    x = np.zeros(a.shape[0])
    out = np.zeros((u.shape[0], cc.shape[0]))
    for k in range(u.shape[0]):
        out[k] = cc @ x
        x = a @ x + b @ u[k]
    return out


reference = {}
for run in ["sp_aug_pca", "sp_cons_ml1"]:
    c = json.load(open(RUNS / f"{run}.controller.json"))
    data = np.genfromtxt(RUNS / f"{run}.csv", delimiter=",", names=True)
    r = np.column_stack([data["T1_sp"], data["T2_sp"]])
    u = np.column_stack([data["Q1"], data["Q2"]])
    y = np.column_stack([data["T1"], data["T2"]])
    u_off, y_off = np.array(c["u_offset"]), np.array(c["y_offset"])
    model, law, update, na = controller(c)
    y_hat = simulate_model(model, u - u_off) + y_off
    s0_e = nominal_response_to_disturbance(model, law, update, na, y - y_hat)
    y0 = y - s0_e
    ivar = [
        float(np.var(y[:, i] - r[:, i]) / np.var(y0[:, i] - r[:, i])) for i in range(2)
    ]
    reference[run] = {
        "y0": [y0[:, i].tolist() for i in range(2)],
        "yhat": [y_hat[:, i].tolist() for i in range(2)],
        "ivar": ivar,
    }

with open("tclab_reference.json", "w") as f:
    json.dump(reference, f)
