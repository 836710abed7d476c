"""Parameters of the slow and fast controllers: one frozen object each, the paper's values as
defaults (section 4), our choices where the paper gives none (docs/reproduction.md).

Plain numpy: the unit declarations (and so scenario validation) read the defaults from here
without compiling the control laws.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from ..contract import ParameterError
from ..plant.params import DEFAULT_PARAMS, PlantParams
from .trajectory import PAPER_TARGET, Trajectory

#: the joint-flexibility compensation of eq. 13 (section 4): K_c = diag(104, 88)
PAPER_K_C = (104.0, 88.0)

PAPER_GAINS = dict(K_0=(200.0, 40.0, 20.0), K_1=(10.0, 5.0, 1.0), K_2=(10.0, 10.0, 2.0),
                   Q_0=(15.0, 40.0, 25.0), Q_k=(20.0, 20.0, 20.0), N=3, a=(5.0, 5.0, 5.0),
                   b=(5.0, 5.0, 5.0))


def _vec3(value, name):
    v = np.asarray(value, dtype=float)
    v = np.full(3, float(v)) if v.ndim == 0 else v.reshape(-1)
    if v.shape != (3,) or not np.all(np.isfinite(v)):
        raise ParameterError(f"{name} = {value!r} must be 3 finite numbers", name)
    return v


def check_weights(params, non_negative, positive) -> None:
    """ParameterError naming the first field of params that is not finite and >= 0 (or > 0)."""
    for name in non_negative:
        value = getattr(params, name)
        if not (np.isfinite(value) and value >= 0):
            raise ParameterError(f"{name} = {value!r} must be a finite non-negative number", name)
    for name in positive:
        value = getattr(params, name)
        if not (np.isfinite(value) and value > 0):
            raise ParameterError(f"{name} = {value!r} must be a finite positive number", name)


def _check_delay(params) -> None:
    """ParameterError unless ``input_delay`` is a non-negative integer (then made an int)."""
    d = params.input_delay
    if isinstance(d, bool) or int(d) != d or d < 0:
        raise ParameterError(f"input_delay = {d!r} must be a non-negative integer", "input_delay")
    object.__setattr__(params, "input_delay", int(d))


@dataclass(frozen=True)
class SlowParams:
    """Gains and switches of the slow controller; defaults are the paper's (section 4).

    Diagonal gains as 3-vectors [base, joint 1, joint 2]. ``gamma = None`` takes eq. 42: gamma_i =
    ``gamma_margin`` max_t |tau_d,i(t)| + ``gamma_floor`` (k_0,i + k_1,i + k_2,i), with tau_d of
    eq. 40 along q_d on the nominal model at delta = 0 (docs/paper-corrections.md; the paper gives no value).
    LQR weights of the virtual force (eq. 77): Q_s = diag(Qs_delta I_4, Qs_e I_3, Qs_ddelta I_4,
    Qs_de I_3), R_s = Rs I_3 (the paper gives none; Qs_ddelta = 300 is from docs/reproduction.md,
    with 1 the virtual force has no measurable effect). The design model is the slow model
    (eq. 75) of ``nominal`` at the target offset, at rest.
    """

    K_0: tuple = PAPER_GAINS["K_0"]
    K_1: tuple = PAPER_GAINS["K_1"]
    K_2: tuple = PAPER_GAINS["K_2"]
    Q_0: tuple = PAPER_GAINS["Q_0"]
    Q_k: tuple = PAPER_GAINS["Q_k"]
    N: int = 3
    a: tuple = PAPER_GAINS["a"]
    b: tuple = PAPER_GAINS["b"]
    gamma: tuple | None = None
    gamma_margin: float = 1.5
    gamma_floor: float = 0.1
    trajectory: Trajectory = field(default_factory=Trajectory)
    enable_rc: bool = True
    enable_virtual_force: bool = True
    boundary_layer: float = 0.0
    Qs_delta: float = 1.0e4
    Qs_e: float = 1.0
    Qs_ddelta: float = 300.0
    Qs_de: float = 1.0
    Rs: float = 1.0
    rc_leakage: float = 0.0
    rc_damping: float = 0.0
    anti_windup: bool = False
    K_c: tuple = PAPER_K_C
    nominal: PlantParams = DEFAULT_PARAMS
    input_delay: int = 0  #: ours: steps from reading the inputs to the joint torques acting
    design_step: float = 0.0  #: ours: > 0 discrete LQR of the virtual force for this step (s)

    def __post_init__(self):
        _check_delay(self)
        given = ("gamma",) if self.gamma is not None else ()  # None: from eq. 42
        for name in ("K_0", "K_1", "K_2", "Q_0", "Q_k", "a", "b") + given:
            v = _vec3(getattr(self, name), name)
            if np.any(v < 0):
                raise ParameterError(f"{name} = {tuple(v.tolist())} must not be negative", name)
            object.__setattr__(self, name, tuple(v))
        if int(self.N) != self.N or self.N < 0:
            raise ParameterError(f"N = {self.N!r} must be a non-negative integer", "N")
        check_weights(self, ("gamma_margin", "gamma_floor", "boundary_layer", "Qs_delta", "Qs_e",
                             "Qs_ddelta", "Qs_de", "rc_leakage", "rc_damping", "design_step"), ("Rs",))

    def replace(self, **changes) -> "SlowParams":
        return replace(self, **changes)


@dataclass(frozen=True)
class FastParams:
    """Gains and switches of the fast controller (K_c is the paper's; the LQR weights are ours).

    Default weights Q_f = diag(1, 1, 1000, 1000, 1, 1), R_f = 100 I: the search of
    docs/reproduction.md (bench/study.py, experiment "lqr"); Q_f = R_f = I gives poles near
    -7000 1/s that a 1 kHz sampled controller cannot carry, R_f = 1000 leaves the compensated
    joint mode (about 230 rad/s) unstable in closed loop with the slow controller.
    """

    K_c: tuple = PAPER_K_C
    Qf_base: float = 1.0
    Qf_dbase: float = 1.0
    Qf_joint: float = 1000.0
    Qf_djoint: float = 1.0
    Rf: float = 100.0
    enable_fast: bool = True
    enable_compensation: bool = True
    design_pose: tuple = PAPER_TARGET
    nominal: PlantParams = DEFAULT_PARAMS
    design_step: float = 0.0  #: ours: > 0 discrete LQR for this step (s); 0 continuous (eq. 86)
    input_delay: int = 0  #: ours: steps from reading the inputs to tau_m acting on the plant

    def __post_init__(self):
        K_c = np.asarray(self.K_c, float).reshape(-1)
        if K_c.shape != (2,) or not np.all(np.isfinite(K_c)) or np.any(K_c < 0):
            raise ParameterError(f"K_c = {self.K_c!r} must be 2 finite non-negative numbers", "K_c")
        object.__setattr__(self, "K_c", tuple(K_c))
        check_weights(self, ("Qf_base", "Qf_dbase", "Qf_joint", "Qf_djoint", "design_step"), ("Rf",))
        _check_delay(self)

    def replace(self, **changes) -> "FastParams":
        return replace(self, **changes)

    @property
    def effective_K_c(self) -> np.ndarray:
        return np.array(self.K_c) if self.enable_compensation else np.zeros(2)


__all__ = ["FastParams", "PAPER_GAINS", "PAPER_K_C", "SlowParams", "check_weights"]
