"""The Python side of benches/mimo_dmc_step.rs: one control step of the multivariable DMC
on the Shell heavy-oil fractionator (top 3 x 3 of the Shell Control Problem, Prett and
Garcia 1988: top and side end points and bottoms reflux temperature against top draw,
side draw and bottoms reflux duty; minutes), sampled every 4 min, P = 30, M = 5, N = 120,
unit CV weights and move suppressions.

Everything here is built independently of the Rust code: the step coefficients from the
continuous step responses K (1 - exp(-(n Ts - theta)/tau)) (a zero-order hold is exact for
a step), the plant by the modified z-transform of each first-order element with its
fractional dead time, the law from numpy.

Timed, per step, over the scenario's 300 samples (best of 5):
  * numpy: the unconstrained closed form du = K_r (r - y) - G past_moves (the same step
    as MimoDmc::step), with the past moves shifted in place (best, and median, of 200);
  * OSQP and clarabel from Python on the constrained step's QP (the formulation of
    crates/mpc/src/qp.rs: the planned inputs as variables, box and rate bounds as rows),
    set up once and updated per step (q and the bounds; OSQP warm-started, at 1e-6
    tolerances, clarabel at its defaults), each step also
    forming the free response with numpy. Both replay the same measured outputs (those of
    the loop under the reference solution), so every step solves the QP the Rust
    controller solves.

Run: python3 crates/mpc/benches/mimo_dmc_step_reference.py   (pip install numpy scipy
clarabel osqp). Prints microseconds per step. With --write-reference PATH it also writes
the closed-loop set-points, outputs and inputs of both controllers (the constrained one
solved by clarabel at tight tolerances) for tests/shell_dmc.rs.
"""

import json
import sys
import time

import clarabel
import numpy as np
import osqp
import scipy.sparse as sp

TS = 4.0
P, M, N = 30, 5, 120
# (gain, time constant, dead time) in minutes; rows = outputs y1, y2, y3, columns = u1, u2, u3.
SHELL = [
    [(4.05, 50.0, 27.0), (1.77, 60.0, 28.0), (5.88, 50.0, 27.0)],
    [(5.39, 50.0, 18.0), (5.72, 60.0, 14.0), (6.90, 40.0, 15.0)],
    [(4.38, 33.0, 20.0), (4.42, 44.0, 22.0), (7.20, 19.0, 0.0)],
]
NY, NU = 3, 3
CV_WEIGHTS = np.ones(NY)
MOVE_SUPPRESSIONS = np.ones(NU)
# The constrained case: the Shell problem's |u| <= 0.5 and a move limit of 0.05 per sample.
U_MAX = 0.5
DU_MAX = 0.05
N_SAMPLES = 300
REPEATS = 5
# The numpy loop takes about 1.5 ms: many runs, so that the median is a stable figure to set
# beside criterion's median.
NUMPY_REPEATS = 200


def setpoint():
    r = np.zeros((N_SAMPLES, NY))
    r[5:, 0] = 0.5
    r[60:, 1] = -0.5
    r[150:, 0] = -0.3
    r[200:, 2] = 0.3
    return r


def step_coefficients():
    """s[i, j, n] for n = 0..N."""
    n = np.arange(N + 1) * TS
    s = np.zeros((NY, NU, N + 1))
    for i in range(NY):
        for j in range(NU):
            k, tau, theta = SHELL[i][j]
            s[i, j] = np.where(n > theta, k * (1.0 - np.exp(-(n - theta) / tau)), 0.0)
    return s


def law():
    s = step_coefficients()
    sat = lambda n: np.minimum(n, N)
    a = np.zeros((P * NY, M * NU))
    for t in range(1, P + 1):
        for l in range(M):
            if t > l:
                a[(t - 1) * NY:t * NY, l * NU:(l + 1) * NU] = s[:, :, sat(t - l)]
    q = np.tile(CV_WEIGHTS, P)
    lam = np.tile(MOVE_SUPPRESSIONS, M)
    h = a.T @ (q[:, None] * a) + np.diag(lam)
    gain_full = np.linalg.solve(h, a.T * q[None, :])
    k = gain_full[:NU]
    k_r = k.reshape(NU, P, NY).sum(axis=1)
    # Free response f = y + F past, past = [du_j(k-1..k-N+1) for j], F[(t-1) NY + i, j (N-1) + n-1]
    # = s_ij(n + t) - s_ij(n).
    f = np.zeros((P * NY, NU * (N - 1)))
    for t in range(1, P + 1):
        for i in range(NY):
            for j in range(NU):
                nn = np.arange(1, N)
                f[(t - 1) * NY + i, j * (N - 1):(j + 1) * (N - 1)] = s[i, j, sat(nn + t)] - s[i, j, nn]
    g = k @ f
    return {"a": a, "q": q, "lam": lam, "k_r": k_r, "g": g, "f": f, "gain_full": gain_full}


class Plant:
    """The Shell top 3 x 3 by the modified z-transform of each element (fractional delay)."""

    def __init__(self):
        self.a = np.zeros((NY, NU))
        self.b1 = np.zeros((NY, NU))
        self.b2 = np.zeros((NY, NU))
        self.d = np.zeros((NY, NU), dtype=int)
        for i in range(NY):
            for j in range(NU):
                k, tau, theta = SHELL[i][j]
                whole = int(np.floor(theta / TS + 1e-12))
                frac = theta - whole * TS
                a = np.exp(-TS / tau)
                self.a[i, j] = a
                self.b1[i, j] = k * (1.0 - np.exp(-(TS - frac) / tau))
                self.b2[i, j] = k * (np.exp(-(TS - frac) / tau) - a)
                self.d[i, j] = whole
        self.x = np.zeros((NY, NU))
        self.u_hist = np.zeros((64, NU))  # u(k-1), u(k-2), ...

    def output(self):
        return self.x.sum(axis=1)

    def advance(self, u):
        self.u_hist[1:] = self.u_hist[:-1]
        self.u_hist[0] = u
        for i in range(NY):
            for j in range(NU):
                d = self.d[i, j]
                self.x[i, j] = (self.a[i, j] * self.x[i, j] + self.b1[i, j] * self.u_hist[d, j]
                                + self.b2[i, j] * self.u_hist[d + 1, j])


class Qp:
    """The constrained step's QP in the planned inputs z (qp.rs): 1/2 z'Hz + c'z."""

    def __init__(self, c):
        a = c["a"]
        width = M * NU
        d = np.eye(width)
        for col in range(NU, width):
            d[col, col - NU] = -1.0
        # Delta u = D z - E u_prev, so A Delta u = (A D) z - A E u_prev.
        self.a_in = a @ d
        self.h = self.a_in.T @ (c["q"][:, None] * self.a_in) + d.T @ (c["lam"][:, None] * d)
        self.wt = self.a_in.T * c["q"][None, :]
        self.first = a[:, :NU]
        self.lam0 = c["lam"][:NU]
        self.d = d
        self.f = c["f"]

    def linear_term(self, y, r, past, u_prev):
        free = np.tile(y, P) + self.f @ past
        g = free - self.first @ u_prev
        e = np.tile(r, P) - g
        lin = -self.wt @ e
        lin[:NU] -= self.lam0 * u_prev
        return lin

    def rate_bounds(self, u_prev):
        lo = np.full(M * NU, -DU_MAX)
        hi = np.full(M * NU, DU_MAX)
        lo[:NU] -= -u_prev
        hi[:NU] += u_prev
        return lo, hi


def closed_form_step(c, y, r, past):
    """du and the shifted past moves (in place)."""
    du = c["k_r"] @ (r - y) - c["g"] @ past.ravel()
    past[:, 1:] = past[:, :-1]
    past[:, 0] = du
    return du


def run_unconstrained(c):
    plant = Plant()
    past = np.zeros((NU, N - 1))
    u = np.zeros(NU)
    r = setpoint()
    ys, us = [], []
    for k in range(N_SAMPLES):
        y = plant.output()
        u = u + closed_form_step(c, y, r[k], past)
        plant.advance(u)
        ys.append(y.copy())
        us.append(u.copy())
    return np.array(ys), np.array(us)


class ClarabelQp:
    def __init__(self, qp, tight=False):
        width = M * NU
        eye = np.eye(width)
        self.g = np.vstack([eye, -eye, qp.d, -qp.d])
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False
        if tight:
            settings.tol_gap_abs = settings.tol_gap_rel = 1e-12
            settings.tol_feas = 1e-12
            settings.tol_ktratio = 1e-10
        self.solver = clarabel.DefaultSolver(
            sp.csc_matrix(np.triu(qp.h)), np.zeros(width), sp.csc_matrix(self.g),
            np.zeros(4 * width), [clarabel.NonnegativeConeT(4 * width)], settings)

    def solve(self, lin, lo, hi):
        width = M * NU
        b = np.concatenate([np.full(width, U_MAX), np.full(width, U_MAX), hi, -lo])
        self.solver.update(q=lin, b=b)
        sol = self.solver.solve()
        return np.array(sol.x[:NU]), str(sol.status)


class OsqpQp:
    def __init__(self, qp):
        width = M * NU
        self.a = sp.csc_matrix(np.vstack([np.eye(width), qp.d]))
        self.solver = osqp.OSQP()
        self.solver.setup(P=sp.csc_matrix(np.triu(qp.h)), q=np.zeros(width), A=self.a,
                          l=np.concatenate([np.full(width, -U_MAX), np.full(width, -DU_MAX)]),
                          u=np.concatenate([np.full(width, U_MAX), np.full(width, DU_MAX)]),
                          verbose=False, warm_starting=True, polishing=False,
                          eps_abs=1e-6, eps_rel=1e-6, max_iter=100_000)

    def solve(self, lin, lo, hi):
        width = M * NU
        self.solver.update(q=lin, l=np.concatenate([np.full(width, -U_MAX), lo]),
                           u=np.concatenate([np.full(width, U_MAX), hi]))
        res = self.solver.solve()
        return np.array(res.x[:NU]), res.info.status


def run_constrained(c, solver, measured=None):
    """The constrained loop; with `measured` the outputs are replayed instead of simulated."""
    qp = Qp(c)
    plant = Plant()
    past = np.zeros((NU, N - 1))
    u = np.zeros(NU)
    r = setpoint()
    ys, us = [], []
    for k in range(N_SAMPLES):
        y = plant.output() if measured is None else measured[k]
        lin = qp.linear_term(y, r[k], past.ravel(), u)
        lo, hi = qp.rate_bounds(u)
        u_new, status = solver.solve(lin, lo, hi)
        if "olved" not in status:
            raise RuntimeError(f"step {k}: {status}")
        du = u_new - u
        past[:, 1:] = past[:, :-1]
        past[:, 0] = du
        u = u_new
        if measured is None:
            plant.advance(u)
        ys.append(y.copy())
        us.append(u.copy())
    return np.array(ys), np.array(us)


def best_of(f, repeats=REPEATS):
    return timings(f, repeats)[0]


def timings(f, repeats):
    """The fastest and the median of `repeats` runs of f, in microseconds per step."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        f()
        times.append(time.perf_counter() - t0)
    times.sort()
    return times[0] / N_SAMPLES * 1e6, times[len(times) // 2] / N_SAMPLES * 1e6


def main():
    c = law()
    y_unc, u_unc = run_unconstrained(c)
    y_con, u_con = run_constrained(c, ClarabelQp(Qp(c), tight=True))
    binding = np.sum(np.any(np.abs(np.abs(u_con) - U_MAX) < 1e-7, axis=1)
                     | np.any(np.abs(np.abs(np.diff(u_con, axis=0, prepend=0.0)) - DU_MAX) < 1e-7, axis=1))
    if "--write-reference" in sys.argv:
        path = sys.argv[sys.argv.index("--write-reference") + 1]
        with open(path, "w") as fh:
            json.dump({
                "sample_time": TS, "prediction_horizon": P, "control_horizon": M,
                "model_horizon": N, "model": SHELL, "cv_weights": CV_WEIGHTS.tolist(),
                "move_suppressions": MOVE_SUPPRESSIONS.tolist(), "u_max": U_MAX,
                "du_max": DU_MAX, "setpoint": setpoint().tolist(),
                "unconstrained": {"y": y_unc.tolist(), "u": u_unc.tolist()},
                "constrained": {"y": y_con.tolist(), "u": u_con.tolist()},
            }, fh)
        print(f"wrote {path}")
    r = setpoint()

    def numpy_loop():
        past = np.zeros((NU, N - 1))
        for k in range(N_SAMPLES):
            closed_form_step(c, y_unc[k], r[k], past)

    print(f"steps: {N_SAMPLES}; constrained steps with a bound binding: {binding}")
    fastest, median = timings(numpy_loop, NUMPY_REPEATS)
    print(f"numpy unconstrained closed form: {fastest:.2f} us/step "
          f"(median of {NUMPY_REPEATS} runs: {median:.2f})")
    # The solvers' agreement with the tight reference in closed loop (each on its own loop:
    # replaying another loop's outputs would integrate any difference of the moves), as a
    # check that they solve the QP; then the timing on the replayed outputs, without the
    # plant's simulation.
    for name, make in [("OSQP", lambda: OsqpQp(Qp(c))), ("clarabel", lambda: ClarabelQp(Qp(c)))]:
        _, u = run_constrained(c, make())
        print(f"{name} (Python) closed loop: max |u - reference| = {np.abs(u - u_con).max():.1e}")
        print(f"{name} (Python) constrained step: "
              f"{best_of(lambda: run_constrained(c, make(), measured=y_con)):.2f} us/step")


if __name__ == "__main__":
    main()
