"""The slow and fast controllers as sampled-data units (the SlowRLC and FastLQR FMUs adapt these).

Every variable is declared here once; the units map them onto SlowParams / FastParams.
"""

from __future__ import annotations

import numpy as np

from ..plant.model import STATE_NAMES
from ..plant.plantunit import plant_parameter_variables, plant_params_from
from ..plant.unit import ParameterError, Unit, Variable
from .fast import FastController, FastParams
from .slow import PAPER_GAINS, SlowController, SlowParams
from .trajectory import PAPER_TARGET, Trajectory

AXES = ("0", "1", "2")  # base attitude, joint 1, joint 2
_AXIS_NAMES = ("base attitude", "joint 1", "joint 2")
_NOMINAL = "nominal_"


def _per_axis(stem, unit, descr, starts, causality="parameter", **kw):
    return [Variable(f"{stem}_{i}", causality, unit, f"{descr}, {axis}", float(s), **kw)
            for i, axis, s in zip(AXES, _AXIS_NAMES, starts)]


def _vec(values, stem):
    return tuple(values[f"{stem}_{i}"] for i in AXES)


_SLOW_INPUTS = ("q_0", "q_1", "q_2", "dq_0", "dq_1", "dq_2", "delta_11", "delta_12", "delta_21",
                "delta_22", "ddelta_11", "ddelta_12", "ddelta_21", "ddelta_22")
_UNITS = {"q": "rad", "dq": "rad/s", "delta": "m", "ddelta": "m/s"}


def _input(name):
    stem = name.split("_")[0]
    return Variable(name, "input", _UNITS[stem], f"measured {name} (plant output)")


def _declare_slow():
    g, d = PAPER_GAINS, SlowParams()
    out = [_input(n) for n in _SLOW_INPUTS]
    out += [Variable("tau_0", "output", "N.m", "base attitude torque tau_oj,0", depends_on_inputs=True),
            Variable("tau_ns1", "output", "N.m", "slow joint torque tau_ns,1", depends_on_inputs=True),
            Variable("tau_ns2", "output", "N.m", "slow joint torque tau_ns,2", depends_on_inputs=True)]
    out += _per_axis("qd", "rad", "desired trajectory q_d", PAPER_TARGET, "output")
    out += _per_axis("qh", "rad", "hybrid trajectory q_h (eq. 69)", PAPER_TARGET, "output", depends_on_inputs=True)
    out += _per_axis("F", "", "virtual force F (eq. 79)", (0, 0, 0), "output", depends_on_inputs=True)
    out += _per_axis("u_rc", "N.m", "saturated repetitive term sat(Q_0 z_0 + sum Q_k dz_k)", (0, 0, 0), "output")
    out += _per_axis("K0", "N.m", "gain K_0 of tanh(s) (eq. 46)", g["K_0"], min=0.0)
    out += _per_axis("K1", "N.m", "gain K_1 of tanh(e) (eq. 46)", g["K_1"], min=0.0)
    out += _per_axis("K2", "N.m", "gain K_2 of sgn(s) (eq. 46)", g["K_2"], min=0.0)
    out += _per_axis("Q0", "", "repetitive gain Q_0 (eq. 47)", g["Q_0"], min=0.0)
    out += _per_axis("Qk", "", "repetitive gain Q_k, k = 1..N (eq. 47)", g["Q_k"], min=0.0)
    out.append(Variable("N", "parameter", "", "number of resonators (eq. 47)", 3, type="Integer", min=0))
    out += _per_axis("a", "1/s", "command generator damping a (eq. 69)", g["a"], min=0.0)
    out += _per_axis("b", "1/s2", "command generator stiffness b (eq. 69)", g["b"], min=0.0)
    out.append(Variable("gamma_from_eq42", "parameter", "",
                        "take the saturation bounds from eq. 42 (else gamma_0..2)", True, type="Boolean"))
    out += _per_axis("gamma", "N.m", "saturation bound gamma of the repetitive term (eq. 48)", (0, 0, 0), min=0.0)
    out.append(Variable("gamma_margin", "parameter", "", "eq. 42: factor on max |tau_d|", d.gamma_margin, min=0.0))
    out.append(Variable("gamma_floor", "parameter", "", "eq. 42: added fraction of k_0 + k_1 + k_2", d.gamma_floor, min=0.0))
    out += _per_axis("qd_offset", "rad", "desired trajectory: offset", PAPER_TARGET)
    out += _per_axis("qd_amplitude", "rad", "desired trajectory: amplitude of sin(2 pi t / T)", (0, 0, 0))
    out.append(Variable("period", "parameter", "s", "period T of the trajectory and the resonators", d.trajectory.period, min=0.0))
    out.append(Variable("enable_rc", "parameter", "", "repetitive term on", True, type="Boolean"))
    out.append(Variable("enable_virtual_force", "parameter", "", "virtual force on (ILRCI; off: ILRC)", True, type="Boolean"))
    out.append(Variable("boundary_layer", "parameter", "", "sgn(s) -> sat(s / phi) for phi > 0 (not the paper)", 0.0, min=0.0))
    for name, descr in (("Qs_delta", "LQR weight on delta"), ("Qs_e", "LQR weight on e"),
                        ("Qs_ddelta", "LQR weight on ddelta"), ("Qs_de", "LQR weight on de"),
                        ("Rs", "LQR weight on F")):
        out.append(Variable(name, "parameter", "", "virtual force " + descr + " (eq. 77)",
                            getattr(d, name), min=0.0))
    out.append(Variable("rc_leakage", "parameter", "1/s", "leakage of z_0 (not the paper)", 0.0, min=0.0))
    out.append(Variable("rc_damping", "parameter", "", "damping ratio of the resonators (not the paper)", 0.0, min=0.0))
    out.append(Variable("anti_windup", "parameter", "", "stop the RC states while saturated (not the paper)", False, type="Boolean"))
    out.append(Variable("design_step", "parameter", "s",
                        "discrete LQR of the virtual force for this step; 0: continuous eq. 78 "
                        "(not the paper)", 0.0, min=0.0))
    out.append(Variable("input_delay", "parameter", "",
                        "steps from reading the inputs to the joint torques acting on the plant (2 "
                        "under a Jacobi master); > 0: predict the slow state that far ahead (not the paper)",
                        0, type="Integer", min=0))
    out.append(Variable("Kc_1", "parameter", "", "compensation K_c,1 of the slow model R (eq. 22)", 104.0, min=0.0))
    out.append(Variable("Kc_2", "parameter", "", "compensation K_c,2 of the slow model R (eq. 22)", 88.0, min=0.0))
    out += plant_parameter_variables(_NOMINAL, "controller's nominal model: ")
    return tuple(out)


_INFO_NAMES = {stem: [f"{stem}_{i}" for i in AXES] for stem in ("qd", "qh", "F", "u_rc")}


def trajectory_from(values) -> Trajectory:
    try:
        return Trajectory.sinusoid(_vec(values, "qd_offset"), _vec(values, "qd_amplitude"), values["period"])
    except ValueError as exc:
        raise ParameterError(str(exc)) from exc


class SlowUnit(Unit):
    """SlowRLC: the ILRC / ILRCI of eqs. 45-48 and 69-79 as a sampled-data unit."""

    VARIABLES = _declare_slow()
    STATE = ("rc_state", "delay_history")

    @property
    def rc_state(self) -> np.ndarray:
        """The evolving linear states [z_0, z_k, dz_k, e_h, de_h] of the controller."""
        return self.controller.w

    @rc_state.setter
    def rc_state(self, w) -> None:
        self.controller.w = np.array(w, dtype=float)

    @property
    def delay_history(self) -> np.ndarray:
        """The torques tau_oj of the last input_delay samples (oldest first)."""
        return self.controller.history

    @delay_history.setter
    def delay_history(self, hist) -> None:
        self.controller.history = np.array(hist, dtype=float).reshape(-1, 3)

    def slow_params(self) -> SlowParams:
        v = self.values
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
            raise ParameterError(str(exc)) from exc

    def setup(self) -> None:
        self.controller = SlowController(self.slow_params())

    def _compute(self, t, h=None):
        m = np.array(self.checked_inputs(_SLOW_INPUTS))
        ctl = self.controller
        if h is None:
            tau, info = ctl.start(t, m[0:3], m[3:6], m[6:10], m[10:14])
        else:
            tau, info = ctl.sample(t, h, m[0:3], m[3:6], m[6:10], m[10:14])
        v = self.values
        v["tau_0"], v["tau_ns1"], v["tau_ns2"] = tau.tolist()
        for stem, vec in info.items():
            v.update(zip(_INFO_NAMES[stem], vec.tolist()))

    def compute_initial_outputs(self) -> None:
        self._compute(self.time)

    def step(self, t: float, h: float) -> None:
        self._compute(t, h)
        self.controller.advance(h)


_FAST_INPUTS = ("tau_0", "tau_ns1", "tau_ns2") + STATE_NAMES


def _declare_fast():
    out = [Variable("tau_0", "input", "N.m", "base attitude torque (slow controller output)"),
           Variable("tau_ns1", "input", "N.m", "slow joint torque 1 (slow controller output)"),
           Variable("tau_ns2", "input", "N.m", "slow joint torque 2 (slow controller output)")]
    from ..plant.plantunit import PlantUnit
    plant_vars = {v.name: v for v in PlantUnit.VARIABLES}
    out += [Variable(n, "input", plant_vars[n].unit, f"measured {n} (plant output)") for n in STATE_NAMES]
    out += [Variable("tau_m1", "output", "N.m", "motor torque 1 after compensation (eq. 13)", depends_on_inputs=True),
            Variable("tau_m2", "output", "N.m", "motor torque 2 after compensation (eq. 13)", depends_on_inputs=True),
            Variable("tau_nf1", "output", "N.m", "fast LQR torque 1 (eq. 85)", depends_on_inputs=True),
            Variable("tau_nf2", "output", "N.m", "fast LQR torque 2 (eq. 85)", depends_on_inputs=True)]
    out.append(Variable("Kc_1", "parameter", "", "joint flexibility compensation K_c,1 (eq. 13)", 104.0, min=0.0))
    out.append(Variable("Kc_2", "parameter", "", "joint flexibility compensation K_c,2 (eq. 13)", 88.0, min=0.0))
    d = FastParams()
    for name, descr in (("Qf_base", "q_f1 (base deformation)"), ("Qf_dbase", "q_f2 (base rate)"),
                        ("Qf_joint", "q_f3 (joint deformation)"), ("Qf_djoint", "q_f4 (joint rate)"),
                        ("Rf", "tau_nf")):
        out.append(Variable(name, "parameter", "", f"fast LQR weight on {descr} (eq. 84)", getattr(d, name), min=0.0))
    out.append(Variable("enable_fast", "parameter", "", "fast LQR torque tau_nf on", True, type="Boolean"))
    out.append(Variable("enable_compensation", "parameter", "", "joint flexibility compensation on (off: K_c = 0)", True, type="Boolean"))
    out += _per_axis("design_q", "rad", "pose the fast model is designed at", PAPER_TARGET)
    out.append(Variable("design_step", "parameter", "s",
                        "discrete LQR on the sampled fast subsystem for this step; 0: continuous "
                        "eq. 86 (not the paper)", 0.0, min=0.0))
    out.append(Variable("input_delay", "parameter", "",
                        "steps from reading the inputs to tau_m acting on the plant (1 under a "
                        "Jacobi master); > 0: predict the plant state that far ahead (not the paper)",
                        0, type="Integer", min=0))
    out += plant_parameter_variables(_NOMINAL, "controller's nominal model: ")
    return tuple(out)


class FastUnit(Unit):
    """FastLQR: the fast LQR (eqs. 84-86) and the compensation of eq. 13, memoryless."""

    VARIABLES = _declare_fast()
    STATE = ("delay_history",)

    @property
    def delay_history(self) -> np.ndarray:
        """The torques [tau_0, tau_m1, tau_m2] the plant gets over the next input_delay steps."""
        return self.controller.history

    @delay_history.setter
    def delay_history(self, hist) -> None:
        self.controller.history = np.array(hist, dtype=float).reshape(-1, 3)

    def fast_params(self) -> FastParams:
        v = self.values
        try:
            return FastParams(K_c=(v["Kc_1"], v["Kc_2"]), Qf_base=v["Qf_base"], Qf_dbase=v["Qf_dbase"],
                              Qf_joint=v["Qf_joint"], Qf_djoint=v["Qf_djoint"], Rf=v["Rf"],
                              enable_fast=v["enable_fast"], enable_compensation=v["enable_compensation"],
                              design_pose=_vec(v, "design_q"), nominal=plant_params_from(v, _NOMINAL),
                              design_step=v["design_step"], input_delay=v["input_delay"])
        except ValueError as exc:
            raise ParameterError(str(exc)) from exc

    def setup(self) -> None:
        self.controller = FastController(self.fast_params())

    def _compute(self, h=None):
        m = self.checked_inputs(_FAST_INPUTS)
        x, tau_0, tau_ns = np.array(m[3:]), m[0], np.array(m[1:3])
        ctl = self.controller
        tau_m, tau_nf = ctl.start(x, tau_0, tau_ns) if h is None else ctl.sample(x, tau_0, tau_ns, h)
        v = self.values
        v["tau_m1"], v["tau_m2"] = tau_m.tolist()
        v["tau_nf1"], v["tau_nf2"] = tau_nf.tolist()

    def compute_initial_outputs(self) -> None:
        self._compute()

    def step(self, t: float, h: float) -> None:
        self._compute(h)
