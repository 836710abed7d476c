"""The direct engine: the paper's closed loop with the sampling the co-simulation uses."""

import numpy as np

import flexrobot.plant as plant
from flexrobot.controllers import FastController, FastParams, SlowController
from flexrobot.cosim.master import Master, algorithms, coupling_report
from flexrobot.cosim.master.algorithms import Algorithm
from flexrobot.robot.paper import closed_loop, paper_system

FAST = {"Rf": 1000.0}
H = 1e-3


def hand_loop(n, jacobi=False):
    """Reference: controllers read y(t_k); Gauss-Seidel applies their torques over
    [t_k, t_k+1); Jacobi applies those of the previous step (and fast reads the previous tau_ns)."""
    slow, fast = SlowController(), FastController(FastParams(Rf=1000.0))
    integ = plant.Integrator()
    x = plant.INITIAL_STATE.copy()
    tau, _ = slow.output(0.0, x[1:4], x[11:14], x[4:8], x[14:18])
    tau_m, _ = fast.output(x, tau[0], tau[1:])
    q0 = [x[1]]
    for k in range(n):
        t = k * H
        tau_prev, tau_m_prev = tau, tau_m
        tau, _ = slow.output(t, x[1:4], x[11:14], x[4:8], x[14:18])
        slow.advance(H)
        if jacobi:
            tau_m, _ = fast.output(x, tau_prev[0], tau_prev[1:])
            x = integ.advance(x, [tau_prev[0], *tau_m_prev], H)
        else:
            tau_m, _ = fast.output(x, tau[0], tau[1:])
            x = integ.advance(x, [tau[0], *tau_m], H)
        q0.append(x[1])
    return np.array(q0)


def test_gauss_seidel_samples_like_a_digital_controller():
    r = closed_loop(0.2, H, fast=FAST, record=["plant.q_0"])
    assert r.completed
    np.testing.assert_array_equal(r.column("plant.q_0"), hand_loop(200))


def test_jacobi_delays_controller_outputs_by_one_step():
    r = closed_loop(0.2, H, fast=FAST, record=["plant.q_0"], algorithm="jacobi")
    assert r.completed
    np.testing.assert_array_equal(r.column("plant.q_0"), hand_loop(200, jacobi=True))
    assert not np.array_equal(r.column("plant.q_0"), hand_loop(200))


def test_coupling_report_states_order_and_delays():
    comps, conns = paper_system()
    gs = coupling_report(comps, conns, "gauss-seidel")
    assert gs["order"] == ["slow", "fast", "plant"]
    assert {row["delay_steps"] for row in gs["connections"]} == {0}
    jac = {row["connection"]: row["delay_steps"] for row in coupling_report(comps, conns, "jacobi")["connections"]}
    assert jac["plant.q_0 -> slow.q_0"] == 0
    assert jac["slow.tau_ns1 -> fast.tau_ns1"] == 1
    assert jac["fast.tau_m1 -> plant.tau_m1"] == 1
    assert len(conns) == 14 + 20 + 3 + 1 + 2


def test_diverging_run_stops_with_reason_and_keeps_results():
    # an LQR whose poles (-7000 1/s) a 1 kHz sampled controller cannot carry
    r = closed_loop(3.0, H, fast={"Rf": 1.0}, record=["plant.q_0", "plant.sigma_1"])
    assert not r.completed
    assert r.failed_component in ("plant", "slow", "fast")
    assert "t = " in r.stop_reason
    assert 10 < len(r.times) < 3001
    assert np.all(np.isfinite(r.array()))


class Reversed(Algorithm):
    """A new algorithm, as a newcomer adds one: Gauss-Seidel with the plant stepped first (every
    controller then reads the plant's output at t_k+1: delay -1, a lead)."""

    name = "plant-first"

    def plan(self, components, connections, order=None):
        plan = super().plan(components, connections, order)
        return type(plan)(plan.order[::-1], [])

    def delay(self, connection, components, position, plan):
        before = position[connection.src] < position[connection.dst]
        return (-1 if before else 0) if not components[connection.src].is_sampler else (0 if before else 1)

    def step(self, t, h):
        take = self.master.bus.take
        for gather, inbuf, run, _ in self.ports:
            if gather is not None:
                take(gather, out=inbuf, mode="clip")
            run(t, h)
        self.master.check(t + h)


def test_a_new_algorithm_is_a_class_and_one_line_in_the_table(monkeypatch):
    monkeypatch.setitem(algorithms.ALGORITHMS, Reversed.name, Reversed)
    comps, conns = paper_system()
    report = coupling_report(comps, conns, "plant-first")
    assert report["algorithm"] == "plant-first" and report["order"] == ["plant", "fast", "slow"]
    delays = {row["connection"]: row["delay_steps"] for row in report["connections"]}
    assert delays["plant.q_0 -> slow.q_0"] == -1 and delays["slow.tau_0 -> plant.tau_0"] == 1
    r = Master(comps, conns, algorithm="plant-first", record=["plant.q_0"]).run(0.0, 0.01, H, {})
    assert r.completed and r.steps == 10
    assert not np.array_equal(r.column("plant.q_0"), closed_loop(0.01, H, record=["plant.q_0"]).column("plant.q_0"))


def test_the_envelope_is_each_intervals_minimum_maximum_and_mean_of_every_step():
    """Of a bus value (slow.tau_0, connected) and one that is asked for (plant.E_total): the
    recorder's envelope over 10-step intervals equals what the same run recorded at every step
    gives, interval by interval (the value at t_0 for the first)."""
    refs = ["slow.tau_0", "plant.E_total"]
    comps, conns = paper_system()
    coarse = Master(comps, conns, record=["plant.q_0"], record_every=10, envelope=refs).run(0.0, 0.2, H, {})
    comps, conns = paper_system()
    fine = Master(comps, conns, record=refs).run(0.0, 0.2, H, {})
    assert coarse.completed and fine.completed and len(coarse.times) == 21
    for ref in refs:
        lo, hi, mean = (np.array(v) for v in coarse.recording.envelope[ref])
        every = fine.column(ref)
        blocks = every[1:].reshape(20, 10)
        np.testing.assert_array_equal(lo, np.r_[every[0], blocks.min(axis=1)])
        np.testing.assert_array_equal(hi, np.r_[every[0], blocks.max(axis=1)])
        np.testing.assert_allclose(mean, np.r_[every[0], blocks.mean(axis=1)], rtol=1e-14, atol=0)


def _bound(name, mid):
    """A UnitComponent set up with all its inputs and outputs bound to arrays of its own (the
    direct engine's common case), initialized: (component, its input array, its outputs)."""
    from flexrobot.cosim.components.inprocess import UnitComponent

    comp = UnitComponent(name, mid)
    comp.setup({}, 0.0, 1.0)
    unit = comp.unit
    out = np.zeros(len(unit.OUTPUTS))
    comp.bus_outputs(list(unit.OUTPUTS))
    inbuf = comp.bind(list(unit.INPUTS), list(unit.OUTPUTS), out)
    if mid == "FlexibleSpaceRobot":
        inbuf[:] = [0.5, 20.0, -10.0]
    comp.exit_initialization()
    return comp, inbuf, out


def test_a_units_stepper_steps_as_do_step_and_names_a_non_finite_input():
    import pytest

    from flexrobot.contract import ComponentError
    from flexrobot.robot.paper import PAPER_COMPONENTS

    x = plant.INITIAL_STATE.copy()
    x[[4, 14]] = 0.01, 0.2
    inputs = {"slow": [*x[1:4], *x[11:14], *x[4:8], *x[14:18]], "fast": [0.5, 1.0, -2.0, *x]}
    for name, mid in PAPER_COMPONENTS.items():
        (a, ina, outa), (b, inb, outb) = _bound(name, mid), _bound(name, mid)
        run = a.stepper()
        assert run is not None, name
        for k in range(3):
            for buf in (ina, inb):
                if name in inputs:
                    buf[:] = inputs[name]
                buf[0] += 1e-3 * k
            run(k * H, H)
            b.do_step(k * H, H)
            b.pull_outputs()  # (what the master calls without a stepper: the lazy outputs)
            assert outa.tobytes() == outb.tobytes(), name
        ina[1] = np.nan
        with pytest.raises(ComponentError) as err:
            run(3 * H, H)
        bad = a.unit.INPUTS[1]
        assert err.value.component == name and err.value.time == 3 * H
        assert f"input {bad} = nan is not finite" in str(err.value), str(err.value)
