from os import PathLike
from typing import Any, Dict, List, Literal, Mapping, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

_Signal = Union[npt.ArrayLike, Any]  # 1-D array-like or a pandas Series
_Matrix = npt.ArrayLike
_Path = Union[str, PathLike[str]]
_F64 = npt.NDArray[np.float64]

class DiscreteModel:
    """z^(-delay) num(z^-1)/den(z^-1), ascending powers of z^-1, monic denominator."""

    def __init__(
        self, num: Sequence[float], den: Sequence[float], sample_time: float, delay: int = 0
    ) -> None: ...
    @property
    def num(self) -> _F64: ...
    @property
    def den(self) -> _F64: ...
    @property
    def delay(self) -> int: ...
    @property
    def sample_time(self) -> float: ...
    @property
    def dc_gain(self) -> Optional[float]: ...
    @property
    def stable(self) -> bool: ...
    def step(self, n_samples: int) -> _F64: ...
    def to_state_space(self) -> StateSpace: ...

class DiscreteModelMatrix:
    """A discrete transfer matrix (p outputs x m inputs), a delay per element."""

    @property
    def shape(self) -> Tuple[int, int]: ...
    @property
    def sample_time(self) -> float: ...
    def element(self, row: int, column: int) -> DiscreteModel: ...
    @property
    def dc_gain(self) -> npt.NDArray[np.float64]: ...
    def to_state_space(self) -> StateSpace: ...

@overload
def discretize(
    num: Sequence[float], den: Sequence[float], dead_time: float = 0.0, *, ts: float
) -> DiscreteModel:
    """The ZOH discretisation of num(s)/den(s) e^(-dead_time s) at ts seconds."""

@overload
def discretize(
    num: Sequence[Sequence[Sequence[float]]],
    den: Sequence[Sequence[Sequence[float]]],
    dead_time: Union[float, Sequence[Sequence[float]]] = 0.0,
    *,
    ts: float,
) -> DiscreteModelMatrix:
    """The ZOH discretisation of a continuous transfer matrix at ts seconds."""

class StateSpace:
    def __init__(
        self, a: _Matrix, b: _Matrix, c: _Matrix, d: _Matrix, sample_time: float
    ) -> None: ...
    @property
    def a(self) -> _F64: ...
    @property
    def b(self) -> _F64: ...
    @property
    def c(self) -> _F64: ...
    @property
    def d(self) -> _F64: ...
    @property
    def sample_time(self) -> float: ...
    @property
    def n_states(self) -> int: ...
    @property
    def n_inputs(self) -> int: ...
    @property
    def n_outputs(self) -> int: ...
    @property
    def spectral_radius(self) -> float: ...

class Sensitivity:
    """S0, the nominal output sensitivity of a loop (p x p; 1 x 1 for SISO)."""

    def __init__(
        self,
        num: Sequence[float],
        den: Sequence[float],
        sample_time: float,
        delay: int = 0,
        kind: Literal["s0", "t0"] = "s0",
    ) -> None: ...
    @staticmethod
    def from_state_space(system: StateSpace) -> Sensitivity: ...
    @property
    def shape(self) -> Tuple[int, int]: ...
    @property
    def order(self) -> int: ...
    @property
    def num(self) -> _F64: ...
    @property
    def den(self) -> _F64: ...
    @property
    def delay(self) -> int: ...
    @property
    def sample_time(self) -> float: ...
    @property
    def spectral_radius(self) -> float: ...
    @property
    def source(self) -> str: ...
    @property
    def description(self) -> str: ...

class NominalLoop:
    def sensitivity(self) -> Sensitivity: ...
    @property
    def output_sensitivity(self) -> StateSpace: ...
    def set_point_response(self) -> StateSpace: ...
    @property
    def spectral_radius(self) -> float: ...
    @property
    def full_order(self) -> int: ...

class Dmc:
    """The paper's bias-corrected SISO DMC (unconstrained law) on the model G0."""

    def __init__(
        self,
        model: DiscreteModel,
        *,
        prediction_horizon: int,
        control_horizon: int,
        cv_weight: float,
        move_suppression: float,
        weight_convention: Literal["linear", "squared"],
        model_horizon: Optional[int] = None,
        settling_tolerance: float = 1e-6,
        estimator: Literal["bias", "filtered_bias"] = "bias",
        bias_gain: Optional[float] = None,
        disturbance_to_noise_ratio: Optional[float] = None,
        preview: bool = False,
        u_min: Optional[float] = None,
        u_max: Optional[float] = None,
    ) -> None: ...
    def sensitivity(self) -> Sensitivity: ...
    def set_point_response(self) -> StateSpace: ...
    @property
    def spectral_radius(self) -> float: ...
    @property
    def prediction_horizon(self) -> int: ...
    @property
    def control_horizon(self) -> int: ...
    @property
    def model_horizon(self) -> int: ...

class MultivariableDmc:
    """The multivariable DMC (unconstrained law) on a transfer-matrix model G0."""

    def __init__(
        self,
        model: DiscreteModelMatrix,
        *,
        prediction_horizon: int,
        control_horizon: int,
        cv_weight: Sequence[float],
        move_suppression: Sequence[float],
        weight_convention: Literal["linear", "squared"],
        model_horizon: Optional[int] = None,
        settling_tolerance: float = 1e-6,
        bias_gain: Optional[Sequence[float]] = None,
        u_min: Optional[Sequence[float]] = None,
        u_max: Optional[Sequence[float]] = None,
    ) -> None: ...
    def nominal_loop(self) -> NominalLoop: ...
    def sensitivity(self) -> Sensitivity: ...
    def set_point_response(self) -> StateSpace: ...
    @property
    def spectral_radius(self) -> float: ...
    @property
    def model_horizon(self) -> int: ...

class OffsetFreeLq:
    def __init__(
        self,
        a: _Matrix,
        b: _Matrix,
        c: _Matrix,
        bd: _Matrix,
        cd: _Matrix,
        *,
        output_weight: _Matrix,
        input_weight: _Matrix,
        sample_time: float,
        kalman_gain: Optional[_Matrix] = None,
        process_noise: Optional[_Matrix] = None,
        measurement_noise: Optional[_Matrix] = None,
        u_offset: Optional[Sequence[float]] = None,
        y_offset: Optional[Sequence[float]] = None,
        u_min: Optional[Sequence[float]] = None,
        u_max: Optional[Sequence[float]] = None,
    ) -> None: ...
    def nominal_loop(self) -> NominalLoop: ...
    def sensitivity(self) -> Sensitivity: ...
    def set_point_response(self) -> StateSpace: ...
    @property
    def spectral_radius(self) -> float: ...

class LinearController:
    def __init__(
        self,
        a: _Matrix,
        b_r: _Matrix,
        b_y: _Matrix,
        c: _Matrix,
        d_r: _Matrix,
        d_y: _Matrix,
        *,
        model: Union[DiscreteModel, StateSpace],
    ) -> None: ...
    def nominal_loop(self) -> NominalLoop: ...
    def sensitivity(self) -> Sensitivity: ...
    def set_point_response(self) -> StateSpace: ...
    @property
    def spectral_radius(self) -> float: ...

class Assessment:
    @property
    def ivar(self) -> Optional[float]: ...
    @property
    def matched_ivar(self) -> Optional[Dict[str, Any]]: ...
    @property
    def acf_y(self) -> Optional[_F64]: ...
    @property
    def acf_y0(self) -> Optional[_F64]: ...
    @property
    def acf_band(self) -> float: ...
    @property
    def diagnosis(self) -> Dict[str, Any]: ...
    @property
    def effect(self) -> str: ...
    @property
    def n_samples(self) -> int: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def proposal(self) -> Optional[Dict[str, Any]]: ...
    @property
    def nominal_output(self) -> _F64: ...
    @property
    def model_output(self) -> _F64: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    def to_html(self, path: _Path) -> None: ...

_Model = Union[DiscreteModel, DiscreteModelMatrix, StateSpace]

@overload
def nominal_output(
    u: _Signal,
    y: _Signal,
    model: _Model,
    sensitivity: Sensitivity,
    *,
    r: Optional[_Signal] = None,
    columns: Optional[Mapping[str, Any]] = None,
    return_model_output: Literal[False] = False,
) -> _F64: ...
@overload
def nominal_output(
    u: _Signal,
    y: Optional[_Signal] = None,
    model: Optional[_Model] = None,
    sensitivity: Optional[Sensitivity] = None,
    *,
    r: Optional[_Signal] = None,
    columns: Optional[Mapping[str, Any]] = None,
    return_model_output: Literal[True],
) -> Tuple[_F64, _F64]: ...
def assess(
    r: _Signal,
    u: Optional[_Signal] = None,
    y: Optional[_Signal] = None,
    model: Optional[_Model] = None,
    sensitivity: Optional[Sensitivity] = None,
    *,
    columns: Optional[Mapping[str, Any]] = None,
    acf_lags: int = 30,
    ivar_lower: float = 0.95,
    ivar_upper: float = 1.05,
    u_offset: Union[None, float, Sequence[float]] = None,
    y_offset: Union[None, float, Sequence[float]] = None,
    u_min: Union[None, float, Sequence[float]] = None,
    u_max: Union[None, float, Sequence[float]] = None,
    model_error_length: Optional[int] = None,
    bootstrap_replicates: Optional[int] = None,
    confidence: Optional[float] = None,
    seed: Optional[int] = None,
    zones: Optional[Mapping[Union[str, int], Tuple[Any, Any]]] = None,
) -> Union[Assessment, MultivariableAssessment]: ...
class MultivariableAssessment:
    @property
    def ivar(self) -> List[Optional[float]]: ...
    @property
    def cvs(self) -> List[str]: ...
    @property
    def mvs(self) -> List[str]: ...
    @property
    def channels(self) -> List[Dict[str, Any]]: ...
    @property
    def effect(self) -> str: ...
    @property
    def y0(self) -> List[_F64]: ...
    @property
    def warnings(self) -> List[str]: ...
    @property
    def proposal(self) -> Optional[Dict[str, Any]]: ...
    def to_dict(self) -> Dict[str, Any]: ...
    def to_json(self) -> str: ...
    def to_html(self, path: _Path) -> None: ...

def assess_config(
    path: _Path, out: Optional[_Path] = None
) -> Union[Assessment, MultivariableAssessment]: ...
def read_manifest(path: _Path) -> List[Tuple[str, str]]: ...
