"""The co-simulation master (cosim/master/) on toy pythonfmu FMUs with known exact answers.

The toy FMUs (tests/toy_fmus/) are built once per session, in a fresh process, and run in this
process through FMUComponent:

- Mass (state): x' = v, v' = F/m, integrated exactly over a step for the held input F.
- Spring (sampler): F = -k x, direct feedthrough.
- Integrator (state): y' = gain u, exact for the held input u.
- Stepper (state): n = n0 + steps done; latches the inputs u, v it stepped on (held_u, held_v)
  and the time and step size it was given (t_last, h_last); discards the step starting at t_fail.
- Copy (sampler): y = u, direct feedthrough.

Samplers are recognised from the model description alone (Outputs dependencies).
"""

import math

import numpy as np
import pytest
from fmpy import read_model_description

from flexrobot.cosim.master import Connection, Master, coupling_report, step_order
from flexrobot.cosim import FMUComponent

SAMPLERS = {"Spring": True, "Copy": True, "Mass": False, "Integrator": False, "Stepper": False}
ALGORITHMS = ("gauss-seidel", "jacobi")

# Oscillator x'' = -w^2 x, period 1 s, split as Mass (m) and Spring (k = m w^2).
W = 2 * math.pi
M, X0 = 2.0, 0.7
K = M * W * W
T_END = 1.3  # not a multiple of the period: position and velocity errors both count
H0 = 1e-3
HS = [H0 / 2 ** i for i in range(4)]


def make(toys, **names):
    """Components: instance name -> FMUComponent of the toy FMU named by the value."""
    return {name: FMUComponent(name, toys[toy]) for name, toy in names.items()}


def oscillator(toys):
    comps = make(toys, Mass="Mass", Spring="Spring")
    conns = [Connection("Mass", "x", "Spring", "x"), Connection("Spring", "F", "Mass", "F")]
    return comps, conns


OSC_START = {"Mass": {"m": M, "x0": X0}, "Spring": {"k": K}}


def state_error(x, v, t):
    """Norm of the state error against x0 cos(w t), velocity scaled by 1/w."""
    return math.hypot(x - X0 * math.cos(W * t), (v + X0 * W * math.sin(W * t)) / W)


def observed_orders(errors):
    return [math.log2(a / b) for a, b in zip(errors, errors[1:])]


def test_samplers_are_recognised_from_the_output_dependencies(toys):
    for toy, sampler in SAMPLERS.items():
        md = read_model_description(str(toys[toy]), validate=False)
        assert md.outputs, toy
        for unknown in md.outputs:
            assert unknown.dependencies is not None  # declared, not "depends on everything"
            assert bool(unknown.dependencies) == sampler, (toy, unknown.variable.name)
        assert FMUComponent(toy, toys[toy]).is_sampler == sampler, toy


# ---- 1. convergence order --------------------------------------------------------------------

def run_oscillator(toys, algorithm, h):
    comps, conns = oscillator(toys)
    r = Master(comps, conns, algorithm=algorithm, record=["Mass.x", "Mass.v", "Spring.F"]).run(
        0.0, T_END, h, OSC_START)
    assert r.completed, r.stop_reason
    assert r.steps == round(T_END / h) and r.times[-1] == pytest.approx(T_END, rel=1e-15, abs=0)
    return r


def zoh_recurrence(h, n, delay):
    """Mass integrating exactly over each step the force F = -k x sampled `delay` steps before the
    step's start (0: Gauss-Seidel, 1: Jacobi; before t0 the initial, consistent value)."""
    x, v = np.empty(n + 1), np.empty(n + 1)
    x[0], v[0] = X0, 0.0
    for j in range(n):
        a = -K * x[max(j - delay, 0)] / M
        x[j + 1] = x[j] + v[j] * h + 0.5 * a * h * h
        v[j + 1] = v[j] + a * h
    return x, v


def test_oscillator_converges_with_order_one_under_both_algorithms(toys):
    """x'' = -w^2 x as Mass (state) + Spring (sampler), x(t) = x0 cos(w t).

    Expected order 1 for both algorithms. Gauss-Seidel steps Spring first: it samples x(t_k)
    (delay 0), and Mass integrates exactly over [t_k, t_k+1) the force F(t_k) held constant
    (zero-order hold). The held force differs from -k x(t) by O(h) over the step, so the velocity
    takes an O(h^2) error per step and the global error at t_end is O(h). Jacobi steps Mass on the
    force Spring computed in the previous step (from x(t_k-1), delay 1): a further O(h) in the
    held input, still order 1, with a larger constant.

    The trajectories also equal, to rounding, the discrete zero-order-hold recurrence with delay
    0 (Gauss-Seidel) and 1 (Jacobi), the delays coupling_report states for Spring.F -> Mass.F.
    """
    errors = {}
    for algorithm in ALGORITHMS:
        comps, conns = oscillator(toys)
        report = {row["connection"]: row["delay_steps"]
                  for row in coupling_report(comps, conns, algorithm)["connections"]}
        delay = report["Spring.F -> Mass.F"]
        assert delay == (0 if algorithm == "gauss-seidel" else 1)
        assert report["Mass.x -> Spring.x"] == 0
        errors[algorithm] = []
        for i, h in enumerate(HS):
            r = run_oscillator(toys, algorithm, h)
            x, v = r.column("Mass.x"), r.column("Mass.v")
            errors[algorithm].append(state_error(x[-1], v[-1], r.times[-1]))
            if i == 0:
                xr, vr = zoh_recurrence(h, r.steps, delay)
                np.testing.assert_allclose(x, xr, rtol=0, atol=1e-12)
                np.testing.assert_allclose(v, vr, rtol=0, atol=1e-11)
                # the force recorded at t_k+1 is the one Spring computed in the step from t_k
                np.testing.assert_allclose(r.column("Spring.F")[1:], -K * x[:-1], rtol=1e-14, atol=1e-12)
        orders = observed_orders(errors[algorithm])
        print(f"{algorithm}: errors {errors[algorithm]}, observed orders {orders}")
        assert all(0.98 <= p <= 1.02 for p in orders), (algorithm, orders)
    # the extra one-step delay of Jacobi costs accuracy at every step size
    assert all(j > 1.5 * g for g, j in zip(errors["gauss-seidel"], errors["jacobi"]))


def test_two_state_components_show_jacobis_one_step_delay(toys):
    """x' = v and v' = -w^2 x as two Integrators, both state components (Pos < Vel by name).

    Gauss-Seidel steps Pos then Vel: Vel integrates over [t_k, t_k+1) the x that Pos has just
    produced, x(t_k+1) (coupling_report: delay -1, a lead); the scheme is symplectic Euler.
    Jacobi gives Vel x(t_k), one step later (delay 0): explicit Euler. Both have order 1; the
    recorded increments of v show which x each algorithm used.
    """
    start = {"Pos": {"gain": 1.0, "y0": X0}, "Vel": {"gain": -W * W, "y0": 0.0}}
    conns = [Connection("Pos", "y", "Vel", "u"), Connection("Vel", "y", "Pos", "u")]
    for algorithm in ALGORITHMS:
        comps = make(toys, Pos="Integrator", Vel="Integrator")
        report = coupling_report(comps, conns, algorithm)
        assert report["order"] == ["Pos", "Vel"]
        delays = {row["connection"]: row["delay_steps"] for row in report["connections"]}
        lead = delays["Pos.y -> Vel.u"]
        assert lead == (-1 if algorithm == "gauss-seidel" else 0)
        assert delays["Vel.y -> Pos.u"] == 0
        errors = []
        for i, h in enumerate(HS):
            comps = make(toys, Pos="Integrator", Vel="Integrator")
            r = Master(comps, conns, algorithm=algorithm, record=["Pos.y", "Vel.y"]).run(0.0, T_END, h, start)
            assert r.completed, r.stop_reason
            x, v = r.column("Pos.y"), r.column("Vel.y")
            errors.append(state_error(x[-1], v[-1], r.times[-1]))
            if i == 0:
                used = np.diff(v) / (-W * W * h)  # the x Vel integrated in each step
                np.testing.assert_allclose(np.diff(x) / h, v[:-1], rtol=1e-9, atol=1e-9)
                np.testing.assert_allclose(used, x[1:] if lead == -1 else x[:-1], rtol=1e-9, atol=1e-9)
                other = x[:-1] if lead == -1 else x[1:]
                assert np.max(np.abs(used - other)) > 1e-3  # the two readings are distinguishable
        orders = observed_orders(errors)
        print(f"{algorithm}: errors {errors}, observed orders {orders}")
        assert all(0.98 <= p <= 1.02 for p in orders), (algorithm, orders)


# ---- 2. the delays coupling_report states are the delays that happen ------------------------

DELAY_CONNS = [
    Connection("A", "n", "Copy", "u"),     # state -> sampler
    Connection("Copy", "y", "Copy2", "u"),  # sampler -> sampler
    Connection("Copy2", "y", "B", "u"),    # sampler -> state
    Connection("A", "n", "B", "v"),        # state -> state, source stepped first
    Connection("B", "n", "A", "u"),        # state -> state, source stepped last
    Connection("Copy", "y", "A", "v"),     # sampler -> state
]
N0 = {"A": 10.0, "B": 1000.0}


def delay_run(toys, algorithm, n_steps=40, h=0.1):
    comps = make(toys, A="Stepper", B="Stepper", Copy="Copy", Copy2="Copy")
    record = ["A.n", "A.held_u", "A.held_v", "B.n", "B.held_u", "B.held_v", "Copy.y", "Copy2.y"]
    report = coupling_report(comps, DELAY_CONNS, algorithm)
    master = Master(comps, DELAY_CONNS, algorithm=algorithm, record=record)
    assert report["order"] == master.order == step_order(comps, DELAY_CONNS)
    r = master.run(0.0, n_steps * h, h, {name: {"n0": n0} for name, n0 in N0.items()})
    assert r.completed, r.stop_reason
    assert r.steps == n_steps and len(r.times) == n_steps + 1
    return comps, report, r


@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_reported_delays_are_the_delays_that_happen(toys, algorithm):
    """Each destination records the value it used in the step from t_k (Copy: its output y = u,
    read after the step, row k+1; Stepper: held_<input>, row k+1). The report's delay d says that
    value is the source's output at t_k - d h: for a state source its output at t_j (row j), for
    a sampler the output computed in its step from t_j (row j+1; before t0: its initialization
    output, row 0). All values are step counts, so every delay error shows."""
    comps, report, r = delay_run(toys, algorithm)
    n = r.steps
    expected = {"gauss-seidel": [0, 0, 0, -1, 0, 0], "jacobi": [0, 1, 1, 0, 0, 1]}[algorithm]
    assert report["order"] == ["Copy", "Copy2", "A", "B"]  # samplers topologically, then states
    assert [row["delay_steps"] for row in report["connections"]] == expected
    assert [row["connection"] for row in report["connections"]] == [str(c) for c in DELAY_CONNS]
    for name, n0 in N0.items():  # the state sources count exactly
        assert list(r.column(f"{name}.n")) == [n0 + j for j in range(n + 1)]

    def used(c, k):
        col = f"{c.dst}.y" if comps[c.dst].is_sampler else f"{c.dst}.held_{c.input}"
        return r.column(col)[k + 1]

    def produced(c, j):
        col = r.column(f"{c.src}.{c.output}")
        i = max(j + 1, 0) if comps[c.src].is_sampler else j
        assert 0 <= i <= n
        return col[i]

    for c, row in zip(DELAY_CONNS, report["connections"]):
        d = row["delay_steps"]
        got = [used(c, k) for k in range(n)]
        assert got == [produced(c, k - d) for k in range(n)], (algorithm, str(c), d)
        inner = range(2, n - 2)
        for wrong in (d - 1, d + 1):  # the check tells neighbouring delays apart
            assert [got[k] for k in inner] != [produced(c, k - wrong) for k in inner]
    # end to end: B.u = A.n through Copy and Copy2, d_total steps late (Jacobi: 2, clamped at t0)
    lag = {"gauss-seidel": 0, "jacobi": 2}[algorithm]
    assert list(r.column("B.held_u")[1:]) == [N0["A"] + max(k - lag, 0) for k in range(n)]


def test_recording_every_few_steps_records_the_same_values(toys):
    """record_every = 3 records rows 0, 3, 6, ... of the run that records every step."""
    for algorithm in ALGORITHMS:
        _, _, full = delay_run(toys, algorithm)
        comps = make(toys, A="Stepper", B="Stepper", Copy="Copy", Copy2="Copy")
        sparse = Master(comps, DELAY_CONNS, algorithm=algorithm, record=full.columns, record_every=3).run(
            0.0, 4.0, 0.1, {name: {"n0": n0} for name, n0 in N0.items()})
        assert sparse.completed, sparse.stop_reason
        assert sparse.steps == full.steps
        assert np.array_equal(sparse.array(), full.array()[::3])
        np.testing.assert_allclose(sparse.times, full.times[::3], rtol=1e-15, atol=0)


# ---- 3. time is an integer step counter -----------------------------------------------------

def test_communication_points_are_t0_plus_k_h_over_1e5_steps(toys):
    t0, h, n = 0.1, 1e-5, 100_000
    t_end = t0 + 1.0
    comps = make(toys, Clock="Stepper")
    r = Master(comps, [], record=["Clock.t_last", "Clock.h_last", "Clock.n"]).run(t0, t_end, h, {})
    assert r.completed and r.stop_reason == "reached stop time"
    assert r.steps == n and len(r.times) == n + 1
    assert r.times[0] == t0 and r.times[-1] == t_end and r.t_end == t_end
    k = np.arange(n)
    exact = t0 + k * h
    received = r.column("Clock.t_last")[1:]
    assert np.max(np.abs(received - exact) / exact) <= 1e-15
    assert abs(received[-1] - (t_end - h)) <= 1e-15 * t_end
    assert np.all(r.column("Clock.h_last")[1:] == h)
    assert np.array_equal(r.column("Clock.n"), np.arange(n + 1, dtype=float))
    np.testing.assert_allclose(r.times, t0 + np.arange(n + 1) * h, rtol=1e-15, atol=0)
    # the tolerance is tight enough to catch a master that accumulates t += h
    naive = np.cumsum(np.concatenate([[t0], np.full(n - 1, h)]))
    assert np.max(np.abs(naive - exact) / exact) > 1e-15


# ---- 4. a discarded step stops the run and keeps what was recorded ---------------------------

@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_discard_stops_the_run_and_keeps_the_rows(toys, algorithm):
    h, t_fail = 0.01, 0.37
    k_fail = round(t_fail / h)
    comps = make(toys, Breaker="Stepper", Copy="Copy", Other="Stepper")
    conns = [Connection("Breaker", "n", "Copy", "u"), Connection("Copy", "y", "Other", "u")]
    record = ["Breaker.n", "Copy.y", "Other.n", "Other.held_u"]
    r = Master(comps, conns, algorithm=algorithm, record=record).run(0.0, 1.0, h, {"Breaker": {"t_fail": t_fail}})
    assert r.completed is False
    assert r.failed_component == "Breaker"
    assert r.stop_reason.startswith(f"Breaker at t = {t_fail:.6g} s:")
    assert "discard" in r.stop_reason and "discard requested at t = " in r.stop_reason
    assert r.steps == k_fail and r.t_end == pytest.approx(k_fail * h, rel=1e-15)
    assert len(r.times) == len(r.rows) == k_fail + 1
    np.testing.assert_allclose(r.times, np.arange(k_fail + 1) * h, rtol=1e-15, atol=0)
    a = r.array()
    assert a.shape == (k_fail + 1, len(record))
    # the rows before the failure, with their values: counts, and Copy.y -> Other.u with its delay
    assert list(a[:, 0]) == list(range(k_fail + 1)) == list(a[:, 2])
    assert list(a[1:, 1]) == list(range(k_fail))
    delay = coupling_report(comps, conns, algorithm)["connections"][1]["delay_steps"]
    assert delay == (0 if algorithm == "gauss-seidel" else 1)
    assert list(a[1:, 3]) == [max(k - delay, 0) for k in range(k_fail)]
    # every instance was terminated and freed
    assert all(c.fmu is None for c in comps.values())


# ---- 5. initialization ------------------------------------------------------------------------

@pytest.mark.parametrize("algorithm", ALGORITHMS)
def test_inputs_are_consistent_at_the_start_time(toys, algorithm):
    """Row 0 holds the outputs after initialization: Spring's F is computed from Mass's initial x
    (its start value, not the input's own start 0), and the sampler chain A -> Copy -> Copy2 has
    passed A's initial count through both. The first step uses those values under both
    algorithms (Jacobi's delayed input in the first step is the consistent initial one)."""
    h = 1e-2
    comps, conns = oscillator(toys)
    r = Master(comps, conns, algorithm=algorithm, record=["Mass.x", "Mass.v", "Spring.F"]).run(
        0.0, 10 * h, h, OSC_START)
    assert r.completed, r.stop_reason
    assert r.times[0] == 0.0
    x0, v0, f0 = r.array()[0]
    assert (x0, v0) == (X0, 0.0)
    assert f0 == pytest.approx(-K * X0, rel=1e-15)
    x1, v1, _ = r.array()[1]
    assert x1 == pytest.approx(X0 + 0.5 * (-K * X0 / M) * h * h, rel=1e-15)
    assert v1 == pytest.approx(-K * X0 / M * h, rel=1e-15)

    _, _, d = delay_run(toys, algorithm, n_steps=3)
    first = dict(zip(d.columns, d.array()[0]))
    assert first["Copy.y"] == first["Copy2.y"] == first["A.n"] == N0["A"]
    assert first["B.n"] == N0["B"]
    # the first step of B used A's initial count through the sampler chain under both algorithms
    assert d.column("B.held_u")[1] == N0["A"]


def test_a_flexrobot_slave_alive_elsewhere_is_not_taken_for_another_fmu(toys):
    """The native loader in front of an FMU takes, for its fast calls, the flexrobot slave that
    pythonfmu created during that instantiation only: one created earlier on this thread (by
    pythonfmu's builder, say) and still alive is not another FMU's slave."""
    from flexrobot.fmus.adapter import UnitSlave
    from flexrobot.plant.plantunit import PlantUnit

    class Elsewhere(UnitSlave):
        UNIT = PlantUnit

    alive = Elsewhere(instance_name="elsewhere")
    h = 1e-2
    r = run_oscillator(toys, "gauss-seidel", h)
    assert r.completed, r.stop_reason
    x1, v1, _ = r.array()[1]
    assert x1 == pytest.approx(X0 + 0.5 * (-K * X0 / M) * h * h, rel=1e-15)
    assert v1 == pytest.approx(-K * X0 / M * h, rel=1e-15)
    assert alive.unit.time == 0.0  # nothing reached it


class _Python:
    """A component written in Python (the master's Component protocol): one Real input u, one
    Real output y = u + 1 after each step; bind returns what ``inbuf`` makes of its buffer."""

    is_sampler, can_get_state = False, False

    def __init__(self, name, inbuf=np.zeros):
        from flexrobot.contract import VarInfo

        self.name, self._make = name, inbuf
        self.variables = {"u": VarInfo("u", "input", start=0.0), "y": VarInfo("y", "output", start=0.0)}

    def setup(self, start_values, t0, t_end):
        pass

    def bind(self, inputs, outputs, out):
        self.out, self.inbuf = out, self._make(len(inputs))
        return self.inbuf

    def push_inputs(self):
        pass

    def pull_outputs(self):
        pass

    def exit_initialization(self):
        pass

    def do_step(self, t, h):
        self.out[:] = (self.inbuf[0] if len(self.inbuf) else 0.0) + 1.0

    def get(self, names):
        return [float(self.out[0])]

    def terminate(self):
        pass


def _read_only(n):
    a = np.zeros(n)
    a.flags.writeable = False
    return a


def test_a_python_component_is_fed_its_inputs_and_a_wrong_input_buffer_is_named():
    conns = [Connection("a", "y", "b", "u"), Connection("b", "y", "a", "u")]
    ok = Master({"a": _Python("a"), "b": _Python("b")}, conns, order=["a", "b"], record=["b.y"])
    r = ok.run(0.0, 0.003, 1e-3, {})
    assert r.completed, r.stop_reason
    assert [row[0] for row in r.rows] == [0.0, 2.0, 4.0, 6.0]  # b: a's y (b's last + 1) + 1
    # (the master's compiled gather fills the array the component gave it)
    for wrong in (lambda n: [0.0] * n, lambda n: np.zeros(n, dtype=np.float32), _read_only):
        r = Master({"a": _Python("a"), "b": _Python("b", wrong)}, conns, order=["a", "b"]).run(0.0, 0.003, 1e-3, {})
        assert not r.completed
        assert "component b: bind must return a writable, contiguous float64 array of 1 values" in r.stop_reason
