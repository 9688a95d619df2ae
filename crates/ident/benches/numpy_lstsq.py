"""numpy reference timings for benches/lstsq.rs: FIR(200) from 1e5 and 1e6 samples.

Rebuilds exactly the bench's signals (SplitMix64 of seed + index, see `uniform` in
lstsq.rs), forms the same regressor (rows t >= nk + L - 1, nk = 1, L = 200) and times, in
one run on the same data: numpy.linalg.lstsq (LAPACK gelsd), a dense Householder QR
(numpy.linalg.qr + triangular solve) and the normal equations (Cholesky solve of PhiᵀPhi).
It prints the solutions' differences too, so the accuracy of each can be compared.
Run: python3 benches/numpy_lstsq.py [n ...]   (default: 100000 1000000)
"""
import sys
import time

import numpy as np
import scipy.linalg
from scipy.signal import lfilter

GOLDEN = np.uint64(0x9E3779B97F4A7C15)


def uniform(seed, n):
    with np.errstate(over="ignore"):
        z = np.uint64(seed) + (np.arange(1, n + 1, dtype=np.uint64) * GOLDEN)
        z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
        z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
        z = z ^ (z >> np.uint64(31))
    return 2.0 * ((z >> np.uint64(11)).astype(np.float64) * (1.0 / 2.0**53)) - 1.0


def fir_data(n):
    u = uniform(1, n)
    noise = uniform(2, n)
    b = 0.97 ** np.arange(200) * np.cos(0.05 * np.arange(200))
    y = lfilter(np.concatenate([[0.0], b]), [1.0], u) + 0.01 * noise
    return u, y, b


def regressor(u, y, length, nk):
    first = nk + length - 1
    n = len(u)
    phi = np.empty((n - first, length))
    for i in range(length):
        phi[:, i] = u[first - nk - i:n - nk - i]
    return phi, y[first:]


def timed(f):
    t = time.perf_counter()
    out = f()
    return out, time.perf_counter() - t


for n in [int(a) for a in sys.argv[1:]] or [100_000, 1_000_000]:
    u, y, b = fir_data(n)
    print(f"n = {n}: u[:3] = {u[:3]}, sum(u) = {u.sum():.15e}")
    phi, target = regressor(u, y, 200, 1)
    theta_ls, t_ls = timed(lambda: np.linalg.lstsq(phi, target, rcond=None)[0])

    def qr_solve():
        q, r = np.linalg.qr(phi)
        return scipy.linalg.solve_triangular(r, q.T @ target)

    theta_qr, t_qr = timed(qr_solve)

    def normal_equations():
        g = phi.T @ phi
        return scipy.linalg.cho_solve(scipy.linalg.cho_factor(g), phi.T @ target)

    theta_ne, t_ne = timed(normal_equations)
    rel = lambda a: np.linalg.norm(a - theta_ls) / np.linalg.norm(theta_ls)
    print(f"  lstsq (gelsd)        {t_ls:8.3f} s")
    print(f"  dense QR             {t_qr:8.3f} s   rel. diff to lstsq {rel(theta_qr):.2e}")
    print(f"  normal equations     {t_ne:8.3f} s   rel. diff to lstsq {rel(theta_ne):.2e}")
    print(f"  max |theta - b_true| {np.max(np.abs(theta_ls - b)):.2e}")
