"""The SlowRLC and FastLQR units' variables, declared once, and their parameter objects.

Plain numpy: the FMU model descriptions, the in-process engine and scenario validation read these
declarations without compiling the control laws (:mod:`flexrobot.controllers.units` implements
them). Every default comes from :class:`SlowParams` / :class:`FastParams`.
"""

from __future__ import annotations

from ..contract import ParameterError, Registration, Variable
from ..plant.declaration import STATE_NAMES, plant_parameter_variables, plant_params_from, state_unit
from .params import FastParams, SlowParams
from .trajectory import Trajectory

AXES = ("0", "1", "2")  # base attitude, joint 1, joint 2
_AXIS_NAMES = ("base attitude", "joint 1", "joint 2")
_NOMINAL = "nominal_"
_SLOW = SlowParams()
_FAST = FastParams()


def _per_axis(stem, unit, descr, starts, causality="parameter", **kw):
    return [Variable(f"{stem}_{i}", causality, unit, f"{descr}, {axis}", float(s), **kw)
            for i, axis, s in zip(AXES, _AXIS_NAMES, starts)]


def _vec(values, stem):
    return tuple(values[f"{stem}_{i}"] for i in AXES)


SLOW_INPUTS = ("q_0", "q_1", "q_2", "dq_0", "dq_1", "dq_2", "delta_11", "delta_12", "delta_21",
               "delta_22", "ddelta_11", "ddelta_12", "ddelta_21", "ddelta_22")
FAST_INPUTS = ("tau_0", "tau_ns1", "tau_ns2") + STATE_NAMES


def _weights(params, names_and_roles, role):
    return [Variable(name, "parameter", "", f"{role} {descr}", getattr(params, name), min=0.0)
            for name, descr in names_and_roles]


def _compensation(role):
    return [Variable(f"Kc_{i + 1}", "parameter", "", f"{role} K_c,{i + 1}", k, min=0.0)
            for i, k in enumerate(_SLOW.K_c)]


def _declare_slow():
    d = _SLOW
    out = [Variable(n, "input", state_unit(n), f"measured {n} (plant output)") for n in SLOW_INPUTS]
    out += [Variable("tau_0", "output", "N.m", "base attitude torque tau_oj,0", depends_on_inputs=True),
            Variable("tau_ns1", "output", "N.m", "slow joint torque tau_ns,1", depends_on_inputs=True),
            Variable("tau_ns2", "output", "N.m", "slow joint torque tau_ns,2", depends_on_inputs=True)]
    out += _per_axis("qd", "rad", "desired trajectory q_d", d.trajectory.offset, "output")
    out += _per_axis("qh", "rad", "hybrid trajectory q_h (eq. 69)", d.trajectory.offset, "output",
                     depends_on_inputs=True)
    out += _per_axis("F", "", "virtual force F (eq. 79)", (0, 0, 0), "output", depends_on_inputs=True)
    out += _per_axis("u_rc", "N.m", "saturated repetitive term sat(Q_0 z_0 + sum Q_k dz_k)", (0, 0, 0), "output")
    out += _per_axis("K0", "N.m", "gain K_0 of tanh(s) (eq. 46)", d.K_0, min=0.0)
    out += _per_axis("K1", "N.m", "gain K_1 of tanh(e) (eq. 46)", d.K_1, min=0.0)
    out += _per_axis("K2", "N.m", "gain K_2 of sgn(s) (eq. 46)", d.K_2, min=0.0)
    out += _per_axis("Q0", "", "repetitive gain Q_0 (eq. 47)", d.Q_0, min=0.0)
    out += _per_axis("Qk", "", "repetitive gain Q_k, k = 1..N (eq. 47)", d.Q_k, min=0.0)
    out.append(Variable("N", "parameter", "", "number of resonators (eq. 47)", d.N, type="Integer", min=0))
    out += _per_axis("a", "1/s", "command generator damping a (eq. 69)", d.a, min=0.0)
    out += _per_axis("b", "1/s2", "command generator stiffness b (eq. 69)", d.b, min=0.0)
    out.append(Variable("gamma_from_eq42", "parameter", "",
                        "take the saturation bounds from eq. 42 (else gamma_0..2)", True, type="Boolean"))
    out += _per_axis("gamma", "N.m", "saturation bound gamma of the repetitive term (eq. 48)", (0, 0, 0), min=0.0)
    out.append(Variable("gamma_margin", "parameter", "", "eq. 42: factor on max |tau_d|", d.gamma_margin, min=0.0))
    out.append(Variable("gamma_floor", "parameter", "", "eq. 42: added fraction of k_0 + k_1 + k_2", d.gamma_floor, min=0.0))
    out += _per_axis("qd_offset", "rad", "desired trajectory: offset", d.trajectory.offset)
    out += _per_axis("qd_amplitude", "rad", "desired trajectory: amplitude of sin(2 pi t / T)", (0, 0, 0))
    out.append(Variable("period", "parameter", "s", "period T of the trajectory and the resonators", d.trajectory.period, min=0.0))
    out.append(Variable("enable_rc", "parameter", "", "repetitive term on", d.enable_rc, type="Boolean"))
    out.append(Variable("enable_virtual_force", "parameter", "", "virtual force on (ILRCI; off: ILRC)",
                        d.enable_virtual_force, type="Boolean"))
    out.append(Variable("boundary_layer", "parameter", "", "sgn(s) -> sat(s / phi) for phi > 0 (not the paper)",
                        d.boundary_layer, min=0.0))
    out += _weights(d, (("Qs_delta", "on delta"), ("Qs_e", "on e"), ("Qs_ddelta", "on ddelta"),
                        ("Qs_de", "on de"), ("Rs", "on F")), "virtual force LQR weight (eq. 77)")
    out.append(Variable("rc_leakage", "parameter", "1/s", "leakage of z_0 (not the paper)", d.rc_leakage, min=0.0))
    out.append(Variable("rc_damping", "parameter", "", "damping ratio of the resonators (not the paper)",
                        d.rc_damping, min=0.0))
    out.append(Variable("anti_windup", "parameter", "", "stop the RC states while saturated (not the paper)",
                        d.anti_windup, type="Boolean"))
    out += _sampled(d, "the virtual force (eq. 78)", "the joint torques", 2, "the slow state")
    out += _compensation("compensation of the slow model R (eq. 22):")
    out += plant_parameter_variables(_NOMINAL, "controller's nominal model: ")
    return tuple(out)


def _sampled(params, law, torques, jacobi_delay, state):
    """design_step and input_delay: the sampled design and the host-delay prediction (ours)."""
    return [Variable("design_step", "parameter", "s",
                     f"discrete LQR of {law} for this step; 0: the continuous design (not the paper)",
                     params.design_step, min=0.0),
            Variable("input_delay", "parameter", "",
                     f"steps from reading the inputs to {torques} acting on the plant ({jacobi_delay} "
                     f"under a Jacobi master); > 0: predict {state} that far ahead (not the paper)",
                     params.input_delay, type="Integer", min=0)]


def _declare_fast():
    out = [Variable("tau_0", "input", "N.m", "base attitude torque (slow controller output)"),
           Variable("tau_ns1", "input", "N.m", "slow joint torque 1 (slow controller output)"),
           Variable("tau_ns2", "input", "N.m", "slow joint torque 2 (slow controller output)")]
    out += [Variable(n, "input", state_unit(n), f"measured {n} (plant output)") for n in STATE_NAMES]
    out += [Variable("tau_m1", "output", "N.m", "motor torque 1 after compensation (eq. 13)", depends_on_inputs=True),
            Variable("tau_m2", "output", "N.m", "motor torque 2 after compensation (eq. 13)", depends_on_inputs=True),
            Variable("tau_nf1", "output", "N.m", "fast LQR torque 1 (eq. 85)", depends_on_inputs=True),
            Variable("tau_nf2", "output", "N.m", "fast LQR torque 2 (eq. 85)", depends_on_inputs=True)]
    out += _compensation("joint flexibility compensation (eq. 13):")
    out += _weights(_FAST, (("Qf_base", "on q_f1 (base deformation)"), ("Qf_dbase", "on q_f2 (base rate)"),
                            ("Qf_joint", "on q_f3 (joint deformation)"), ("Qf_djoint", "on q_f4 (joint rate)"),
                            ("Rf", "on tau_nf")), "fast LQR weight (eq. 84)")
    out.append(Variable("enable_fast", "parameter", "", "fast LQR torque tau_nf on", _FAST.enable_fast, type="Boolean"))
    out.append(Variable("enable_compensation", "parameter", "", "joint flexibility compensation on (off: K_c = 0)",
                        _FAST.enable_compensation, type="Boolean"))
    out += _per_axis("design_q", "rad", "pose the fast model is designed at", _FAST.design_pose)
    out += _sampled(_FAST, "the sampled fast subsystem (eq. 86)", "tau_m", 1, "the plant state")
    out += plant_parameter_variables(_NOMINAL, "controller's nominal model: ")
    return tuple(out)


SLOW_VARIABLES = _declare_slow()
FAST_VARIABLES = _declare_fast()


def trajectory_from(values) -> Trajectory:
    """The desired trajectory q_d = offset + amplitude sin(2 pi t / T) from the unit's values."""
    return Trajectory.sinusoid(_vec(values, "qd_offset"), _vec(values, "qd_amplitude"), values["period"])


def _unit_error(exc: ValueError, values: dict) -> ParameterError:
    """A parameter object's error with the unit's variable named where the field is one."""
    name = getattr(exc, "parameter", None)
    return ParameterError(str(exc), name if name in values else None)


def slow_params(values: dict) -> SlowParams:
    """SlowParams from the SlowRLC unit's values; ParameterError naming the problem."""
    v = values
    try:
        return SlowParams(
            K_0=_vec(v, "K0"), K_1=_vec(v, "K1"), K_2=_vec(v, "K2"), Q_0=_vec(v, "Q0"),
            Q_k=_vec(v, "Qk"), N=v["N"], a=_vec(v, "a"), b=_vec(v, "b"),
            gamma=None if v["gamma_from_eq42"] else _vec(v, "gamma"),
            gamma_margin=v["gamma_margin"], gamma_floor=v["gamma_floor"],
            trajectory=trajectory_from(v), enable_rc=v["enable_rc"],
            enable_virtual_force=v["enable_virtual_force"], boundary_layer=v["boundary_layer"],
            Qs_delta=v["Qs_delta"], Qs_e=v["Qs_e"], Qs_ddelta=v["Qs_ddelta"], Qs_de=v["Qs_de"],
            Rs=v["Rs"], rc_leakage=v["rc_leakage"], rc_damping=v["rc_damping"],
            anti_windup=v["anti_windup"], K_c=(v["Kc_1"], v["Kc_2"]),
            nominal=plant_params_from(v, _NOMINAL), input_delay=v["input_delay"],
            design_step=v["design_step"])
    except ValueError as exc:
        raise _unit_error(exc, v) from exc


def fast_params(values: dict) -> FastParams:
    """FastParams from the FastLQR unit's values; ParameterError naming the problem."""
    v = values
    try:
        return FastParams(K_c=(v["Kc_1"], v["Kc_2"]), Qf_base=v["Qf_base"], Qf_dbase=v["Qf_dbase"],
                          Qf_joint=v["Qf_joint"], Qf_djoint=v["Qf_djoint"], Rf=v["Rf"],
                          enable_fast=v["enable_fast"], enable_compensation=v["enable_compensation"],
                          design_pose=_vec(v, "design_q"), nominal=plant_params_from(v, _NOMINAL),
                          design_step=v["design_step"], input_delay=v["input_delay"])
    except ValueError as exc:
        raise _unit_error(exc, v) from exc


#: the controllers' registrations as units (pyproject.toml's entry points flexrobot.units)
SLOW_REGISTRATION = Registration(
    "SlowRLC", "Slow-subsystem input-limited repetitive learning controller ILRC / ILRCI",
    variables=f"{__name__}:SLOW_VARIABLES", check=f"{__name__}:slow_params",
    unit="flexrobot.controllers.units:SlowUnit")
FAST_REGISTRATION = Registration(
    "FastLQR", "Fast-subsystem LQR and joint flexibility compensation",
    variables=f"{__name__}:FAST_VARIABLES", check=f"{__name__}:fast_params",
    unit="flexrobot.controllers.units:FastUnit")
