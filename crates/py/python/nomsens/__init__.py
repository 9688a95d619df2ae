"""nomsens: is the model inside your MPC still good enough for control?

Model-plant mismatch assessment from closed-loop data by the nominal sensitivity: the
controller's model G0 gives yhat = G0 u, the nominal output sensitivity S0 filters the
residual into the output the loop would have had with a perfect model,
y0 = y - S0 (y - yhat), and Ivar = var(y - r) / var(y0 - r), the autocorrelations of the
control errors and a diagnosis compare y with y0.

The numerics are those of the Rust crates (``nomsens-lti``, ``-mpc``, ``-assess``, and
the one assessment of ``nomsens-pipeline``; configs through ``nomsens-files``, the code of
the ``nomsens`` command); this package converts signals at the boundary (numpy arrays, pandas Series and
DataFrames; any real dtype; non-contiguous arrays are copied once, contiguous float64
arrays are read in place) and raises ``ValueError`` with the message the ``nomsens``
command prints for the same bad input (``OSError`` for files it cannot read or write).

A SISO loop's signals are 1-D (arrays of shape (n, 1) are read as 1-D). A multivariable
loop's are 2-D, one column per channel: r and y of shape (n, p), u of shape (n, m), or
DataFrames whose column names become the report's CV and MV names; its model G0 is a
:class:`DiscreteModelMatrix` or a :class:`StateSpace`, its S0 the p x p
``sensitivity()`` of its controller (or :meth:`Sensitivity.from_state_space`).
:func:`nominal_output` then returns y0 of shape (n, p) and :func:`assess` a
:class:`MultivariableAssessment`, as :func:`assess_config` does for a multivariable config.

Example::

    import nomsens
    g0 = nomsens.discretize([3.04], [63.1, 1.0], ts=15.0)
    dmc = nomsens.Dmc(g0, prediction_horizon=32, control_horizon=8, cv_weight=550.0,
                      move_suppression=15778.79, weight_convention="linear")
    result = nomsens.assess(df, model=g0, sensitivity=dmc.sensitivity(), acf_lags=40)
    result.ivar, result.effect
    result.to_html("report.html")
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Tuple

import numpy as np

from . import _nomsens
from ._nomsens import (
    Assessment,
    DiscreteModel,
    MultivariableAssessment,
    DiscreteModelMatrix,
    Dmc,
    MultivariableDmc,
    NominalLoop,
    Sensitivity,
    StateSpace,
    __version__,
    read_manifest,
)

__all__ = [
    "Assessment",
    "DiscreteModel",
    "MultivariableAssessment",
    "DiscreteModelMatrix",
    "Dmc",
    "LinearController",
    "MultivariableDmc",
    "NominalLoop",
    "OffsetFreeLq",
    "Sensitivity",
    "StateSpace",
    "__version__",
    "assess",
    "assess_config",
    "discretize",
    "nominal_output",
    "read_manifest",
]

_DEFAULT_COLUMNS = {"r": "r", "u": "u", "y": "y"}


def _real(values: Any, name: str) -> np.ndarray:
    if hasattr(values, "to_numpy"):  # a pandas Series or DataFrame
        values = values.to_numpy()
    array = np.asarray(values)
    if array.dtype.kind not in "fiu":
        raise ValueError(f"{name} must hold real numbers, not dtype {array.dtype}")
    return array


def _signal(values: Any, name: str) -> np.ndarray:
    """One signal as a contiguous 1-D float64 array, copied only when it must be."""
    array = _real(values, name)
    if array.ndim == 2 and array.shape[1] == 1:
        array = array[:, 0]
    if array.ndim == 2:
        raise ValueError(
            f"{name} has shape {array.shape}: one column per channel is a multivariable "
            "loop, which needs a DiscreteModelMatrix or StateSpace model and a p x p S0"
        )
    if array.ndim != 1:
        raise ValueError(f"{name} must be a 1-D array of samples, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float64)


def _channels(values: Any, name: str) -> np.ndarray:
    """Signals of shape (n, channels) (1-D: one channel) as the (channels, n) contiguous
    float64 array the native module reads, one channel per row."""
    array = _real(values, name)
    if array.ndim == 1:
        array = array[:, None]
    if array.ndim != 2:
        raise ValueError(
            f"{name} must be a 2-D array of samples x channels, got shape {array.shape}"
        )
    return np.ascontiguousarray(array.T, dtype=np.float64)


def _names(values: Any, role: str, count: int) -> list:
    """A DataFrame's column names, or role1, role2, ... for arrays."""
    columns = getattr(values, "columns", None)
    if columns is not None and len(columns) == count:
        return [str(c) for c in columns]
    if getattr(values, "name", None) is not None and count == 1:  # a Series
        return [str(values.name)]
    return [f"{role}{i + 1}" for i in range(count)]


def _is_multivariable(model: Any, sensitivity: Any) -> bool:
    """Whether the loop takes the multivariable path: any model but a SISO
    DiscreteModel, or an S0 of more than one CV."""
    return not isinstance(model, DiscreteModel) or sensitivity.shape != (1, 1)


def _frame_channels(frame: Any, names: Optional[Mapping[str, Any]], wanted: Tuple[str, ...]):
    """The columns of each role (lists of headers) of a DataFrame, as sub-frames."""
    if not names:
        raise ValueError(
            "a multivariable loop's DataFrame needs columns={'r': [...], 'u': [...], "
            "'y': [...]}: the headers of each role, in CV and MV order"
        )
    out = []
    for role in wanted:
        if role not in names:
            raise ValueError(f"columns: no {role!r} headers; give a list for each of {wanted}")
        headers = [names[role]] if isinstance(names[role], str) else list(names[role])
        missing = [h for h in headers if h not in frame.columns]
        if missing:
            available = ", ".join(f'"{c}"' for c in frame.columns)
            raise ValueError(
                f'no column "{missing[0]}" ({role}) in the DataFrame; its columns are {available}'
            )
        out.append(frame[headers])
    return out


def _is_frame(value: Any) -> bool:
    return hasattr(value, "columns") and hasattr(value, "__getitem__")


def _columns(frame: Any, names: Optional[Mapping[str, str]], wanted: Tuple[str, ...]):
    """The columns `wanted` (roles r, u, y) of a DataFrame, by name."""
    chosen = dict(_DEFAULT_COLUMNS)
    if names:
        unknown = set(names) - set(chosen)
        if unknown:
            raise ValueError(f"columns: unknown roles {sorted(unknown)}; use r, u and y")
        chosen.update(names)
    out = []
    for role in wanted:
        header = chosen[role]
        if header not in frame.columns:
            available = ", ".join(f'"{c}"' for c in frame.columns)
            raise ValueError(
                f'no column "{header}" ({role}) in the DataFrame; its columns are '
                f"{available}; pass columns={{'{role}': ...}}"
            )
        out.append(_signal(frame[header], role))
    return out


def _check_lengths(**signals: np.ndarray) -> None:
    lengths = {name: len(s) for name, s in signals.items()}
    if len(set(lengths.values())) > 1:
        listed = ", ".join(f"{name} has {n}" for name, n in lengths.items())
        raise ValueError(f"the signals differ in length: {listed} samples")


def _is_nested(values: Any) -> bool:
    """Whether `values` is a matrix of polynomials (rows of coefficient lists)."""
    try:
        first = values[0][0]
    except (IndexError, KeyError, TypeError):
        return False
    return not np.isscalar(first)


def discretize(num: Any, den: Any, dead_time: Any = 0.0, *, ts: float):
    """The ZOH discretisation of num(s)/den(s) e^(-dead_time s) at ``ts`` seconds
    (descending powers of s), with the checks and messages of ``nomsens discretize``: a
    :class:`DiscreteModel`.

    With ``num`` and ``den`` as matrices of polynomials (``num[i][j]`` from input j to
    output i) and ``dead_time`` a matrix or one number for all, a transfer matrix: a
    :class:`DiscreteModelMatrix`."""
    if _is_nested(num):
        rows = [[[float(c) for c in poly] for poly in row] for row in num]
        dens = [[[float(c) for c in poly] for poly in row] for row in den]
        if np.isscalar(dead_time):
            dead = [[float(dead_time)] * len(row) for row in rows]
        else:
            dead = [[float(t) for t in row] for row in dead_time]
        return _nomsens.discretize_matrix(rows, dens, dead, ts=ts)
    return _nomsens.discretize(
        [float(c) for c in np.atleast_1d(num)], [float(c) for c in np.atleast_1d(den)],
        float(dead_time), ts=ts,
    )


def nominal_output(
    u: Any,
    y: Any = None,
    model: Optional[DiscreteModel] = None,
    sensitivity: Optional[Sensitivity] = None,
    *,
    r: Any = None,
    columns: Optional[Mapping[str, str]] = None,
    return_model_output: bool = False,
):
    """The nominal output y0 = y - S0 (y - yhat), yhat = G0 u, from zero initial state.

    ``u`` and ``y`` are 1-D signals, or ``u`` is a DataFrame with columns u and y (renamed
    by ``columns``). By default y0 comes in one pass from u and y through the nomsens
    filter of S0 and G0 together, into a new array, without the GIL. With
    ``return_model_output=True`` it returns ``(y0, yhat)`` computed as ``nomsens assess``
    does (yhat first, then S0 on y - yhat; ``r`` is then checked too, as the CLI checks it).

    For a multivariable loop (G0 a :class:`DiscreteModelMatrix` or :class:`StateSpace`, S0
    p x p) ``u`` is (n, m) and ``y`` (n, p), or ``u`` a DataFrame with
    ``columns={'u': [...], 'y': [...]}`` (and ``'r'``); y0 (and yhat) are (n, p).
    """
    if model is None or sensitivity is None:
        raise ValueError("nominal_output needs model (G0) and sensitivity (S0)")
    if _is_multivariable(model, sensitivity):
        return _nominal_output_channels(u, y, model, sensitivity, r, columns, return_model_output)
    if _is_frame(u):
        if y is not None:
            raise ValueError("pass either a DataFrame or the signals u and y, not both")
        frame = u
        wanted = ("r", "u", "y") if return_model_output else ("u", "y")
        signals = _columns(frame, columns, wanted)
        if return_model_output:
            r_, u_, y_ = signals
        else:
            u_, y_ = signals
            r_ = None if r is None else _signal(r, "r")
    else:
        if y is None:
            raise ValueError("nominal_output needs the signals u and y")
        u_, y_ = _signal(u, "u"), _signal(y, "y")
        r_ = None if r is None else _signal(r, "r")
    if return_model_output:
        if r_ is None:
            r_ = np.zeros_like(u_)
        _check_lengths(r=r_, u=u_, y=y_)
        return _nomsens.nominal_output_with_model_output(r_, u_, y_, model, sensitivity)
    if r_ is not None:
        _check_lengths(r=r_, u=u_, y=y_)
    else:
        _check_lengths(u=u_, y=y_)
    return _nomsens.nominal_output(u_, y_, model, sensitivity)


def _nominal_output_channels(u, y, model, sensitivity, r, columns, return_model_output):
    if _is_frame(u) and y is None:
        wanted = ("r", "u", "y") if return_model_output else ("u", "y")
        frames = _frame_channels(u, columns, wanted)
        if return_model_output:
            r, u, y = frames
        else:
            u, y = frames
    if y is None:
        raise ValueError("nominal_output needs the signals u and y")
    # One-dimensional signals of a 1 x 1 loop come back one-dimensional.
    shape = (lambda a: a[0]) if np.ndim(y) == 1 else (lambda a: a.T)
    u_, y_ = _channels(u, "u"), _channels(y, "y")
    if return_model_output:
        r_ = np.zeros_like(y_) if r is None else _channels(r, "r")
        _check_lengths(r=r_[0], u=u_[0], y=y_[0])
        y0, yhat = _nomsens.nominal_output_channels_with_model_output(
            r_, u_, y_, model, sensitivity
        )
        return shape(y0), shape(yhat)
    _check_lengths(u=u_[0], y=y_[0])
    return shape(_nomsens.nominal_output_channels(u_, y_, model, sensitivity))


def _zone_limits(zones, cvs, n):
    """(zone_low, zone_high) of shape (p, n) from ``zones`` ({CV name or index: (low,
    high)}, each a number, an array of n samples or None for an open side), NaN for a CV
    without a zone."""
    p = len(cvs)
    low = np.full((p, n), np.nan)
    high = np.full((p, n), np.nan)
    for key, limits in zones.items():
        if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
            if not 0 <= key < p:
                raise ValueError(f"zones: CV index {key} is not one of the {p} CVs")
            i = int(key)
        elif key in cvs:
            i = cvs.index(key)
        else:
            raise ValueError(f"zones: {key!r} is not a CV (the CVs: {', '.join(cvs)})")
        try:
            lo, hi = limits
        except (TypeError, ValueError):
            raise ValueError(f"zones[{key!r}] must be a pair (low, high)") from None
        if lo is None and hi is None:
            raise ValueError(f"zones[{key!r}] has neither low nor high")
        for target, value, open_end, end in ((low, lo, -np.inf, "low"), (high, hi, np.inf, "high")):
            value = open_end if value is None else np.asarray(value, dtype=float)
            if np.ndim(value) not in (0, 1) or (np.ndim(value) == 1 and len(value) != n):
                raise ValueError(f"zones[{key!r}] {end} must be a number or {n} samples")
            target[i] = value
    return np.ascontiguousarray(low), np.ascontiguousarray(high)


def _assess_channels(r, u, y, model, sensitivity, columns, settings, zones=None):
    if _is_frame(r) and u is None and y is None:
        r, u, y = _frame_channels(r, columns, ("r", "u", "y"))
    if u is None or y is None:
        raise ValueError("assess needs the signals r, u and y")
    r_, u_, y_ = _channels(r, "r"), _channels(u, "u"), _channels(y, "y")
    _check_lengths(r=r_[0], u=u_[0], y=y_[0])
    names = {
        "cvs": _names(y, "y", y_.shape[0]),
        "mvs": _names(u, "u", u_.shape[0]),
        "set_points": _names(r, "r", r_.shape[0]),
    }
    vectors = {}
    for key in ("u_offset", "y_offset", "u_min", "u_max"):
        value = settings.pop(key)
        vectors[key] = None if value is None else [float(v) for v in np.atleast_1d(value)]
    if zones:
        vectors["zone_low"], vectors["zone_high"] = _zone_limits(zones, names["cvs"], y_.shape[1])
    return _nomsens.assess_channels(r_, u_, y_, model, sensitivity, names, **settings, **vectors)


def assess(
    r: Any,
    u: Any = None,
    y: Any = None,
    model: Optional[DiscreteModel] = None,
    sensitivity: Optional[Sensitivity] = None,
    *,
    columns: Optional[Mapping[str, str]] = None,
    acf_lags: int = 30,
    ivar_lower: float = 0.95,
    ivar_upper: float = 1.05,
    u_offset: Optional[float] = None,
    y_offset: Optional[float] = None,
    u_min: Any = None,
    u_max: Any = None,
    model_error_length: Optional[int] = None,
    bootstrap_replicates: Optional[int] = None,
    confidence: Optional[float] = None,
    seed: Optional[int] = None,
    zones: Optional[Mapping[Any, Tuple[Any, Any]]] = None,
) -> Any:
    """Assesses one SISO loop from its signals r, u, y (or a DataFrame as ``r``).

    ``model`` is G0 (:func:`discretize` or :class:`DiscreteModel`), ``sensitivity`` S0
    (``Dmc.sensitivity()``, ``OffsetFreeLq.sensitivity()``, ``LinearController.sensitivity()``
    or :class:`Sensitivity` from coefficients). The settings are those of a config's
    ``[assess]`` table (and ``[model] u_offset``/``y_offset``, ``u_min``/``u_max`` for the
    saturation check), with the same defaults; the record is one segment, assessed from
    its start by the pipeline ``nomsens assess`` runs (a SISO loop is its 1 x 1 case).
    Returns an :class:`Assessment`.

    A multivariable loop (G0 a :class:`DiscreteModelMatrix` or :class:`StateSpace`, S0 the
    p x p ``sensitivity()`` of its controller) takes r and y of shape (n, p) and u of shape
    (n, m) (DataFrames give the CV and MV names; or one DataFrame as ``r`` with
    ``columns={'r': [...], 'u': [...], 'y': [...]}``); ``u_offset`` and ``y_offset`` are
    then lists (default: the controller's operating point, or zero), ``u_min`` and
    ``u_max`` the MV limits for the saturation check (default: the controller's). Returns a
    :class:`MultivariableAssessment`: Ivar per CV, the channels ranked, saturation and the
    innovations' whiteness, as ``nomsens assess`` reports a multivariable config.

    ``zones`` keeps CVs within zones rather than at set-points (a config's ``[zones]``):
    ``{CV name or index: (low, high)}``, each limit a number, an array of n samples, or
    None for an open side (a SISO loop's CV is ``"y"`` or 0). It needs a DMC's
    ``sensitivity()``; a zone CV's r is not read (its zone's centre stands in), and its
    indices are those of its zone violation against the replay twin's.
    """
    if model is None or sensitivity is None:
        raise ValueError("assess needs model (G0) and sensitivity (S0)")
    if _is_multivariable(model, sensitivity):
        settings = dict(
            acf_lags=acf_lags, ivar_lower=ivar_lower, ivar_upper=ivar_upper,
            u_offset=u_offset, y_offset=y_offset, u_min=u_min, u_max=u_max,
            model_error_length=model_error_length,
            bootstrap_replicates=bootstrap_replicates, confidence=confidence, seed=seed,
        )
        return _assess_channels(r, u, y, model, sensitivity, columns, settings, zones)
    if _is_frame(r):
        if u is not None or y is not None:
            raise ValueError("pass either a DataFrame or the signals r, u and y, not both")
        r_, u_, y_ = _columns(r, columns, ("r", "u", "y"))
    else:
        if u is None or y is None:
            raise ValueError("assess needs the signals r, u and y")
        r_, u_, y_ = _signal(r, "r"), _signal(u, "u"), _signal(y, "y")
    _check_lengths(r=r_, u=u_, y=y_)
    limits = {}
    if zones:
        low, high = _zone_limits(zones, ["y"], len(y_))
        limits = {"zone_low": low[0], "zone_high": high[0]}
    return _nomsens.assess(
        r_,
        u_,
        y_,
        model,
        sensitivity,
        acf_lags=acf_lags,
        ivar_lower=ivar_lower,
        ivar_upper=ivar_upper,
        u_offset=u_offset,
        y_offset=y_offset,
        u_min=None if u_min is None else float(u_min),
        u_max=None if u_max is None else float(u_max),
        model_error_length=model_error_length,
        bootstrap_replicates=bootstrap_replicates,
        confidence=confidence,
        seed=seed,
        **limits,
    )


def assess_config(path: Any, out: Any = None) -> Any:
    """Runs the ``nomsens assess`` config at ``path`` through the same code as the
    command; with ``out``, also writes ``report.json``, ``y0.csv``, ``report.md`` and
    ``report.html`` into that directory. A 1 x 1 loop (in either spelling) gives an
    :class:`Assessment`, a larger one a :class:`MultivariableAssessment`; both hold the one
    report of ``report.json``."""
    return _nomsens.assess_config(str(path), None if out is None else str(out))


def _matrix(value: Any, name: str) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype.kind not in "fiu":
        raise ValueError(f"{name} must hold real numbers, not dtype {array.dtype}")
    if array.ndim == 0:
        array = array.reshape(1, 1)
    elif array.ndim == 1:
        array = array.reshape(-1, 1)
    if array.ndim != 2:
        raise ValueError(f"{name} must be a matrix, got shape {array.shape}")
    return np.ascontiguousarray(array, dtype=np.float64)


class LinearController:
    """A linear controller x(k+1) = a x + b_r r + b_y y, u = c x + d_r r + d_y y, closed
    around ``model`` (G0: a :class:`DiscreteModel` or :class:`StateSpace`) into its
    nominal loop: ``sensitivity()`` (S0), ``set_point_response()`` (T_r) and
    ``spectral_radius``."""

    def __init__(self, a, b_r, b_y, c, d_r, d_y, *, model) -> None:
        if isinstance(model, DiscreteModel):
            model = model.to_state_space()
        if not isinstance(model, StateSpace):
            raise ValueError("model must be a DiscreteModel or a StateSpace")
        mats = [_matrix(m, n) for m, n in zip((a, b_r, b_y, c, d_r, d_y), _LC_NAMES)]
        self._inner = _nomsens.LinearController(*mats, model=model)

    def nominal_loop(self) -> NominalLoop:
        """The nominal loop (S0, T_r, spectral radius, order)."""
        return self._inner.nominal_loop()

    def sensitivity(self) -> Sensitivity:
        """S0 (p x p), for :func:`assess` and :func:`nominal_output`."""
        return self._inner.sensitivity()

    def set_point_response(self) -> StateSpace:
        """T_r: the set-point r to y."""
        return self._inner.set_point_response()

    @property
    def spectral_radius(self) -> float:
        """The nominal closed loop's spectral radius (below one)."""
        return self._inner.spectral_radius

    def __repr__(self) -> str:
        return f"LinearController(spectral_radius={self.spectral_radius:.6f})"


_LC_NAMES = ("a", "b_r", "b_y", "c", "d_r", "d_y")

_LQ_MATRICES = ("output_weight", "input_weight", "kalman_gain", "process_noise", "measurement_noise")


class OffsetFreeLq:
    """The offset-free LQ MPC of ``nomsens-mpc`` from its recorded matrices: the model
    (a, b, c), the disturbance model (bd, cd), either ``kalman_gain`` or both
    ``process_noise`` and ``measurement_noise``, the weights, offsets and input limits.
    Its nominal loop gives ``sensitivity()`` (S0), ``set_point_response()`` (T_r) and
    ``spectral_radius``."""

    def __init__(
        self,
        a,
        b,
        c,
        bd,
        cd,
        *,
        output_weight,
        input_weight,
        sample_time: float,
        kalman_gain=None,
        process_noise=None,
        measurement_noise=None,
        u_offset=None,
        y_offset=None,
        u_min=None,
        u_max=None,
    ) -> None:
        given = {
            "output_weight": output_weight,
            "input_weight": input_weight,
            "kalman_gain": kalman_gain,
            "process_noise": process_noise,
            "measurement_noise": measurement_noise,
        }
        matrices = {k: None if v is None else _matrix(v, k) for k, v in given.items()}
        vectors = {
            k: None if v is None else [float(x) for x in np.atleast_1d(v)]
            for k, v in (("u_offset", u_offset), ("y_offset", y_offset), ("u_min", u_min), ("u_max", u_max))
        }
        self._inner = _nomsens.OffsetFreeLq(
            _matrix(a, "a"),
            _matrix(b, "b"),
            _matrix(c, "c"),
            _matrix(bd, "bd"),
            _matrix(cd, "cd"),
            sample_time=float(sample_time),
            **matrices,
            **vectors,
        )

    def nominal_loop(self) -> NominalLoop:
        """The nominal loop (S0, T_r, spectral radius, order)."""
        return self._inner.nominal_loop()

    def sensitivity(self) -> Sensitivity:
        """S0 (p x p), for :func:`assess` and :func:`nominal_output`."""
        return self._inner.sensitivity()

    def set_point_response(self) -> StateSpace:
        """T_r: the set-point r to y."""
        return self._inner.set_point_response()

    @property
    def spectral_radius(self) -> float:
        """The nominal closed loop's spectral radius (below one)."""
        return self._inner.spectral_radius

    def __repr__(self) -> str:
        return f"OffsetFreeLq(spectral_radius={self.spectral_radius:.6f})"
