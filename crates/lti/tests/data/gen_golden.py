"""Golden vectors for nomsens-lti, from scipy.signal (and python-control for a cross-check).

Run from this folder: `python3 gen_golden.py` writes `golden.json`.
Every system is discretised by ZOH and by Tustin with scipy.signal.cont2discrete; the
step response and the response to a stored pseudo-random input are simulated with
scipy.signal.lfilter on scipy's coefficients; poles, zeros and DC gain come from numpy.
`exact` holds the same quantities computed in 50-digit mpmath (matrix exponential,
Faddeev–LeVerrier characteristic polynomial, Markov-parameter numerator, the bilinear
substitution, and the difference equation), rounded to double at the end.
`exact_step` is independent of any discretisation: the continuous step response at the
sampling instants, y(k·ts) = C·[expm([[A, B], [0, 0]]·k·ts)]₁₂, in 50-digit mpmath,
which the ZOH step response must equal exactly.
"""
import json

import control
import mpmath
import numpy as np
import scipy
import scipy.signal as sig

SYSTEMS = [
    # name, num (descending s), den (descending s), ts
    ("paper_model1", [3.04], [63.1, 1.0], 15.0),
    ("paper_model2", [3.04], [960.0, 33.0, 1.0], 15.0),
    ("paper_model3", [4.0], [80.0, 1.0], 15.0),
    ("lightly_damped", [1.0], [1.0, 0.2, 1.0], 0.5),
    ("integrating", [1.0], [5.0, 1.0, 0.0], 1.0),
    ("non_minimum_phase", [-2.0, 1.0], [3.0, 4.0, 1.0], 0.5),
    ("triple_pole", [1.0], [1.0, 3.0, 3.0, 1.0], 0.3),
    ("fourth_order_zeros", [1.0, 2.0, 5.0], [1.0, 3.0, 5.0, 4.0, 2.0], 0.2),
    ("fifth_order", list(np.poly([-0.5, -1.5])), list(np.real(np.poly([-0.2, -1.0, -2.0 + 1.0j, -2.0 - 1.0j, -4.0]))), 0.25),
    ("butterworth6", None, None, 0.5),
    ("lead_lag_biproper", [2.0, 1.0], [0.5, 1.0], 0.1),
    ("matlab_c2d_example", [10.0], [1.0, 3.0, 10.0], 0.1),
]

N_STEPS = 200
rng = np.random.default_rng(20261212)
U = rng.standard_normal(N_STEPS)
OMEGA_FRACTIONS = [0.001, 0.01, 0.05, 0.1, 0.3, 0.7, 0.95]


def c2d(num, den, ts, method):
    numd, dend, _ = sig.cont2discrete((num, den), ts, method=method)
    numd = np.atleast_1d(np.squeeze(numd))
    return list(map(float, numd)), list(map(float, dend))


def exact_step(num, den, ts, n):
    mpmath.mp.dps = 50
    den = [mpmath.mpf(c) for c in den]
    num = [mpmath.mpf(c) for c in num]
    lead = den[0]
    den = [c / lead for c in den]
    num = [mpmath.mpf(0)] * (len(den) - len(num)) + [c / lead for c in num]
    order = len(den) - 1
    d0 = num[0]
    aug = mpmath.zeros(order + 1, order + 1)
    for j in range(order):
        aug[0, j] = -den[j + 1]
    for i in range(1, order):
        aug[i, i - 1] = 1
    aug[0, order] = 1
    c = [num[j + 1] - d0 * den[j + 1] for j in range(order)]
    step_once = mpmath.expm(aug * ts)
    e = mpmath.eye(order + 1)
    out = []
    for _ in range(n):
        # y(k) = C x(k) + D for a unit step held since t = 0.
        out.append(float(sum(c[j] * e[j, order] for j in range(order)) + d0))
        e = step_once * e
    return out


def mp_canonical(num, den):
    """Controllable canonical form (A, B, C, D) in mpmath of num/den (descending powers)."""
    den = [mpmath.mpf(c) for c in den]
    lead = den[0]
    den = [c / lead for c in den]
    num = [mpmath.mpf(0)] * (len(den) - len(num)) + [mpmath.mpf(c) / lead for c in num]
    n = len(den) - 1
    a = mpmath.zeros(n, n)
    for j in range(n):
        a[0, j] = -den[j + 1]
    for i in range(1, n):
        a[i, i - 1] = 1
    b = mpmath.zeros(n, 1)
    b[0, 0] = 1
    c = mpmath.matrix([[num[j + 1] - num[0] * den[j + 1] for j in range(n)]])
    return a, b, c, num[0]


def mp_charpoly(a):
    """det(zI − A), descending powers, by Faddeev–LeVerrier (fine at 50 digits)."""
    n = a.rows
    coeffs = [mpmath.mpf(1)]
    m = mpmath.zeros(n, n)
    eye = mpmath.eye(n)
    for k in range(1, n + 1):
        m = a * m + coeffs[-1] * eye
        coeffs.append(-sum((a * m)[i, i] for i in range(n)) / k)
    return coeffs


def mp_tf_from_ss(a, b, c, d):
    den = mp_charpoly(a)
    n = a.rows
    h = [d]
    v = b
    for _ in range(n):
        h.append((c * v)[0, 0])
        v = a * v
    num = [sum(den[j] * h[i - j] for j in range(i + 1)) for i in range(n + 1)]
    return num, den


def mp_zoh(num, den, ts):
    a, b, c, d = mp_canonical(num, den)
    n = a.rows
    aug = mpmath.zeros(n + 1, n + 1)
    for i in range(n):
        for j in range(n):
            aug[i, j] = a[i, j] * ts
        aug[i, n] = b[i, 0] * ts
    e = mpmath.expm(aug)
    phi = mpmath.matrix([[e[i, j] for j in range(n)] for i in range(n)])
    gamma = mpmath.matrix([[e[i, n]] for i in range(n)])
    return mp_tf_from_ss(phi, gamma, c, d)


def mp_poly_mul(p, q):
    out = [mpmath.mpf(0)] * (len(p) + len(q) - 1)
    for i, x in enumerate(p):
        for j, y in enumerate(q):
            out[i + j] += x * y
    return out


def mp_tustin(num, den, ts):
    n = len(den) - 1
    c = mpmath.mpf(2) / ts

    def sub(p):
        out = [mpmath.mpf(0)] * (n + 1)
        for i, coef in enumerate(p):
            k = len(p) - 1 - i
            term = [mpmath.mpf(coef) * c ** k]
            for _ in range(k):
                term = mp_poly_mul(term, [1, -1])
            for _ in range(n - k):
                term = mp_poly_mul(term, [1, 1])
            out = [x + y for x, y in zip(out, term)]
        return out

    nz, dz = sub(num), sub(den)
    lead = dz[0]
    return [x / lead for x in nz], [x / lead for x in dz]


def mp_lfilter(num, den, u):
    """Direct evaluation of the difference equation in 50 digits (den monic)."""
    lead = den[0]
    num = [x / lead for x in num]
    den = [x / lead for x in den]
    y = []
    for k in range(len(u)):
        acc = sum(num[i] * u[k - i] for i in range(len(num)) if k - i >= 0)
        acc -= sum(den[j] * y[k - j] for j in range(1, len(den)) if k - j >= 0)
        y.append(acc)
    return y


def exact(num, den, ts, method):
    mpmath.mp.dps = 50
    numd, dend = mp_zoh(num, den, ts) if method == "zoh" else mp_tustin(num, den, ts)
    uu = [mpmath.mpf(float(v)) for v in U]
    return {"num": [float(x) for x in numd], "den": [float(x) for x in dend],
            "step": [float(x) for x in mp_lfilter(numd, dend, [mpmath.mpf(1)] * N_STEPS)],
            "response": [float(x) for x in mp_lfilter(numd, dend, uu)]}


def cplx(values):
    return [[float(np.real(v)), float(np.imag(v))] for v in values]


out = {"scipy": scipy.__version__, "numpy": np.__version__, "control": control.__version__,
       "input": list(map(float, U)), "systems": []}
for name, num, den, ts in SYSTEMS:
    if name == "butterworth6":
        num, den = sig.butter(6, 1.0, analog=True)
        num, den = list(map(float, np.atleast_1d(num))), list(map(float, den))
    entry = {"name": name, "num": list(map(float, num)), "den": list(map(float, den)), "ts": ts}
    for method, key in (("zoh", "zoh"), ("bilinear", "tustin")):
        numd, dend = c2d(num, den, ts, method)
        step = sig.lfilter(numd, dend, np.ones(N_STEPS))
        resp = sig.lfilter(numd, dend, U)
        omegas = [f * np.pi / ts for f in OMEGA_FRACTIONS]
        _, h = sig.freqz(numd, dend, worN=[w * ts for w in omegas])
        entry[key] = {"num": numd, "den": dend, "step": list(map(float, step)),
                      "response": list(map(float, resp)), "omega": omegas, "freq": cplx(h),
                      "exact": exact(num, den, ts, method)}
    # python-control's ZOH as an independent cross-check of scipy's.
    sysd = control.sample_system(control.tf(num, den), ts, method="zoh")
    entry["zoh"]["control_num"] = list(map(float, np.atleast_1d(np.squeeze(sysd.num[0][0]))))
    entry["zoh"]["control_den"] = list(map(float, np.atleast_1d(np.squeeze(sysd.den[0][0]))))
    entry["exact_step"] = exact_step(num, den, ts, N_STEPS)
    entry["poles"] = cplx(np.roots(den))
    entry["zeros"] = cplx(np.roots(num)) if len(num) > 1 else []
    entry["dc_gain"] = float(num[-1] / den[-1]) if den[-1] != 0 else None
    out["systems"].append(entry)

with open("golden.json", "w") as f:
    json.dump(out, f, indent=1)
print(f"wrote {len(out['systems'])} systems")
