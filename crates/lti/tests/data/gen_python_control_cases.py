"""Reference vectors for the python-control ports (crates/lti/tests/python_control_*.rs).

Run from this folder with python-control 0.10.2, slycot 0.7.1, scipy 1.17.1 and numpy
2.4.6 installed (`pip install control==0.10.2 slycot scipy numpy`):
`python3 gen_python_control_cases.py` writes the four python_control_*.json files.

Every case names the python-control test it ports, as file::Class::function in
python-control's control/tests/. The systems are the tests' own; the expected values are
what python-control (and scipy, which its sample_system calls) computes for them here,
beside the tests' literal expectations where the tests state numbers. Nothing of
python-control's test code is used: each case is rebuilt from its stated systems.

Conventions: matrices are lists of rows; polynomials are python-control's, descending
powers of s or z; complex numbers are [re, im]; `ts` is the sample time in seconds.
"""
import json
from itertools import permutations

import control as ct
import numpy as np
import scipy
import scipy.signal as sig
import slycot

HEADER = {
    "generator": "gen_python_control_cases.py",
    "python_control": ct.__version__,
    "slycot": slycot.__version__,
    "scipy": scipy.__version__,
    "numpy": np.__version__,
}


def mat(m):
    return [[float(x) for x in row] for row in np.atleast_2d(np.asarray(m, dtype=float))]


def cplx(v):
    return [[float(np.real(x)), float(np.imag(x))] for x in np.ravel(v)]


def cmat(m):
    m = np.atleast_2d(m)
    return [[[float(np.real(x)), float(np.imag(x))] for x in row] for row in m]


def poly(p):
    return [float(x) for x in np.atleast_1d(np.asarray(p, dtype=float))]


def ss_dict(sys):
    return {"a": mat(sys.A) if sys.nstates else [], "b": mat(sys.B) if sys.nstates else [],
            "c": mat(sys.C) if sys.nstates else [], "d": mat(sys.D),
            "n_inputs": sys.ninputs, "n_outputs": sys.noutputs}


def tf_siso(sys):
    return {"num": poly(sys.num[0][0]), "den": poly(sys.den[0][0])}


def write(name, cases):
    with open(name, "w") as f:
        json.dump({**HEADER, "cases": cases}, f, separators=(",", ":"))
        f.write("\n")


# ---------------------------------------------------------------- minreal
def minreal_cases():
    cases = []
    a = [[-2, 0.5, 0], [0.5, -0.3, 0], [0, 0, -0.1]]
    b = [[0.3, -1.3], [0.1, 0.], [1.0, 0.0]]
    c = [[0., 0.1, 0.0], [-0.3, -0.2, 0.0]]
    d = [[0., -0.8], [-0.3, 0.]]
    ts = 0.5
    sysc = ct.ss(a, b, c, d)
    sysd = ct.sample_system(sysc, ts)
    red = sysd.minreal()
    cases.append({
        "name": "unobservable_third_state",
        "source": "minreal_test.py::TestMinreal::testMinrealSS, statesp_test.py::TestStateSpace::test_minreal",
        "kind": "continuous_ss_zoh", "ts": ts, "system": ss_dict(sysc), "discrete": ss_dict(sysd),
        "peer_order": int(red.nstates),
        "peer_poles": cplx(np.sort_complex(np.linalg.eigvals(red.A))),
        # The test's literal continuous eigenvalues, 7 significant digits.
        "literal_continuous_poles": [-2.136154, -0.1638459],
    })

    # Random systems: the brute-force test's seed and order of draws.
    np.random.seed(5)
    brute = []
    for n, m, p in permutations(range(1, 6), 3):
        s = ct.rss(n, p, m)
        sd = ct.sample_system(s, 0.1)
        brute.append({"system": ss_dict(s), "discrete": ss_dict(sd),
                      "peer_order": int(s.minreal().nstates),
                      "peer_discrete_order": int(sd.minreal().nstates)})
    cases.append({"name": "brute_force_random", "source": "minreal_test.py::TestMinreal::testMinrealBrute",
                  "kind": "random_batch", "ts": 0.1, "batch": brute})

    s = ct.tf('s')
    ts = 0.1
    for name, source, h, hr in [
        ("near_cancellation_1e-11", "xferfcn_test.py::TestXferFcn::test_minreal, minreal_test.py::TestMinreal::testMinrealtf",
         (s + 1) * (s + 2.00000000001) / (s + 2) / (s**2 + s + 1), (s + 1) / (s**2 + s + 1)),
        ("feedback_cancellation", "xferfcn_test.py::TestXferFcn::test_minreal_2",
         ct.feedback(6205 / (s * (s**2 + 13 * s + 1281)), 1) / (1 / (s + 5)), 6205 / (s**2 + 8 * s + 1241)),
        ("unit_ratio", "xferfcn_test.py::TestXferFcn::test_minreal_3",
         ct.tf([1, 1], [1, 1]), ct.tf([1], [1])),
    ]:
        hm = h.minreal()
        cases.append({
            "name": name, "source": source, "kind": "continuous_tf_zoh", "ts": ts,
            "tf": tf_siso(h), "peer_reduced": tf_siso(hm), "literal_reduced": tf_siso(hr),
            "peer_reduced_zoh": tf_siso(ct.sample_system(hm, ts)),
        })

    T = 0.01
    z = ct.tf([1, 0], [1], T)
    h = (z - 1.00000000001) * (z + 1.0000000001) / (z**2 - 1)
    cases.append({
        "name": "unit_circle_near_cancellation", "source": "xferfcn_test.py::TestXferFcn::test_minreal_4",
        "kind": "discrete_tf", "ts": T, "tf": tf_siso(h), "peer_reduced": tf_siso(h.minreal()),
        # python-control's state-space minreal (slycot tb01pd) of the same system.
        "peer_ss_order": int(ct.ss(h).minreal().nstates),
    })
    h = ct.tf([1, 1], [1, 1], 1.0)
    cases.append({
        "name": "unit_ratio_discrete", "source": "xferfcn_test.py::TestXferFcn::test_minreal_3",
        "kind": "discrete_tf", "ts": 1.0, "tf": tf_siso(h), "peer_reduced": tf_siso(h.minreal()),
        "peer_ss_order": int(ct.ss(h).minreal().nstates),
    })
    g = ct.ss([], [], [], [[1]], 1.0)
    cases.append({"name": "static_gain", "source": "statesp_test.py::TestStateSpace::test_minreal_static_gain",
                  "kind": "discrete_ss", "ts": 1.0, "system": ss_dict(g), "peer_order": int(g.minreal().nstates)})
    g = ct.ss(np.zeros((3, 3)), np.zeros((3, 4)), np.zeros((5, 3)), np.zeros((5, 4)), 1.0)
    cases.append({"name": "useless_states", "source": "statesp_test.py::TestStateSpace::test_remove_useless_states",
                  "kind": "discrete_ss", "ts": 1.0,
                  "system": {"a": mat(np.zeros((3, 3))), "b": mat(np.zeros((3, 4))), "c": mat(np.zeros((5, 3))),
                             "d": mat(np.zeros((5, 4))), "n_inputs": 4, "n_outputs": 5},
                  "peer_order": int(g.minreal().nstates)})
    write("python_control_minreal.json", cases)


# ---------------------------------------------------------------- c2d
SYS322 = ([[-3., 4., 2.], [-1., -3., 0.], [2., 5., 3.]], [[1., 4.], [-3., -3.], [-2., 1.]],
          [[4., 2., -3.], [1., 4., 3.]], [[-2., 4.], [0., 1.]])


def c2d_cases():
    cases = []
    for label, sys in [("double_integrator_a", ct.ss([[0., 1.], [0., 0.]], [[0.], [1.]], [[1., 0.]], 0.)),
                       ("double_integrator_b", ct.ss([[0., 0.], [1., 0.]], [[1.], [0.]], [[0., 1.]], 0.))]:
        for h in (0.1, 0.5, 1, 2):
            sd = ct.sample_system(sys, h, method='zoh')
            cases.append({"name": f"{label}_h{h}", "source": "discrete_test.py::TestDiscrete::test_sample_ss",
                          "kind": "ss", "method": "zoh", "ts": float(h), "system": ss_dict(sys),
                          "peer": ss_dict(sd)})
    for h in (0.1, 0.5, 1, 2):
        sys = ct.tf(1, [1, 0, 0])
        cases.append({"name": f"double_integrator_tf_h{h}", "source": "discrete_test.py::TestDiscrete::test_sample_tf",
                      "kind": "tf", "method": "zoh", "ts": float(h), "tf": tf_siso(sys),
                      "peer": tf_siso(ct.sample_system(sys, h, method='zoh')),
                      "peer_poles": [], "peer_dc_gain": None})
    # dt=True (a discrete system of unspecified sample time) is sampled at 1.
    for num, den in [([1], [1, 1]), ([1, 2], [1, 3]), ([1, 2], [3, 4, 5])]:
        for dt in (1.0, 0.1, 2.0):
            for method, ours in (("zoh", "zoh"), ("bilinear", "tustin")):
                sys = ct.tf(num, den)
                sd = ct.sample_system(sys, dt, method=method)
                cases.append({"name": f"tf{num}/{den}_dt{dt}_{method}",
                              "source": "discrete_test.py::test_c2d_matched", "kind": "tf", "method": ours,
                              "ts": dt, "tf": tf_siso(sys), "peer": tf_siso(sd),
                              "peer_poles": cplx(sd.poles()), "peer_dc_gain": float(np.real(sd(1)))})
    for name, sysc in [("siso_tf1", ct.tf([1, 1], [1, 2, 1])), ("siso_tf1c", ct.tf([1, 1], [1, 0.2, 1]))]:
        for method, ours in (("zoh", "zoh"), ("bilinear", "tustin")):
            sd = ct.sample_system(sysc, 1, method=method)
            cases.append({"name": f"{name}_{method}", "source": "discrete_test.py::TestDiscrete::test_sample_system",
                          "kind": "tf", "method": ours, "ts": 1.0, "tf": tf_siso(sysc), "peer": tf_siso(sd),
                          "peer_poles": cplx(sd.poles()), "peer_dc_gain": float(np.real(sd(1)))})
    sysc = ct.ss(*SYS322)
    for dt in (1.0, 0.1):
        for method, ours in (("zoh", "zoh"), ("bilinear", "tustin")):
            sd = ct.sample_system(sysc, dt, method=method)
            cases.append({"name": f"mimo_ss1_dt{dt}_{method}",
                          "source": "discrete_test.py::TestDiscrete::test_sample_system (dt 1), fixture mimo_ss1d (dt 0.1)",
                          "kind": "ss", "method": ours, "ts": dt, "system": ss_dict(sysc), "peer": ss_dict(sd)})
    write("python_control_c2d.json", cases)


# ---------------------------------------------------------------- conversions
def conversion_cases():
    cases = []
    cases.append({"name": "ss2tf_siso", "source": "xferfcn_test.py::TestXferFcn::test_ss2tf",
                  "kind": "ss2tf", "system": ss_dict(ct.ss([[-4, -1], [-1, -4]], [[1], [3]], [[3, 1]], 0)),
                  "literal_num": [[[6., 14.]]], "literal_den": [[[1., 8., 15.]]]})
    sys = ct.ss([[1., -2.], [-3., 4.]], [[6., 5.], [4., 3.]], [[1., -2.], [3., -4.], [5., -6.]],
                [[1., 0.], [0., 1.], [1., 0.]])
    cases.append({"name": "ss2tf_mimo", "source": "xferfcn_test.py::TestXferFcn::test_convert_to_transfer_function",
                  "kind": "ss2tf", "system": ss_dict(sys),
                  "literal_num": [[[1., -7., 10.], [-1., 10.]], [[2., -8.], [1., -2., -8.]], [[1., 1., -30.], [7., -22.]]],
                  "literal_den": [[[1., -5., -2.]] * 2] * 3})
    cases.append({"name": "ss2tf_static_siso", "source": "convert_test.py::TestConvert::testSs2tfStaticSiso",
                  "kind": "ss2tf", "system": {"a": [], "b": [], "c": [], "d": [[0.5]], "n_inputs": 1, "n_outputs": 1},
                  "literal_num": [[[0.5]]], "literal_den": [[[1.]]]})
    d = np.array([[0.5, 30, 0.0625], [-0.5, -1.25, 101.3]])
    cases.append({"name": "ss2tf_static_mimo", "source": "convert_test.py::TestConvert::testSs2tfStaticMimo",
                  "kind": "ss2tf", "system": {"a": [], "b": [], "c": [], "d": mat(d), "n_inputs": 3, "n_outputs": 2},
                  "literal_num": [[[x] for x in row] for row in d.tolist()],
                  "literal_den": [[[1.]] * 3] * 2})
    omega = np.logspace(-2, 2, 9)
    for states in range(1, 4):
        for inputs in range(1, 5):
            for outputs in range(1, 5):
                np.random.seed(7)
                s = ct.rss(states, outputs, inputs)
                reachable = np.linalg.matrix_rank(ct.ctrb(s.A, s.B)) == states
                observable = np.linalg.matrix_rank(ct.obsv(s.A, s.C)) == states
                t = ct.tf(s)
                s2 = ct.ss(t)
                cases.append({
                    "name": f"random_{states}states_{inputs}in_{outputs}out",
                    "source": "convert_test.py::TestConvert::testConvert", "kind": "round_trip",
                    "system": ss_dict(s), "minimal": bool(reachable and observable),
                    "peer_num": [[poly(t.num[i][j]) for j in range(inputs)] for i in range(outputs)],
                    "peer_den": [[poly(t.den[i][j]) for j in range(inputs)] for i in range(outputs)],
                    "peer_round_trip_states": int(s2.nstates),
                    "omega": poly(omega),
                    "peer_response": [cmat(s(1j * w)) for w in omega],
                })
    write("python_control_conversions.json", cases)


# ---------------------------------------------------------------- frequency
def frequency_cases():
    cases = []
    a = [[-2, 0.5], [0.5, -0.3]]
    b = [[0.3, -1.3], [0.1, 0.]]
    c = [[0., 0.1], [-0.3, -0.2]]
    d = [[0., -0.8], [-0.3, 0.]]
    sys = ct.ss(a, b, c, d)
    literal = {1.0: [[4.37636761e-05 - 0.01522976j, -7.92603939e-01 + 0.02617068j],
                     [-3.31544858e-01 + 0.0576105j, 1.28919037e-01 - 0.14382495j]],
               32.0: [[-1.16548243e-05 - 3.13444825e-04j, -7.99936828e-01 + 4.54201816e-06j],
                      [-3.00137118e-01 + 3.42881660e-03j, 6.32015038e-04 - 1.21462255e-02j]]}
    for w, resp in literal.items():
        for dt in (None, 1e-3):
            s = sys if dt is None else ct.sample_system(sys, dt)
            x = 1j * w if dt is None else np.exp(1j * w * dt)
            cases.append({"name": f"ss_call_w{w}_dt{dt}", "source": "statesp_test.py::TestStateSpace::test_call",
                          "kind": "ss", "ts": dt, "system": ss_dict(s), "omega": [w],
                          "peer_response": [cmat(s(x))], "literal_response": [cmat(resp)], "literal_atol": 1e-3})
    mag, phase, omega = sys.frequency_response([0.1, 10.])
    resp = [mag[:, :, k] * np.exp(1j * phase[:, :, k]) for k in range(2)]
    cases.append({"name": "ss_freq_resp", "source": "statesp_test.py::TestStateSpace::test_freq_resp",
                  "kind": "ss", "ts": None, "system": ss_dict(sys), "omega": [0.1, 10.],
                  "peer_response": [cmat(r) for r in resp],
                  "literal_mag": [[[0.0852992637230322, 0.00103596611395218], [0.935374692849736, 0.799380720864549]],
                                  [[0.55656854563842, 0.301542699860857], [0.609178071542849, 0.0382108097985257]]],
                  "literal_phase": [[[-0.566195599644593, -1.68063565332582], [3.0465958317514, 3.14141384339534]],
                                    [[2.90457947657161, 3.10601268291914], [-0.438157380501337, -1.40720969147217]]],
                  "literal_decimal": 7})
    s322 = ct.ss(*SYS322)
    cases.append({"name": "sys322_horner", "source": "statesp_test.py::TestStateSpace::test_horner",
                  "kind": "ss", "ts": None, "system": ss_dict(s322), "omega": [1.0],
                  "peer_response": [cmat(s322.horner(1j)[:, :, 0] if s322.horner(1j).ndim == 3 else s322.horner(1j))]})
    g = ct.tf([1., 3., 5], [1., 6., 2., -1])
    for w, lit in ((1.0, -0.5 - 0.5j), (32.0, 0.002819593 - 0.03062847j)):
        for dt in (None, 1e-3):
            s = g if dt is None else ct.sample_system(g, dt)
            x = 1j * w if dt is None else np.exp(1j * w * dt)
            cases.append({"name": f"tf_call_w{w}_dt{dt}", "source": "xferfcn_test.py::TestXferFcn::test_call_siso",
                          "kind": "tf", "ts": dt, "tf": tf_siso(s), "omega": [w],
                          "peer_response": [cmat(s(x))], "literal_response": [cmat(lit)], "literal_atol": 1e-3})
    gd = ct.tf([1., 3., 5], [1., 6., 2., -1], 0.1)
    # z = j is e^(jωT) at ω = π/(2T).
    cases.append({"name": "tf_call_dtime", "source": "xferfcn_test.py::TestXferFcn::test_call_dtime",
                  "kind": "tf", "ts": 0.1, "tf": tf_siso(gd), "omega": [np.pi / 0.2],
                  "peer_response": [cmat(gd(1j))], "literal_response": [cmat(-0.5 - 0.5j)], "literal_atol": 1.5e-6})
    mag, phase, omega = g.frequency_response([0.1, 1., 10.])
    cases.append({"name": "tf_frequency_response_siso", "source": "xferfcn_test.py::TestXferFcn::test_frequency_response_siso",
                  "kind": "tf", "ts": None, "tf": tf_siso(g), "omega": [0.1, 1., 10.],
                  "peer_response": [cmat(m * np.exp(1j * p)) for m, p in zip(mag, phase)],
                  "literal_mag": [[[x]] for x in [4.63507337473906, 0.707106781186548, 0.0866592803995351]],
                  "literal_phase": [[[x]] for x in [-2.89596891081488, -2.35619449019234, -1.32655885133871]],
                  "literal_decimal": 6})
    num = [[[1., 2.], [0., 3.], [2., -1.]], [[1.], [4., 0.], [1., -4., 3.]]]
    den = [[[-3., 2., 4.], [1., 0., 0.], [2., -1.]], [[3., 0., .0], [2., -1., -1.], [1.]]]
    gm = ct.tf(num, den)
    cases.append({"name": "tf_call_mimo", "source": "xferfcn_test.py::TestXferFcn::test_call_mimo",
                  "kind": "tfm", "ts": None, "num": num, "den": den, "omega": [2.0],
                  "peer_response": [cmat(gm(2j))],
                  "literal_response": [cmat([[0.147058823529412 + 0.0882352941176471j, -0.75, 1.],
                                             [-0.083333333333333, -0.188235294117647 - 0.847058823529412j, -1. - 8.j]])],
                  "literal_atol": 1.5e-6})
    w = [0.1, 1., 10.]
    r = gm(1j * np.array(w))
    cases.append({"name": "tf_freqresp_mimo", "source": "xferfcn_test.py::TestXferFcn::test_freqresp_mimo",
                  "kind": "tfm", "ts": None, "num": num, "den": den, "omega": w,
                  "peer_response": [cmat(r[:, :, k]) for k in range(3)]})
    gb = ct.tf([1], [1, 0.5], 1)
    cases.append({"name": "discrete_bode", "source": "discrete_test.py::TestDiscrete::test_discrete_bode",
                  "kind": "tf", "ts": 1.0, "tf": tf_siso(gb), "omega": [1., 2., 3.],
                  "peer_response": [cmat(gb(np.exp(1j * x))) for x in (1., 2., 3.)]})
    # Singular values: the fixtures of freqresp_test.py, at their frequencies.
    sv_systems = [
        ("ss_mimo_ct", ct.ss(np.diag([-1 / 75.0, -1 / 75.0]), np.array([[87.8, -86.4], [108.2, -109.6]]) / 75.0,
                             np.eye(2), np.zeros((2, 2))), [0.0, 0.01],
         [[197.20868123, 157.76694498], [1.39141948, 1.11313558]]),
        ("ss_miso_ct", ct.ss(np.diag([-1 / 75.0]), np.array([[87.8, -86.4]]) / 75.0, [[1]], np.zeros((1, 2))),
         [0.0, 0.01], [[123.1819792, 98.54558336]]),
        ("ss_simo_ct", ct.ss(np.diag([-1 / 75.0]), np.array([[1.0]]) / 75.0, [[87.8], [108.2]], np.zeros((2, 1))),
         [0.0, 0.01], [[139.34159465, 111.47327572]]),
        ("ss_siso_ct", ct.ss(np.diag([-1 / 75.0]), np.array([[1.0]]) / 75.0, [[87.8]], np.zeros((1, 1))),
         [0.0, 0.01], [[87.8, 70.24]]),
        ("ss_mimo_dt", ct.ss(np.array([[0.98675516, 0.], [0., 0.98675516]]),
                             np.array([[1.16289679, -1.14435402], [1.43309149, -1.45163427]]), np.eye(2),
                             np.zeros((2, 2)), dt=1.0), [0.0, 0.001, 0.01],
         [[197.20865428, 196.6563423, 157.76758858], [1.39141936, 1.38752248, 1.11314018]]),
    ]
    for name, s, w, lit in sv_systems:
        resp = ct.singular_values_response(s, np.array(w))
        cases.append({"name": f"singular_values_{name}", "source": "freqresp_test.py::test_singular_values_plot",
                      "kind": "singular_values", "ts": s.dt if s.dt else None, "system": ss_dict(s), "omega": w,
                      "peer_sigma": mat(np.real(resp.frdata[:, 0, :])), "literal_sigma": lit, "literal_decimal": 7})
    # Discrete frequency response below and above the Nyquist frequency.
    for name, s in [("ssmimo", ct.ss(*SYS322, 0.1)), ("tf", ct.tf([2, 1], [2, 1, 1], 0.1))]:
        w_ok = np.linspace(10e-4, 0.99, 100) * np.pi / 0.1
        w_bad = np.linspace(10e-4, 1.1, 10) * np.pi / 0.1
        r_ok = s(np.exp(1j * w_ok * 0.1))
        entry = {"name": f"discrete_{name}", "source": "freqresp_test.py::test_discrete", "ts": 0.1,
                 "omega": poly(w_ok), "omega_above_nyquist": poly(w_bad)}
        if name == "tf":
            entry.update(kind="tf", tf=tf_siso(s), peer_response=[cmat(x) for x in r_ok])
        else:
            entry.update(kind="ss", system=ss_dict(s), peer_response=[cmat(r_ok[:, :, k]) for k in range(len(w_ok))])
        cases.append(entry)
    write("python_control_frequency.json", cases)


def dc_gain_cases():
    """DC gains: python-control's value for each, inf for a pole at s = 0 or z = 1."""
    out = []

    def add(name, source, sys):
        g = sys.dcgain()
        out.append({"name": name, "source": source,
                    "continuous": not sys.isdtime(), "ts": sys.dt if sys.isdtime() else None,
                    **({"tf": tf_siso(sys)} if isinstance(sys, ct.TransferFunction) else {"system": ss_dict(sys)}),
                    "peer_dc_gain": mat(np.atleast_2d(g)) if np.all(np.isfinite(g)) else None})

    src = "xferfcn_test.py::TestXferFcn::test_dcgain_cont"
    add("tf_6_over_3", src, ct.tf(6, 3))
    add("tf_6_over_s_plus_3", src, ct.tf(6, [1, 3]))
    add("tf_6_over_s", src, ct.tf(6, [1, 0]))
    src = "xferfcn_test.py::TestXferFcn::test_dcgain_discr"
    add("tf_static_discrete", src, ct.tf(6, 3, 1.0))
    add("tf_averaging", src, ct.tf(0.5, [1, -0.5], 1.0))
    add("tf_differencer_pole", src, ct.tf(1, [1, -1], 1.0))
    src = "statesp_test.py::TestStateSpace::test_dc_gain_cont"
    add("ss_first_order", src, ct.ss(-2., 6., 5., 0))
    add("ss_simo_3x2", src, ct.ss(-2, [6., 4.], [[5.], [7.], [11]], np.zeros((3, 2))))
    add("ss_integrator", src, ct.ss(0., 1., 1., 0.))
    src = "statesp_test.py::TestStateSpace::test_dc_gain_discr"
    add("ss_static_discrete", src, ct.ss([], [], [], 2, 1.0))
    add("ss_averaging", src, ct.ss(0.5, 0.5, 1, 0, 1.0))
    add("ss_differencer", src, ct.ss(0, 1, -1, 1, 1.0))
    add("ss_summer", src, ct.ss(1, 1, 1, 0, 1.0))
    src = "freqresp_test.py::test_dcgain_consistency"
    s = ct.tf('s')
    add("tf_pole_at_origin", src, ct.tf([1], [1, 0]))
    add("tf_poles_on_imaginary_axis", src, (s + 1) / (s**2 + 1))
    add("ss_poles_on_imaginary_axis", src, ct.tf2ss((s + 1) / (s**2 + 1)))
    add("tf_signed", src, -1 / (s + 1))
    add("ss_signed", src, ct.tf2ss(-1 / (s + 1)))
    add("tf_finite_at_zero", "freqresp_test.py::test_freqresp_warn_infinite", ct.tf([1], [1, 0.01]))
    add("tf_infinite_at_zero", "freqresp_test.py::test_freqresp_warn_infinite", ct.tf([1], [1, 0.01, 0]))
    # The integrator of test_dc_gain_integrator at 2 inputs, 3 outputs, continuous and dt = 1.
    for dt in (0, 1.0):
        states, inputs, outputs = 3, 2, 3
        a = np.triu(np.tile(2, (states, states))).astype(float)
        a[0, 0] = 0 if dt == 0 else 1
        b = np.eye(max(inputs, states))[:states, :inputs]
        c = np.eye(max(outputs, states))[:outputs, :states]
        add(f"ss_integrator_mimo_dt{dt}", "statesp_test.py::TestStateSpace::test_dc_gain_integrator",
            ct.ss(a, b, c, np.zeros((outputs, inputs)), dt))
    return out


if __name__ == "__main__":
    minreal_cases()
    c2d_cases()
    conversion_cases()
    frequency_cases()
    with open("python_control_frequency.json") as f:
        freq = json.load(f)
    freq["dc_gain"] = dc_gain_cases()
    with open("python_control_frequency.json", "w") as f:
        json.dump(freq, f, separators=(",", ":"))
        f.write("\n")
