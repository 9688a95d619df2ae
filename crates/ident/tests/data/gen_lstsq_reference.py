"""Reference least-squares solutions on ill-conditioned FIR and ARX regressions.

Writes lstsq_reference.json. The regressors are built exactly as nomsens-ident builds them
(rows from the first sample with a full regressor on) and solved with numpy.linalg.lstsq
(LAPACK gelsd, SVD based: backward stable, independent of our QR). The normal-equation
solution is stored as well, to show what forming PhiᵀPhi costs in accuracy.
Run: python3 gen_lstsq_reference.py (numpy, scipy).
"""
import json

import numpy as np
from scipy.signal import lfilter

rng = np.random.default_rng(20261212)


def arx_regressor(u, y, na, nb, nk):
    first = max(na, nk + nb - 1)
    n = len(y)
    cols = [-y[first - j:n - j] for j in range(1, na + 1)]
    cols += [u[first - nk - i:n - nk - i] for i in range(nb)]
    return np.column_stack(cols), y[first:]


cases = []

# FIR(30) with a thrice-integrated-like input: cond(Phi) around 1e6.
n = 3000
white = rng.standard_normal(n)
u = lfilter([1.0], np.poly([0.99, 0.99, 0.99]), white)
u /= np.std(u)
length, nk = 30, 1
theta_true = rng.standard_normal(length)
phi_clean, _ = arx_regressor(u, np.zeros(n), 0, length, nk)
y = np.zeros(n)
y[nk + length - 1:] = phi_clean @ theta_true
for noise in [1e-9, 1e-3]:
    y_noisy = y + noise * rng.standard_normal(n)
    phi, target = arx_regressor(u, y_noisy, 0, length, nk)
    theta_ls = np.linalg.lstsq(phi, target, rcond=None)[0]
    theta_ne = np.linalg.solve(phi.T @ phi, phi.T @ target)
    s = np.linalg.svd(phi, compute_uv=False)
    resid = target - phi @ theta_ls
    cases.append(dict(
        name=f"fir30_noise{noise:g}", kind="fir", na=0, nb=length, nk=nk,
        u=u.tolist(), y=y_noisy.tolist(), theta_lstsq=theta_ls.tolist(),
        theta_normal_equations=theta_ne.tolist(), condition=float(s[0] / s[-1]),
        norm_phi=float(s[0]), residual_norm=float(np.linalg.norm(resid)),
    ))

# ARX(4, 4, 2) of a slow plant with a slow input: ill-conditioned through the y columns.
n = 4000
u = lfilter([1.0], [1.0, -0.97], rng.standard_normal(n))
a = np.poly([0.97, 0.95, 0.9, 0.85])
b = np.array([0.1, -0.05, 0.02, 0.01])
y = lfilter(np.concatenate([np.zeros(2), b]), a, u) + 1e-6 * rng.standard_normal(n)
phi, target = arx_regressor(u, y, 4, 4, 2)
theta_ls = np.linalg.lstsq(phi, target, rcond=None)[0]
theta_ne = np.linalg.solve(phi.T @ phi, phi.T @ target)
s = np.linalg.svd(phi, compute_uv=False)
cases.append(dict(
    name="arx442_slow", kind="arx", na=4, nb=4, nk=2, u=u.tolist(), y=y.tolist(),
    theta_lstsq=theta_ls.tolist(), theta_normal_equations=theta_ne.tolist(),
    condition=float(s[0] / s[-1]), norm_phi=float(s[0]),
    residual_norm=float(np.linalg.norm(target - phi @ theta_ls)),
))

# FIR(40) with a doubly low-passed input: cond(Phi) around 3e4, inside the range where the
# structured refinement applies, so that it is checked on ill-conditioned data too.
n = 5000
u = lfilter([1.0], np.poly([0.98, 0.97, 0.9]), rng.standard_normal(n))
u /= np.std(u)
length, nk = 40, 0
theta_true = rng.standard_normal(length)
phi_clean, _ = arx_regressor(u, np.zeros(n), 0, length, nk)
y = np.zeros(n)
y[nk + length - 1:] = phi_clean @ theta_true
for noise in [1e-9, 1e-2]:
    y_noisy = y + noise * rng.standard_normal(n)
    phi, target = arx_regressor(u, y_noisy, 0, length, nk)
    theta_ls = np.linalg.lstsq(phi, target, rcond=None)[0]
    theta_ne = np.linalg.solve(phi.T @ phi, phi.T @ target)
    s = np.linalg.svd(phi, compute_uv=False)
    cases.append(dict(
        name=f"fir40_noise{noise:g}", kind="fir", na=0, nb=length, nk=nk,
        u=u.tolist(), y=y_noisy.tolist(), theta_lstsq=theta_ls.tolist(),
        theta_normal_equations=theta_ne.tolist(), condition=float(s[0] / s[-1]),
        norm_phi=float(s[0]), residual_norm=float(np.linalg.norm(target - phi @ theta_ls)),
    ))

with open("lstsq_reference.json", "w") as fh:
    json.dump(dict(generator="gen_lstsq_reference.py", cases=cases), fh)
for c in cases:
    print(c["name"], "cond", f'{c["condition"]:.3e}', "resid", f'{c["residual_norm"]:.3e}')
