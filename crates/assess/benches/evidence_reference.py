"""The matched Ivar in numpy/scipy, against the Rust estimator in the same run.

A faithful numpy implementation of ``nomsens_assess::mismatch_evidence`` for one SISO
record of one segment (src/evidence/: the set-point-driven first stage, the instrumental
variables with the AR prefilter chosen by BIC, its refinements, the FIR with its Laguerre
tail, the index as a quadratic form, Politis and White's block length, the joint
moving-block bootstrap with its interval widened by t_ν/z (dof.rs), and the step-noise
of the model error), vectorised as a numpy programmer would write it: the Grams of the
lagged designs as matrix products (BLAS) of the designs formed in chunks of rows (faster
in numpy than the Rust route, one ``np.dot`` per diagonal with the edge terms by a
cumulative sum, which is kept as ``gram_diagonals``), the designs' products with a signal
as one ``np.dot`` per lag, filters by ``scipy.signal.lfilter``, products with
coefficients by ``np.convolve``, the bootstrap as one matrix product of draw counts with
the blocks' sums. The bootstrap's generator is numpy's, so the interval agrees with
Rust's only loosely; the point index θ̂ (the raw index) before the bootstrap is checked
to 1e-6 relative.

The loop is the bench's (benches/evidence.rs): the example ``evidence_timing`` generates
it with tests/common's ``integral_loop`` and writes it for this script. Each round runs
numpy once and the Rust example once, alternately, and the table gives the medians.

Run from the workspace root:
    python3 crates/assess/benches/evidence_reference.py [--rounds 5] [--sizes 100000 1000000]
        [--settings product default]

``product`` is the product's settings (EvidenceSettings::for_model of the paper's model:
L_g 15 and a tail of two Laguerre functions); ``default`` the bench's (L_g 30, no tail).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

# One thread each by default (EVIDENCE_THREADS to change it): numpy's BLAS and the Rust
# estimator's rayon pool, core for core; on a shared machine numpy's threaded BLAS is also
# the slower of the two.
THREADS = os.environ.get("EVIDENCE_THREADS", "1")
for variable in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(variable, THREADS)

import numpy as np  # noqa: E402
from scipy.signal import lfilter, ss2tf  # noqa: E402
from scipy.stats import norm, t as student_t  # noqa: E402

FIRST_STAGE_LAGS = 10
FIRST_STAGE_TAILS = (6, 12, 18, 24)
FIRST_STAGE_FOLDS = 10
SAMPLES_PER_PARAMETER = 10
MAX_SUB_BLOCKS = 1 << 12
MAX_RULE_LAGS = 2000
DEFAULT_SEED = 0x006E6F6D73656E73


# ---------------------------------------------------------------------------------------
# Signals and designs. A design is a list of parts (signal, first lag, lag count, first
# column) and a constant column (None for ones, else a signal at lag 0); every signal
# reads as zero before sample 0, the rows are t0..n.


def laguerre_forms(x, pole, k):
    """The K undelayed Laguerre forms of x (basis.rs)."""
    forms = []
    if k == 0:
        return forms
    w = lfilter([np.sqrt(1.0 - pole * pole)], [1.0, -pole], x)
    forms.append(w)
    for _ in range(1, k):
        w = lfilter([-pole, 1.0], [1.0, -pole], w)
        forms.append(w)
    return forms


class Design:
    def __init__(self, signal, forms, first_lag, fir, constant=None):
        self.parts = [(signal, first_lag, fir, 0)]
        for k, f in enumerate(forms):
            self.parts.append((f, first_lag + fir, 1, fir + k))
        self.columns = fir + len(forms) + 1
        self.constant = constant
        self.first_lag, self.fir, self.forms = first_lag, fir, forms
        self.signal = signal


def shifted_dot(f, sf, g, sg, t0, n):
    first = max(sf, sg, t0)
    if first >= n:
        return 0.0
    return float(np.dot(f[first - sf:n - sf], g[first - sg:n - sg]))


def lagged_gram(f, fa, fl, g, gb, gl, t0, n, out, r0, c0):
    """out[r0 + a − fa, c0 + b − gb] += Σ_(t0 ≤ t < n) f(t − a)·g(t − b) (lags.rs)."""
    d_min = gb - (fa + fl - 1)
    d_max = (gb + gl - 1) - fa
    for d in range(d_min, d_max + 1):
        a_min = max(fa, gb - d)
        a_max = min(fa + fl - 1, gb + gl - 1 - d)
        if a_min > a_max:
            continue
        total = shifted_dot(f, a_min, g, a_min + d, t0, n)
        count = a_max - a_min + 1
        sums = np.full(count, total)
        if count > 1:
            k = np.arange(1, count)

            def product(t):
                i, j = t - a_min, t - a_min - d
                ok = (i >= 0) & (j >= 0)
                return np.where(ok, f[np.maximum(i, 0)] * g[np.maximum(j, 0)], 0.0)

            sums[1:] += np.cumsum(product(t0 - k) - product(n - k))
        a = np.arange(a_min, a_max + 1)
        out[r0 + a - fa, c0 + a + d - gb] += sums


def lagged_cross(f, fa, fl, e, t0, n):
    return np.array([shifted_dot(f, a, e, 0, t0, n) for a in range(fa, fa + fl)])


def lagged_sum(f, fa, fl, t0, n):
    c = np.concatenate([[0.0], np.cumsum(f)])
    out = np.empty(fl)
    for i, a in enumerate(range(fa, fa + fl)):
        first = max(a, t0)
        out[i] = c[n - a] - c[first - a] if first < n else 0.0
    return out


ROWS = 16384


def design_rows(A, t0, t1):
    """The design's rows t0..t1 formed explicitly (zero before sample 0)."""
    m = np.empty((t1 - t0, A.columns))
    for f, la, na, col in A.parts:
        for i, a in enumerate(range(la, la + na)):
            lo = max(t0, a)
            m[:lo - t0, col + i] = 0.0
            m[lo - t0:, col + i] = f[lo - a:t1 - a]
    m[:, -1] = 1.0 if A.constant is None else A.constant[t0:t1]
    return m


def gram_blas(A, B, t0, n):
    """Aᵀ·B over rows t0..n as matrix products of the designs formed in chunks of rows:
    faster in numpy than gram_diagonals (the Rust route, one np.dot per diagonal)."""
    out = np.zeros((A.columns, B.columns))
    for c0 in range(t0, n, ROWS):
        c1 = min(c0 + ROWS, n)
        ma = design_rows(A, c0, c1)
        mb = ma if B is A else design_rows(B, c0, c1)
        out += ma.T @ mb
    return out


def gram_diagonals(A, B, t0, n):
    """Aᵀ·B over rows t0..n by diagonals (lags.rs)."""
    out = np.zeros((A.columns, B.columns))
    ca, cb = A.columns - 1, B.columns - 1
    for fa, la, na, col_a in A.parts:
        for fb, lb, nb, col_b in B.parts:
            lagged_gram(fa, la, na, fb, lb, nb, t0, n, out, col_a, col_b)
        if B.constant is None:
            out[col_a:col_a + na, cb] += lagged_sum(fa, la, na, t0, n)
        else:
            out[col_a:col_a + na, cb] += lagged_cross(fa, la, na, B.constant, t0, n)
    for fb, lb, nb, col_b in B.parts:
        if A.constant is None:
            out[ca, col_b:col_b + nb] += lagged_sum(fb, lb, nb, t0, n)
        else:
            out[ca, col_b:col_b + nb] += lagged_cross(fb, lb, nb, A.constant, t0, n)
    if A.constant is None and B.constant is None:
        out[ca, cb] += n - t0
    elif A.constant is None or B.constant is None:
        c = A.constant if A.constant is not None else B.constant
        out[ca, cb] += c[t0:].sum()
    else:
        out[ca, cb] += np.dot(A.constant[t0:], B.constant[t0:])
    return out


gram = gram_blas


def cross(A, e, t0, n):
    out = np.zeros(A.columns)
    for f, la, na, col in A.parts:
        out[col:col + na] += lagged_cross(f, la, na, e, t0, n)
    out[-1] += e[t0:].sum() if A.constant is None else np.dot(A.constant[t0:], e[t0:])
    return out


def apply(A, theta):
    """A·θ at every sample (the FIR part by convolution)."""
    n = len(A.signal)
    out = np.full(n, theta[-1]) if A.constant is None else theta[-1] * A.constant
    h = np.zeros(A.first_lag + A.fir)
    h[A.first_lag:] = theta[:A.fir]
    out += np.convolve(A.signal, h)[:n]
    lag = A.first_lag + A.fir
    for k, f in enumerate(A.forms):
        out[lag:] += theta[A.fir + k] * f[:n - lag]
    return out


def block_sums(A, w, sub, n_sub):
    """Sums of each column times w over the sub-blocks (w is zero outside the rows)."""
    n = len(w)
    out = np.zeros((A.columns, n_sub))
    pad = n_sub * sub - n

    def blocks(x):
        return np.concatenate([x, np.zeros(pad)]).reshape(n_sub, sub).sum(axis=1)

    for f, la, na, col in A.parts:
        for i, a in enumerate(range(la, la + na)):
            prod = np.zeros(n)
            prod[a:] = f[:n - a] * w[a:]
            out[col + i] = blocks(prod)
    out[-1] = blocks(w if A.constant is None else A.constant * w)
    return out


def settling_samples(pole):
    """The nominal loop's 1 % settling from its slowest mode, at least twice the first
    stage's lags (instruments.rs)."""
    least = 2 * (FIRST_STAGE_LAGS + 1)
    if not 0.0 < pole < 1.0:
        return least
    return max(int(np.ceil(np.log(0.01) / np.log(pole))), least)


def deal_folds(n, block):
    """Blocks of `block` samples dealt to the folds in turn (instruments.rs)."""
    block = max(min(max(block, -(-n // (64 * FIRST_STAGE_FOLDS))), n // (2 * FIRST_STAGE_FOLDS)), 1)
    folds = [[] for _ in range(FIRST_STAGE_FOLDS)]
    for b, t0 in enumerate(range(0, n, block)):
        folds[b % FIRST_STAGE_FOLDS].append((t0, min(t0 + block, n)))
    return folds


def pinv(m):
    return np.linalg.pinv(m, rcond=1e-12)


def ridge_solve(g, c):
    p = g.shape[0]
    for relative in (1e-12, 1e-10, 1e-8):
        ridge = max(relative * np.trace(g) / p, np.finfo(float).tiny)
        try:
            lower = np.linalg.cholesky(g + ridge * np.eye(p))
        except np.linalg.LinAlgError:
            continue
        return np.linalg.solve(lower.T, np.linalg.solve(lower, c))
    raise RuntimeError("first stage not definite")


def noise_model(v, t0, max_order):
    """The AR polynomial by BIC (noise.rs)."""
    n = len(v)
    if max_order == 0:
        return np.array([1.0])
    first = max(max_order, t0)
    count = n - first
    if count < 10 * max_order:
        return np.array([1.0])
    # The Gram of lags 0..=max_order: lag 0 against itself and the lags the least squares.
    lags = Design(v, [], 0, max_order + 1)
    full = gram(lags, lags, first, n)
    g, c, total = full[1:-1, 1:-1], -full[1:-1, 0], float(full[0, 0])
    nf = float(count)
    if not (total > 0 and np.isfinite(total)):
        return np.array([1.0])
    best = (nf * np.log(total / nf), np.array([1.0]))
    for order in range(1, max_order + 1):
        try:
            lower = np.linalg.cholesky(g[:order, :order])
        except np.linalg.LinAlgError:
            continue
        theta = np.linalg.solve(lower.T, np.linalg.solve(lower, c[:order]))
        rss = total - theta @ c[:order]
        if not rss > 0:
            continue
        bic = nf * np.log(rss / nf) + order * np.log(nf)
        if bic < best[0]:
            best = (bic, np.concatenate([[1.0], theta]))
    return best[1]


def politis_white(s):
    n = len(s)
    if n < 16:
        return 1.0
    nf = float(n)
    c = s - s.mean()
    max_lag = min(MAX_RULE_LAGS, n // 4)

    def acov(k):
        return float(np.dot(c[:n - k], c[k:])) / nf

    r0 = acov(0)
    if not r0 > 0:
        return 1.0
    kn = max(5, int(np.ceil(np.sqrt(np.log10(nf)))))
    bound = 2.0 * np.sqrt(np.log10(nf) / nf)
    r = [r0]
    run, m_hat = 0, None
    for k in range(1, max_lag + 1):
        r.append(acov(k))
        if abs(r[k] / r0) < bound:
            run += 1
            if run == kn:
                m_hat = k - kn
                break
        else:
            run = 0
    if m_hat is None:
        m_hat = max_lag // 2
    big_m = min(max(2 * m_hat, 1), max_lag)
    while len(r) <= big_m:
        r.append(acov(len(r)))
    k = np.arange(1, big_m + 1)
    t = k / big_m
    lam = np.where(t <= 0.5, 1.0, np.where(t <= 1.0, 2.0 * (1.0 - t), 0.0))
    rk = np.array(r[1:big_m + 1])
    g = np.sum(2.0 * lam * k * rk)
    spectrum = r0 + np.sum(2.0 * lam * rk)
    d = 4.0 / 3.0 * spectrum * spectrum
    if not d > 0:
        return 1.0
    return max(np.cbrt(2.0 * g * g / d) * np.cbrt(nf), 1.0)


def t_widening(series, block, confidence):
    """The interval's widening t_ν(q)/z(q) (dof.rs): ν Satterthwaite's effective number of
    the series' sums over consecutive blocks of `block` samples (the last one shorter)."""
    count = -(-len(series) // block)
    padded = np.zeros(count * block)
    padded[:len(series)] = series
    squares_each = np.square(padded.reshape(count, block).sum(axis=1))
    squares, fourths = squares_each.sum(), np.square(squares_each).sum()
    if not (np.isfinite(squares) and np.isfinite(fourths)) or fourths <= 0:
        return 1.0
    ratio = squares / np.sqrt(fourths)
    dof = min(max(3.0 * ratio * ratio - 2.0, 1.0), count)
    q = 1.0 - (1.0 - confidence) / 2.0
    return max(student_t.ppf(q, dof) / norm.ppf(q), 1.0)


def laguerre_impulses(pole, k):
    if k == 0:
        return np.zeros((0, 0)), 0
    horizon = 64
    while True:
        pulse = np.zeros(horizon)
        pulse[0] = 1.0
        responses = np.array(laguerre_forms(pulse, pole, k))
        energy = np.cumsum(responses ** 2, axis=1)
        reached = energy >= 1.0 - 1e-4
        if reached[:, -1].all():
            window = int(np.max(np.argmax(reached, axis=1))) + 1
            return responses[:, :window], window
        if horizon >= 100_000:
            return responses, horizon
        horizon = min(2 * horizon, 100_000)


# ---------------------------------------------------------------------------------------
# The estimator.


def mismatch_evidence(r, u, y, yhat, y0, s0_tf, radius, st, seed=DEFAULT_SEED):
    n = len(r)
    k_tail, pole = st["tail_functions"], st["tail_pole"]
    parameters = n // SAMPLES_PER_PARAMETER
    l_g = min(st["model_error_length"], max((parameters - 1) // 1 - k_tail, 0))
    pg = l_g + k_tail + 1
    nb = l_g + k_tail
    sy = 1.0 / max(np.abs(r).max(), np.abs(y).max(), np.abs(yhat).max(), np.abs(y0).max())
    su = 1.0 / np.abs(u).max()
    e = (y - yhat) * sy
    a = (y - r) * sy
    error_variance = float(np.var(a))
    us = u * su

    # Stage 1: the set-point-driven part of u.
    first_pole = min(max(radius, 0.0), 0.999)
    rs = r * sy
    rs = rs - rs[0]  # the set-point's moves (instruments.rs)
    # The number of Laguerre forms by BIC, n·ln(RSS/n) + k·ln n, on the full fit; each
    # sample's fitted value from the fit without its fold (instruments.rs).
    all_forms = laguerre_forms(rs, first_pole, FIRST_STAGE_TAILS[-1])
    full = Design(rs, all_forms, 0, FIRST_STAGE_LAGS)
    folds = deal_folds(n, settling_samples(first_pole))
    fold_grams, fold_crosses = [], []
    for fold in folds:
        g = np.zeros((full.columns, full.columns))
        c = np.zeros(full.columns)
        for t0, t1 in fold:
            rows = design_rows(full, t0, t1)
            g += rows.T @ rows
            c += rows.T @ us[t0:t1]
        fold_grams.append(g)
        fold_crosses.append(c)
    full_gram, full_cross = sum(fold_grams), sum(fold_crosses)
    squares = float(np.dot(us, us))
    best = None
    for tail in FIRST_STAGE_TAILS:
        k = FIRST_STAGE_LAGS + tail
        if best is not None and k > parameters:
            break
        columns = list(range(k)) + [full.columns - 1]
        c = full_cross[columns]
        coef = ridge_solve(full_gram[np.ix_(columns, columns)], c)
        rss = max(squares - float(coef @ c), np.finfo(float).tiny * max(squares, 1.0))
        criterion = k * np.log(n) + n * np.log(rss / n)
        if best is None or criterion < best[0]:
            best = (criterion, columns)
    columns = best[1]
    u0 = np.zeros(n)
    for fold, g, c in zip(folds, fold_grams, fold_crosses):
        if not fold:
            continue
        coef = ridge_solve((full_gram - g)[np.ix_(columns, columns)], (full_cross - c)[columns])
        for t0, t1 in fold:
            u0[t0:t1] = design_rows(full, t0, t1)[:, columns] @ coef

    x = Design(us, laguerre_forms(us, pole, k_tail), 1, l_g)
    z = Design(u0, laguerre_forms(u0, pole, k_tail), 1, l_g)
    gain = pinv(gram(z, x, 0, n))

    # Stages 2 and 3.
    theta = gain @ cross(z, e, 0, n)
    filtered = None
    equation_theta = theta.copy()
    for _ in range(st["refinements"]):
        residual = e - apply(x, theta)
        poly = noise_model(residual, 0, st["noise_order"])
        if len(poly) == 1:
            filtered = None
            break
        order = len(poly) - 1

        def pf(s):
            return lfilter(poly, [1.0], s)

        xf = Design(pf(x.signal), [pf(f) for f in x.forms], 1, l_g)
        zf = Design(pf(z.signal), [pf(f) for f in z.forms], 1, l_g)
        ef = pf(e)
        t0 = order
        gain = pinv(gram(zf, xf, t0, n))
        equation_theta = gain @ cross(zf, ef, t0, n)
        dc = poly.sum()
        to_level = 1.0 / dc if abs(dc) >= 0.1 else 0.0
        theta = equation_theta.copy()
        theta[-1] *= to_level
        gain[-1, :] *= to_level
        filtered = (xf, zf, ef, t0)
    if filtered is not None:
        xf, zf, ef, t0 = filtered
        residual = np.zeros(n)
        residual[t0:] = (ef - apply(xf, equation_theta))[t0:]
        instruments = zf
    else:
        residual = e - apply(x, theta)
        instruments, t0 = z, 0

    # Stage 4: the index as a quadratic form.
    s0u = lfilter(s0_tf[0], s0_tf[1], us)
    s01 = lfilter(s0_tf[0], s0_tf[1], np.ones(n))
    phi = Design(s0u, laguerre_forms(s0u, pole, k_tail), 1, l_g, constant=s01)
    h = gram(phi, phi, 0, n)
    b = cross(phi, a, 0, n)
    s = cross(phi, np.ones(n), 0, n)
    a_sum, a_squares = a.sum(), float(np.dot(a, a))
    total = a_sum - s @ theta
    variance = ((a_squares - 2.0 * b @ theta + theta @ h @ theta) - total * total / n) / n
    nominal_error = a - apply(phi, theta)
    nominal_error -= nominal_error.mean()
    gradient_part = cross(phi, nominal_error, 0, n) / n

    # Stage 5: the block length and the bootstrap.
    block = 1.0
    widening = 1.0
    if variance > 0:
        scale = 2.0 * error_variance / (variance * variance)
        w = gain.T @ (gradient_part * scale)
        influence = residual * apply(instruments, w)
        if t0 > 0:
            influence[:t0] = 0.0
        own = politis_white(influence)
        block = max(block, own)
        widening = t_widening(influence, min(max(int(np.ceil(own)), 1), max(n // 20, 1)),
                              st["confidence"])
    block = min(max(int(np.ceil(block)), 1), max(n // 20, 1))
    sub = max(block // 4, 1, -(-n // MAX_SUB_BLOCKS))
    per_block = max(-(-block // sub), 1)
    n_sub = -(-n // sub)
    changes = gain @ block_sums(instruments, residual, sub, n_sub)
    changes -= changes.mean(axis=1, keepdims=True)
    index_scores = block_sums(phi, nominal_error, sub, n_sub)
    centred = (h - np.outer(s, s) / n) / n

    per_block = min(max(per_block, 1), max(n_sub, 1))
    draws = -(-n_sub // per_block)
    starts = max(n_sub - per_block, 0) + 1
    replicates = st["replicates"]
    rng = np.random.default_rng(seed)
    picks = rng.integers(0, starts, size=(replicates, draws))
    counts = np.bincount((picks + starts * np.arange(replicates)[:, None]).ravel(),
                         minlength=replicates * starts).reshape(replicates, starts)
    counts = counts.astype(float)

    def window_sums(series):
        p = np.concatenate([np.zeros((series.shape[0], 1)), np.cumsum(series, axis=1)], axis=1)
        return p[:, per_block:per_block + starts] - p[:, :starts]

    delta = counts @ window_sums(changes).T
    q = counts @ window_sums(index_scores).T
    d = -2.0 * np.sum(delta * q, axis=1) / n + np.einsum("ri,ij,rj->r", delta, centred, delta)
    # D*'s spread about its median widened for its degrees of freedom (dof.rs).
    centre = np.sort(d)[len(d) // 2]
    denominator = variance - (centre + widening * (d - centre))
    with np.errstate(divide="ignore"):
        thetas = np.where(denominator > 0, error_variance / denominator, np.inf)
    raw_index = error_variance / variance
    alpha = 1.0 - st["confidence"]
    index, lower, upper = np.quantile(thetas, [0.5, alpha / 2.0, 1.0 - alpha / 2.0])

    # The model error's step noise (its covariance from the replicates).
    cov = delta[:, :nb].T @ delta[:, :nb] / replicates
    impulses, tail_window = laguerre_impulses(pole, k_tail)
    window = l_g + tail_window
    basis = np.zeros((window, nb))
    basis[:l_g, :l_g] = np.eye(l_g) * (su / sy)
    if k_tail:
        basis[l_g:, l_g:] = impulses.T * (su / sy)
    steps = np.cumsum(basis, axis=0)
    step_noise = max(float(np.trace(steps @ cov @ steps.T)), 0.0)
    return {
        "raw_index": raw_index, "index": index, "lower": lower, "upper": upper,
        "block_length": sub * per_block, "model_error_length": l_g,
        "step_noise": step_noise,
    }


# ---------------------------------------------------------------------------------------
# The comparison.


def build_example():
    command = ["cargo", "build", "--release", "-p", "nomsens-assess", "--example",
               "evidence_timing", "--message-format=json-render-diagnostics"]
    out = subprocess.run(command, check=True, stdout=subprocess.PIPE, text=True).stdout
    for line in out.splitlines():
        message = json.loads(line)
        if message.get("reason") == "compiler-artifact" and message.get("executable") \
                and message["target"]["name"] == "evidence_timing":
            return message["executable"]
    raise RuntimeError("no evidence_timing executable")


def run_rust(exe, n, settings, prefix=None):
    command = [exe, str(n), "1", settings] + ([prefix] if prefix else [])
    env = dict(os.environ, RAYON_NUM_THREADS=THREADS)
    return json.loads(subprocess.run(command, check=True, stdout=subprocess.PIPE,
                                     text=True, env=env).stdout)


def load(prefix):
    meta = json.load(open(prefix + ".json"))
    n = meta["n"]
    r, u, y, yhat, y0 = np.fromfile(prefix + ".f64", dtype="<f8").reshape(5, n)
    s0 = meta["s0"]
    num, den = ss2tf(np.array(s0["a"]), np.array(s0["b"]), np.array(s0["c"]),
                     np.array(s0["d"]))
    return (r, u, y, yhat, y0, (num[0], den), meta["spectral_radius"]), meta["settings"]


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--rounds", type=int, default=5)
    parser.add_argument("--sizes", type=int, nargs="+", default=[100_000, 1_000_000])
    parser.add_argument("--settings", nargs="+", default=["product", "default"])
    parser.add_argument("--exe", help="the evidence_timing executable (default: build it)")
    args = parser.parse_args()
    exe = args.exe or build_example()
    print(f"cores {os.cpu_count()}, threads {THREADS} (numpy's BLAS, Rust's rayon), "
          f"load average before {os.getloadavg()}", flush=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for settings in args.settings:
            for n in args.sizes:
                prefix = os.path.join(tmp, f"loop_{settings}_{n}")
                first = run_rust(exe, n, settings, prefix)
                data, st = load(prefix)
                reference = mismatch_evidence(*data, st)
                relative = abs(reference["raw_index"] / first["raw_index"] - 1.0)
                print(f"{settings} n={n}: raw index numpy {reference['raw_index']:.12g}, "
                      f"Rust {first['raw_index']:.12g}, relative difference {relative:.1e}; "
                      f"index {reference['index']:.5g} / {first['index']:.5g}, interval "
                      f"[{reference['lower']:.5g}, {reference['upper']:.5g}] / "
                      f"[{first['lower']:.5g}, {first['upper']:.5g}], block "
                      f"{reference['block_length']} / {first['block_length']}", flush=True)
                if not relative <= 1e-6:
                    sys.exit(f"the raw indices differ by {relative:.1e} (tolerance 1e-6)")
                numpy_s, rust_s, ratios = [], [], []
                for _ in range(args.rounds):
                    start = time.perf_counter()
                    mismatch_evidence(*data, st)
                    t_numpy = time.perf_counter() - start
                    t_rust = run_rust(exe, n, settings)["seconds"][0]
                    numpy_s.append(t_numpy)
                    rust_s.append(t_rust)
                    ratios.append(t_numpy / t_rust)
                rows.append((settings, n, statistics.median(numpy_s),
                             statistics.median(rust_s), statistics.median(ratios), relative))
    print(f"load average after {os.getloadavg()}")
    print(f"\n{'settings':<9} {'n':>9} {'numpy s':>9} {'Rust s':>9} {'ratio':>7} "
          f"{'raw rel':>8}   (medians of {args.rounds} alternating rounds)")
    for settings, n, t_numpy, t_rust, ratio, relative in rows:
        print(f"{settings:<9} {n:>9} {t_numpy:>9.3f} {t_rust:>9.4f} {ratio:>7.1f} "
              f"{relative:>8.1e}")


if __name__ == "__main__":
    main()
