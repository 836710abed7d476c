"""The master on FMUs like other people's: no output dependencies declared (so every output counts
as depending on every input, and a loop is an algebraic loop), a feedthrough cycle (also stiff,
for iterative coupling), a two-body mechanical loop with an exact step, typed connections, and
FMUs the master refuses.

Toy FMUs (tests/toy_fmus/, built once per session): Oscillator (one body of a two-body spring,
exact over a step with the other body's position held), Affine (y = a u + b), Plant (y' = g u,
exact), Typed (Integer, Boolean and String inputs latched and echoed), Copy (no FMU state).
Every expectation is an independent recurrence written from the definitions of the algorithms
(docs/master.md), not from the master's code.
"""

import math
import warnings
import zipfile

import numpy as np
import pytest

from flexrobot.contract import FlexrobotWarning, ScenarioError
from flexrobot.robot import run_scenario
from flexrobot.cosim.scenario import load_scenario

H = 0.01


def scenario(toys, components, connections, *, stop=1.0, h=H, record=None, **experiment):
    data = {"name": "toy", "experiment": {"stop_time": stop, "step_size": h, **experiment},
            "components": {n: {"fmu": str(toys[fmu]), "parameters": p} for n, (fmu, p) in components.items()},
            "connections": [{"from": a, "to": b} for a, b in connections]}
    if record:
        data["output"] = {"variables": record}
    return data


def run(data):
    summary = run_scenario(data, engine="fmpy", plots=False)
    assert summary["completed"], summary["stop_reason"]
    return summary


def recorded(data, tmp_path, name):
    summary = run_scenario(data, out_dir=tmp_path / name, plots=False)
    assert summary["completed"], summary["stop_reason"]
    table = np.loadtxt(tmp_path / name / "results.csv", delimiter=",", skiprows=1, ndmin=2)
    header = (tmp_path / name / "results.csv").read_text().splitlines()[0].split(",")
    return summary, {c: table[:, i] for i, c in enumerate(header)}


# ---- the three-part control loop: ctrl (u = a y_s + b), plant (y' = g u), sensor (y_s = y) ------

A, B, G, Y0 = -4.0, 2.0, 1.5, 0.3
LOOP = {"ctrl": ("Affine", {"a": A, "b": B}), "plant": ("Plant", {"g": G, "y0": Y0}),
        "sensor": ("Affine", {"a": 1.0, "b": 0.0})}
LOOP_WIRES = [("sensor.y", "ctrl.u"), ("ctrl.y", "plant.u"), ("plant.y", "sensor.u")]
RECORD = ["ctrl.y", "plant.y", "sensor.y"]


def loop_initial(order):
    """(ctrl.y, plant.y, sensor.y) at t_0 after sequential initialization in ``order``: each
    component leaves initialization on the outputs of those before it, or its start input 0."""
    source = {"ctrl": "sensor", "plant": "ctrl", "sensor": "plant"}
    output = {"ctrl": lambda u: A * u + B, "plant": lambda u: Y0, "sensor": lambda u: u}
    y = {}
    for comp in order:
        y[comp] = output[comp](y.get(source[comp], 0.0))
    return y["ctrl"], y["plant"], y["sensor"]


def loop_reference(update, n, order=("ctrl", "plant", "sensor")):
    """(ctrl.y, plant.y, sensor.y) at t_0 .. t_n from the one-step map ``update``."""
    state = loop_initial(order)
    out = [state]
    for _ in range(n):
        state = update(*state)
        out.append(state)
    return np.array(out)


def jacobi(yc, yp, ys):  # every input from the previous step's outputs
    return A * ys + B, yp + G * H * yc, yp


def order_sensor_ctrl_plant(yc, yp, ys):
    ys = yp
    yc = A * ys + B
    return yc, yp + G * H * yc, ys


def order_plant_ctrl_sensor(yc, yp, ys):
    yp = yp + G * H * yc
    yc = A * ys + B
    return yc, yp, yp


def test_no_dependencies_declared_counts_as_feedthrough(toys):
    from flexrobot.cosim import FMUComponent

    for toy in ("Affine", "Plant", "Oscillator"):
        assert FMUComponent("x", toys[toy]).is_sampler, toy
    assert not FMUComponent("x", toys["Typed"]).is_sampler


@pytest.mark.parametrize("experiment,update", [
    ({"algorithm": "jacobi"}, jacobi),
    ({"order": ["sensor", "ctrl", "plant"]}, order_sensor_ctrl_plant),
    ({"order": ["plant", "ctrl", "sensor"]}, order_plant_ctrl_sensor),
], ids=["jacobi", "gs-sensor-ctrl-plant", "gs-plant-ctrl-sensor"])
def test_feedthrough_cycle_runs_as_the_algorithm_defines(toys, tmp_path, experiment, update):
    data = scenario(toys, LOOP, LOOP_WIRES, record=RECORD, **experiment)
    with warnings.catch_warnings():
        warnings.simplefilter("error", FlexrobotWarning)  # no loop to break: none warned about
        summary, cols = recorded(data, tmp_path, "loop")
    got = np.column_stack([cols[c] for c in RECORD])
    order = experiment.get("order", ["ctrl", "plant", "sensor"])
    np.testing.assert_allclose(got, loop_reference(update, 100, order), rtol=1e-12, atol=1e-14)
    assert summary["coupling"]["order"] == order


def test_gauss_seidel_breaks_the_cycle_by_the_documented_rule_and_says_so(toys, tmp_path):
    data = scenario(toys, LOOP, LOOP_WIRES, record=RECORD)
    with pytest.warns(FlexrobotWarning, match=r"Gauss-Seidel breaks it at sensor.y -> ctrl.u \(delay 1 step"):
        summary, cols = recorded(data, tmp_path, "gs")
    coupling = summary["coupling"]
    assert coupling["order"] == ["ctrl", "plant", "sensor"] and coupling["broken"] == ["sensor.y -> ctrl.u"]
    rows = {r["connection"]: r for r in coupling["connections"]}
    assert rows["sensor.y -> ctrl.u"] == {"connection": "sensor.y -> ctrl.u", "delay_steps": 1, "breaks_loop": True}
    assert rows["ctrl.y -> plant.u"]["delay_steps"] == 0 and "breaks_loop" not in rows["ctrl.y -> plant.u"]

    def broken_at_sensor(yc, yp, ys):
        yc = A * ys + B
        yp = yp + G * H * yc
        return yc, yp, yp

    got = np.column_stack([cols[c] for c in RECORD])
    np.testing.assert_allclose(got, loop_reference(broken_at_sensor, 100), rtol=1e-12, atol=1e-14)


@pytest.mark.parametrize("order,problem", [
    (["ctrl", "plant"], "misses sensor"),
    (["ctrl", "plant", "sensor", "ctrl"], "ctrl named more than once"),
    (["ctrl", "plant", "sensr"], "unknown component 'sensr' (did you mean 'sensor'?)"),
])
def test_an_order_that_is_not_every_component_once_is_refused(toys, order, problem):
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenario(toys, LOOP, LOOP_WIRES, order=order))
    assert any(p.startswith("experiment.order: ") and problem in p for p in info.value.problems), info.value.problems


# ---- a stiff two-body mechanical loop ---------------------------------------------------------

M1, M2, X1, X2 = 1.0, 2.0, 0.1, -0.05


def bodies(k):
    return {"A": ("Oscillator", {"m": M1, "k": k, "x0": X1}), "B": ("Oscillator", {"m": M2, "k": k, "x0": X2})}


PAIR = [("A.x", "B.x_other"), ("B.x", "A.x_other")]


def held(x, v, c, m, k, h):
    """The exact step of m x'' = -k (x - c) with c held: (x, v) after h, and dx/dc."""
    w = math.sqrt(k / m)
    cw, sw = math.cos(w * h), math.sin(w * h)
    return c + (x - c) * cw + v / w * sw, -(x - c) * w * sw + v * cw, 1.0 - cw


def pair_reference(k, n, coupling):
    """x_A, x_B at t_0 .. t_n: "jacobi" (each on the other's position at t_k), "gauss-seidel"
    (B on A's position at t_k+1), "implicit" (each on the other's position at t_k+1: the fixed
    point of iterative coupling, a linear 2x2 system per step)."""
    xa, va, xb, vb = X1, 0.0, X2, 0.0
    out = [(xa, xb)]
    for _ in range(n):
        if coupling == "implicit":
            ca = held(xa, va, 0.0, M1, k, H)  # x_A' = alpha_A c + beta_A
            cb = held(xb, vb, 0.0, M2, k, H)
            alpha_a, beta_a = ca[2], ca[0]
            alpha_b, beta_b = cb[2], cb[0]
            xa_new = (beta_a + alpha_a * beta_b) / (1.0 - alpha_a * alpha_b)
            xb_new = beta_b + alpha_b * xa_new
            (xa, va, _), (xb, vb, _) = held(xa, va, xb_new, M1, k, H), held(xb, vb, xa_new, M2, k, H)
        else:
            a = held(xa, va, xb, M1, k, H)
            b = held(xb, vb, a[0] if coupling == "gauss-seidel" else xa, M2, k, H)
            (xa, va), (xb, vb) = a[:2], b[:2]
        out.append((xa, xb))
    return np.array(out)


@pytest.mark.parametrize("experiment,coupling", [
    ({"algorithm": "jacobi"}, "jacobi"),
    ({}, "gauss-seidel"),
    ({"algorithm": "jacobi", "iterations": 60, "tolerance": 1e-14}, "implicit"),
    ({"iterations": 60, "tolerance": 1e-14}, "implicit"),
], ids=["jacobi", "gauss-seidel", "iterated-jacobi", "iterated-gauss-seidel"])
def test_mechanical_pair_follows_its_coupling_exactly(toys, tmp_path, experiment, coupling):
    k = 50.0
    data = scenario(toys, bodies(k), PAIR, record=["A.x", "B.x"], **experiment)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FlexrobotWarning)
        summary, cols = recorded(data, tmp_path, "pair")
    got = np.column_stack([cols["A.x"], cols["B.x"]])
    np.testing.assert_allclose(got, pair_reference(k, 100, coupling), rtol=0, atol=1e-12)
    iterations = summary["coupling"].get("iterations")
    if coupling == "implicit":
        assert iterations["steps_not_converged"] == 0 and 2 < iterations["mean"] <= iterations["largest"] < 60
    else:
        assert iterations is None


def test_iterative_coupling_resolves_a_stiff_feedthrough_loop(toys, tmp_path):
    """High loop gain, g h a = -0.75: Jacobi's two steps of delay make the loop unstable, plain
    Gauss-Seidel is explicit Euler (decay 0.25 a step against the exact 0.47), and iterating each
    step converges to implicit Euler (0.57 a step), twice as close to the exact motion, for the
    price of many repetitions a step."""
    a, b, t_end = -50.0, 25.0, 2.0
    stiff = {**LOOP, "ctrl": ("Affine", {"a": a, "b": b})}
    n = round(t_end / H)
    y_inf = -b / a
    exact = y_inf + (Y0 - y_inf) * np.exp(G * a * np.arange(n + 1) * H)
    order = ["sensor", "ctrl", "plant"]
    runs = {}
    for name, experiment in (("jacobi", {"algorithm": "jacobi"}), ("gs", {"order": order}),
                             ("gs-iterated", {"order": order, "iterations": 150, "tolerance": 1e-12}),
                             ("jacobi-iterated", {"algorithm": "jacobi", "iterations": 500, "tolerance": 1e-12})):
        data = scenario(toys, stiff, LOOP_WIRES, stop=t_end, record=["plant.y"], **experiment)
        runs[name] = recorded(data, tmp_path, name)
    y = {name: cols["plant.y"] for name, (_, cols) in runs.items()}
    implicit = [Y0]
    for _ in range(n):
        implicit.append((implicit[-1] + G * H * b) / (1.0 - G * H * a))
    assert np.abs(y["jacobi"] - y_inf)[-10:].min() > 1.0  # diverged
    np.testing.assert_allclose(y["gs-iterated"], implicit, rtol=0, atol=1e-12)
    np.testing.assert_allclose(y["jacobi-iterated"], implicit, rtol=0, atol=1e-11)
    error_gs, error_iterated = np.abs(y["gs"] - exact).max(), np.abs(y["gs-iterated"] - exact).max()
    assert error_iterated < 0.6 * error_gs
    cost = {name: runs[name][0]["coupling"]["iterations"] for name in ("gs-iterated", "jacobi-iterated")}
    assert all(c["steps_not_converged"] == 0 for c in cost.values()), cost
    assert 10 < cost["gs-iterated"]["mean"] < cost["jacobi-iterated"]["mean"]


def test_iterations_refuse_an_fmu_that_cannot_save_its_state(toys):
    comps = {"A": ("Oscillator", {}), "c": ("Copy", {})}
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenario(toys, comps, [("A.x", "c.u"), ("c.y", "A.x_other")], iterations=3))
    assert info.value.problems == ["experiment.iterations: c cannot get and set its FMU state "
                                   "(canGetAndSetFMUstate is false), which repeating a step needs"]


# ---- typed connections -----------------------------------------------------------------------

def test_integer_boolean_and_string_outputs_reach_inputs_of_their_type(toys, tmp_path):
    comps = {"src": ("Typed", {}), "dst": ("Typed", {})}
    wires = [("src.n", "dst.i"), ("src.b_seen", "dst.b"), ("src.s_seen", "dst.s")]
    data = scenario(toys, comps, wires, stop=0.05, record=["dst.i_real", "dst.b_real", "dst.s_len"])
    _, cols = recorded(data, tmp_path, "typed")
    # both state components, src stepped first: dst latches src's outputs of the same step
    steps = np.arange(1, 6)
    np.testing.assert_array_equal(cols["dst.i_real"][1:], steps)
    np.testing.assert_array_equal(cols["dst.b_real"][1:], 0.0)  # src latched its input b = false
    np.testing.assert_array_equal(cols["dst.s_len"][1:], [len(f"|{k - 1}|{k - 1}") for k in steps])


def test_a_connection_between_types_that_differ_is_refused(toys):
    comps = {"src": ("Typed", {}), "dst": ("Typed", {})}
    with pytest.raises(ScenarioError) as info:
        load_scenario(scenario(toys, comps, [("src.n", "dst.s"), ("src.i_real", "dst.i")]))
    assert info.value.problems == [
        "connections[0].to: src.n is Integer, dst.s is String: a connection joins variables of the same type",
        "connections[1].to: src.i_real is Real, dst.i is Integer: a connection joins variables of the same type"]


# ---- FMUs the master refuses -------------------------------------------------------------------

FMI1 = """<?xml version="1.0"?><fmiModelDescription fmiVersion="1.0" modelName="m" modelIdentifier="m"
 guid="{1}" numberOfContinuousStates="0" numberOfEventIndicators="0"><ModelVariables/></fmiModelDescription>"""
FMI3 = """<?xml version="1.0"?><fmiModelDescription fmiVersion="3.0" modelName="m" instantiationToken="{1}">
 <CoSimulation modelIdentifier="m"/><ModelVariables/><ModelStructure/></fmiModelDescription>"""
ME_ONLY = """<?xml version="1.0"?><fmiModelDescription fmiVersion="2.0" modelName="m" guid="{1}">
 <ModelExchange modelIdentifier="m"/><ModelVariables/><ModelStructure/></fmiModelDescription>"""


def test_an_fmu_without_a_binary_for_this_platform_is_refused(toys, tmp_path):
    windows_only = tmp_path / "Affine.fmu"
    with zipfile.ZipFile(toys["Affine"]) as src, zipfile.ZipFile(windows_only, "w") as dst:
        for item in src.infolist():
            if not item.filename.startswith("binaries/linux64/"):
                dst.writestr(item, src.read(item))
    data = {"name": "x", "experiment": {"stop_time": 1.0, "step_size": 0.1}, "components": {"a": {"fmu": str(windows_only)}}}
    with pytest.raises(ScenarioError) as info:
        load_scenario(data)
    assert info.value.problems == [f"components.a.fmu: {windows_only}: no binary for linux64 "
                                   f"(binaries/linux64/FlexrobotToyAffine.so); it has win64"]


@pytest.mark.parametrize("xml,reason", [
    (FMI1, "FMI 1.0 is not supported"),
    (FMI3, "no binary for x86_64-linux (binaries/x86_64-linux/m.so); it has none (a source-only FMU)"),
    (ME_ONLY, "a Model Exchange FMU (no Co-Simulation interface)"),
], ids=["fmi1", "fmi3-without-binary", "model-exchange"])
def test_fmus_of_other_kinds_are_refused_with_the_reason(tmp_path, xml, reason):
    path = tmp_path / "other.fmu"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("modelDescription.xml", xml)
    data = {"name": "x", "experiment": {"stop_time": 1.0, "step_size": 0.1}, "components": {"m": {"fmu": str(path)}}}
    with pytest.raises(ScenarioError) as info:
        load_scenario(data)
    assert len(info.value.problems) == 1 and info.value.problems[0].startswith("components.m.fmu: ")
    assert reason in info.value.problems[0]
