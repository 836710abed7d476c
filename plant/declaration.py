"""The plant unit's names and variables, declared once (plain numpy: no compiled code here).

The FlexibleSpaceRobot FMU's model description, the in-process engine and scenario validation
read this declaration; :mod:`flexrobot.plant.plantunit` implements it.
"""

from __future__ import annotations

import math

import numpy as np

from ..contract import ParameterError, Registration, Variable
from .params import PARAMETER_INFO, PlantParams

#: generalized coordinates, in the order of the state vector (docs/conventions.md)
COORDINATES = ("q_b", "q_0", "q_1", "q_2", "delta_11", "delta_12", "delta_21", "delta_22",
               "q_m1", "q_m2")
VELOCITIES = tuple("d" + name for name in COORDINATES)
STATE_NAMES = COORDINATES + VELOCITIES
#: (state, its time derivative) of the continuous-time form (Model Exchange): a coordinate's is
#: its velocity, a velocity's the acceleration der(dq)
CONTINUOUS_STATES = tuple(zip(STATE_NAMES, VELOCITIES + tuple(f"der({v})" for v in VELOCITIES)))
#: the coordinates and the velocities as arrays too (FMI 3.0)
OUTPUT_ARRAYS = {"q": ("the 10 generalized coordinates (units: those of q_b ... q_m2)", COORDINATES),
                 "dq": ("the 10 generalized velocities (units: those of dq_b ... dq_m2)", VELOCITIES)}
INPUT_NAMES = ("tau_0", "tau_m1", "tau_m2")
#: The paper's initial state (section 4).
INITIAL_STATE = np.array([0.0, 1.9, 0.7, 0.5, 0, 0, 0, 0, 0.7, 0.5] + [0.0] * 10)
#: integration methods over a communication step (plant/integrate.py); the first is the default
METHODS = ("rk6", "dopri5", "rk4")
#: rk6's substep must stay below this: the 225 rad/s mode's stability limit (docs/plant.md)
RK6_MAX_STABLE = 7.5e-3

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
DERIVED_OUTPUTS = (
    Variable("sigma_1", "output", "rad", "joint 1 deformation q_m1 - q_1"),
    Variable("sigma_2", "output", "rad", "joint 2 deformation q_m2 - q_2"),
    Variable("x_e", "output", "m", "x of the tip of link 2 (system centre of mass at the origin)"),
    Variable("y_e", "output", "m", "y of the tip of link 2 (system centre of mass at the origin)"),
    Variable("E_total", "output", "J", "total energy, kinetic + potential"),
)
_DEFAULTS = PlantParams()


def state_unit(name: str) -> str:
    """The SI unit of a state entry (a coordinate or its velocity)."""
    if name in _COORD_INFO:
        return _COORD_INFO[name][0]
    return _COORD_INFO[name[1:]][0] + "/s"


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
    except ParameterError as exc:
        if not prefix:
            raise
        raise ParameterError(prefix + str(exc), prefix + exc.parameter) from exc


def check_integrator(method: str, rtol: float, atol: float, max_substep: float,
                     rk6_max_substep: float) -> None:
    """ParameterError naming the first invalid integrator setting."""
    if method not in METHODS:
        raise ParameterError(f"integrator = {method!r} is not an integration method (one of {', '.join(METHODS)})",
                             "integrator")
    for name, value in (("rtol", rtol), ("atol", atol), ("max_substep", max_substep),
                        ("rk6_max_substep", rk6_max_substep)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{name} = {value!r} must be a finite positive number", name)
    if rk6_max_substep > RK6_MAX_STABLE:
        raise ParameterError(f"rk6_max_substep = {rk6_max_substep!r} s must be at most {RK6_MAX_STABLE:g} s: "
                             f"beyond it rk6 is unstable for this plant", "rk6_max_substep")


def plant_unit_params(values: dict) -> PlantParams:
    """The plant unit's parameter values checked: its PlantParams, the integrator settings and
    a finite initial state (ParameterError naming the parameter otherwise)."""
    params = plant_params_from(values)
    check_integrator(values["integrator"], values["rtol"], values["atol"], values["max_substep"],
                     values["rk6_max_substep"])
    for name in STATE_NAMES:
        if not math.isfinite(values[name + "_start"]):
            raise ParameterError(f"{name}_start = {values[name + '_start']!r} must be finite",
                                 name + "_start")
    return params


def _declare() -> tuple[Variable, ...]:
    out = [Variable(n, "input", "N.m", _INPUT_INFO[n]) for n in INPUT_NAMES]
    # the state in its own order (coordinates, then velocities): y[:20] is the state vector
    out += [Variable(name, "output", unit, descr) for name, (unit, descr) in _COORD_INFO.items()]
    out += [Variable("d" + name, "output", unit + "/s", "velocity of " + name)
            for name, (unit, _) in _COORD_INFO.items()]
    out.extend(DERIVED_OUTPUTS)
    out.extend(plant_parameter_variables())
    out.append(Variable("integrator", "parameter", "",
                        "integration over a communication step: rk6 (default: sixth order, fixed "
                        "substeps of at most rk6_max_substep), dopri5 (adaptive, rtol and atol) or "
                        "rk4 (fixed substeps of at most max_substep)", METHODS[0], type="Enumeration",
                        items=METHODS))
    out.append(Variable("rtol", "parameter", "", "relative tolerance of dopri5", 1e-9, min=0.0))
    out.append(Variable("atol", "parameter", "", "absolute tolerance of dopri5", 1e-12, min=0.0))
    out.append(Variable("max_substep", "parameter", "s", "largest rk4 substep", 2.5e-4, min=0.0))
    out.append(Variable("rk6_max_substep", "parameter", "s",
                        "largest rk6 substep: the communication step is split into the fewest "
                        "equal substeps no longer than this (stable below 1.76 / the fastest mode: "
                        "7.8 ms for the paper's plant)", 1e-3, min=0.0, max=RK6_MAX_STABLE))
    for name, start in zip(STATE_NAMES, INITIAL_STATE):
        out.append(Variable(name + "_start", "parameter", state_unit(name),
                            f"initial value of {name}", float(start)))
    return tuple(out)


PLANT_VARIABLES = _declare()

#: the plant's registration as a unit (pyproject.toml's entry point flexrobot.units)
REGISTRATION = Registration(
    "FlexibleSpaceRobot", "Fully flexible free-floating space robot (Fu & Chen 2020), 10 DOF",
    variables=f"{__name__}:PLANT_VARIABLES", check=f"{__name__}:plant_unit_params",
    unit="flexrobot.plant.plantunit:PlantUnit")
