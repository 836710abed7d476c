"""The plant as a sampled-data unit (the FlexibleSpaceRobot FMU adapts this class)."""

from __future__ import annotations

import numpy as np

from .integrate import METHODS, IntegrationError, Integrator
from .model import INITIAL_STATE, INPUT_NAMES, STATE_NAMES, _outputs
from .params import PARAMETER_INFO, PlantParams
from .unit import ParameterError, StepError, Unit, Variable

_COORD_INFO = {
    "q_b": ("m", "base spring deformation"),
    "q_0": ("rad", "base attitude"),
    "q_1": ("rad", "angle of link 1 relative to the base"),
    "q_2": ("rad", "angle of link 2 relative to link 1"),
    "delta_11": ("m", "modal coordinate of link 1, mode 1"),
    "delta_12": ("m", "modal coordinate of link 1, mode 2"),
    "delta_21": ("m", "modal coordinate of link 2, mode 1"),
    "delta_22": ("m", "modal coordinate of link 2, mode 2"),
    "q_m1": ("rad", "rotor angle of motor 1"),
    "q_m2": ("rad", "rotor angle of motor 2"),
}
_INPUT_INFO = {
    "tau_0": "base attitude torque",
    "tau_m1": "torque of motor 1",
    "tau_m2": "torque of motor 2",
}
_DERIVED = (
    Variable("sigma_1", "output", "rad", "joint 1 deformation q_m1 - q_1"),
    Variable("sigma_2", "output", "rad", "joint 2 deformation q_m2 - q_2"),
    Variable("x_e", "output", "m", "x of the tip of link 2 (system centre of mass at the origin)"),
    Variable("y_e", "output", "m", "y of the tip of link 2 (system centre of mass at the origin)"),
    Variable("E_total", "output", "J", "total energy, kinetic + potential"),
)
_DEFAULTS = PlantParams()


def _velocity_unit(unit: str) -> str:
    return unit + "/s"


def plant_parameter_variables(prefix: str = "", role: str = "") -> list[Variable]:
    """The physical parameters of PlantParams as variables named prefix + field."""
    out = [Variable(prefix + name, "parameter", unit, role + descr, getattr(_DEFAULTS, name),
                    min=0.0)
           for name, (unit, descr) in PARAMETER_INFO.items()]
    out.append(Variable(prefix + "printed_modal_stiffness", "parameter", "",
                        role + "use the paper's printed modal stiffness EI l / 2 (comparison only)",
                        False, type="Boolean"))
    return out


def plant_params_from(values: dict, prefix: str = "") -> PlantParams:
    """PlantParams from the values of the variables of plant_parameter_variables(prefix)."""
    try:
        return PlantParams(**{n: values[prefix + n] for n in PARAMETER_INFO},
                           printed_modal_stiffness=values[prefix + "printed_modal_stiffness"])
    except ValueError as exc:
        where = f" (variables {prefix}*)" if prefix else ""
        raise ParameterError(f"{exc}{where}") from exc


def _declare() -> tuple[Variable, ...]:
    out = [Variable(n, "input", "N.m", _INPUT_INFO[n]) for n in INPUT_NAMES]
    for name, (unit, descr) in _COORD_INFO.items():
        out.append(Variable(name, "output", unit, descr))
        out.append(Variable("d" + name, "output", _velocity_unit(unit), "velocity of " + name))
    out.extend(_DERIVED)
    out.extend(plant_parameter_variables())
    out.append(Variable("integrator", "parameter", "",
                        "integration over a communication step: rk6 (default: sixth order, fixed "
                        "substeps of at most rk6_max_substep), dopri5 (adaptive, rtol and atol) or "
                        "rk4 (fixed substeps of at most max_substep)", "rk6", type="String"))
    out.append(Variable("rtol", "parameter", "", "relative tolerance of dopri5", 1e-9, min=0.0))
    out.append(Variable("atol", "parameter", "", "absolute tolerance of dopri5", 1e-12, min=0.0))
    out.append(Variable("max_substep", "parameter", "s", "largest rk4 substep", 2.5e-4, min=0.0))
    out.append(Variable("rk6_max_substep", "parameter", "s",
                        "largest rk6 substep: the communication step is split into the fewest "
                        "equal substeps no longer than this", 1e-3, min=0.0))
    for name, start in zip(STATE_NAMES, INITIAL_STATE):
        unit, _ = _COORD_INFO[name.removeprefix("d") if name not in _COORD_INFO else name]
        if name not in _COORD_INFO:
            unit = _velocity_unit(unit)
        out.append(Variable(name + "_start", "parameter", unit, f"initial value of {name}",
                            float(start)))
    return tuple(out)


class PlantUnit(Unit):
    """The 10-DOF plant; inputs held over each communication step, integrated by Integrator."""

    VARIABLES = _declare()
    STATE = ("x", "integrator")
    _OUTPUTS = STATE_NAMES + tuple(v.name for v in _DERIVED)

    def setup(self) -> None:
        v = self.values
        self.params = plant_params_from(v)
        try:
            if v["integrator"] not in METHODS:
                raise ValueError(f"integrator = {v['integrator']!r} must be one of {METHODS}")
            self.integrator = Integrator(self.params, v["integrator"], v["rtol"], v["atol"],
                                         v["max_substep"], v["rk6_max_substep"])
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc
        self.x = np.array([v[n + "_start"] for n in STATE_NAMES], dtype=float)
        if not np.all(np.isfinite(self.x)):
            raise ParameterError("the initial state has a non-finite entry")
        self._publish()

    def compute_initial_outputs(self) -> None:
        pass

    def _publish(self) -> None:
        out = np.empty(5)
        _outputs(self.x, self.params.packed, self.params.gram, out)
        self.values.update(zip(self._OUTPUTS, self.x.tolist() + out.tolist()))

    def step(self, t: float, h: float) -> None:
        u = self.checked_inputs(INPUT_NAMES)
        try:
            self.x = self.integrator.advance(self.x, u, h)
        except IntegrationError as exc:
            raise StepError(f"plant at t = {t:.6g} s: {exc}") from exc
        self._publish()


__all__ = ["PlantUnit", "plant_parameter_variables", "plant_params_from"]
