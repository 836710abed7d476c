"""The fixed-step master algorithm, common to every engine.

Phases, in order (libcosim's algorithm contract): ``setup`` (instantiate, start values),
``initialize`` (components in initialization order, each one's inputs set from the outputs it is
connected to before it leaves initialization), ``step`` (t_k = t_0 + k h, k an integer; each
component's inputs are set from the current outputs just before its step), and ``terminate``. The algorithm does not record; an observer does.

Ordering. A component whose outputs depend on its inputs within a step (direct feedthrough: our
controllers) is a *sampler*; one whose outputs depend only on its state (the plant) is a *state*
component. Gauss-Seidel steps the samplers first, in topological order of the connections
between them, then the state components; each reads its inputs just before its step. So a
controller reads the plant output at t_k and the plant integrates over [t_k, t_k+1) the torque
computed from it. Jacobi steps every component on the outputs of the previous step.

Delay of a connection, in steps, as :func:`coupling_report` states it: the value a destination
uses in the step from t_k is the source's output at t_k - delay h. A state source always gives its
output at t_k (delay 0) as long as it steps after the destination; a sampler's output is computed
at the time of its own step, so it has delay 0 when it steps before the destination and 1 when
after (always 1 under Jacobi).
"""

from __future__ import annotations

import math
import time as _time
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np


class CosimError(Exception):
    """Base of the master's errors."""


class ComponentError(CosimError):
    """A component failed: the message names it and the time."""

    def __init__(self, component: str, t: float, reason: str):
        super().__init__(f"{component} at t = {t:.6g} s: {reason}")
        self.component, self.time, self.reason = component, t, reason


@dataclass(frozen=True)
class VarInfo:
    name: str
    causality: str  #: "input", "output", "parameter", or other FMI causalities
    type: str = "Real"
    unit: str = ""
    depends_on_inputs: bool = False
    variability: str = ""  #: FMI variability ("fixed", "tunable", "continuous", ...)


class Component(Protocol):
    """What the algorithm needs of a component (an in-process unit or an FMU)."""

    name: str
    variables: dict  #: name -> VarInfo

    def setup(self, start_values: dict, t0: float, t_end: float) -> None: ...
    def exit_initialization(self) -> None: ...
    def set_inputs(self, names: list, values: list) -> None: ...
    def get_outputs(self, names: list) -> list: ...
    def do_step(self, t: float, h: float) -> None: ...
    def terminate(self) -> None: ...

    @property
    def is_sampler(self) -> bool: ...


@dataclass(frozen=True)
class Connection:
    src: str  #: component
    output: str
    dst: str
    input: str

    def __str__(self):
        return f"{self.src}.{self.output} -> {self.dst}.{self.input}"


def connect_by_name(components: dict, pairs) -> list[Connection]:
    """For each (src, dst) pair, connect every output of src to the same-named input of dst."""
    out = []
    for src, dst in pairs:
        inputs = {n for n, v in components[dst].variables.items() if v.causality == "input"}
        for name, v in components[src].variables.items():
            if v.causality == "output" and name in inputs:
                out.append(Connection(src, name, dst, name))
    return out


def step_order(components: dict, connections: list[Connection]) -> list[str]:
    """Gauss-Seidel order: samplers in topological order of their mutual connections (by name
    where free), then the state components. A feedthrough loop among samplers is an error."""
    samplers = [n for n, c in components.items() if c.is_sampler]
    edges = {n: set() for n in samplers}
    for c in connections:
        if c.src in edges and c.dst in edges and c.src != c.dst:
            edges[c.dst].add(c.src)
    order, done = [], set()
    while len(order) < len(samplers):
        ready = sorted(n for n in samplers if n not in done and edges[n] <= done)
        if not ready:
            loop = sorted(n for n in samplers if n not in done)
            raise CosimError(f"algebraic loop between components with direct feedthrough: {', '.join(loop)}")
        order.append(ready[0])
        done.add(ready[0])
    return order + sorted(n for n, c in components.items() if not c.is_sampler)


def initialization_order(components: dict, connections: list[Connection]) -> list[str]:
    """State components first (their outputs follow from their start values), then the samplers."""
    gs = step_order(components, connections)
    return [n for n in gs if not components[n].is_sampler] + [n for n in gs if components[n].is_sampler]


def coupling_report(components: dict, connections: list[Connection], algorithm: str) -> dict:
    order = step_order(components, connections)
    pos = {n: i for i, n in enumerate(order)}
    rows = []
    for c in connections:
        sampler = components[c.src].is_sampler
        before = pos[c.src] < pos[c.dst]
        if algorithm == "jacobi":
            delay = 1 if sampler else 0
        elif sampler:
            delay = 0 if before else 1
        else:
            delay = -1 if before else 0  # a state source stepped first gives t_k+1 (a lead)
        rows.append({"connection": str(c), "delay_steps": delay})
    return {"algorithm": algorithm, "order": order, "connections": rows}


@dataclass
class RunResult:
    columns: list[str]
    times: list[float] = field(default_factory=list)
    rows: list[list[float]] = field(default_factory=list)
    completed: bool = False
    stop_reason: str = ""
    failed_component: str | None = None
    t_end: float = 0.0
    steps: int = 0
    wall_time_s: float = 0.0

    def array(self) -> np.ndarray:
        return np.asarray(self.rows, dtype=float).reshape(len(self.rows), len(self.columns))

    def column(self, name: str) -> np.ndarray:
        return self.array()[:, self.columns.index(name)]


INITIALIZATIONS = ("sequential", "simultaneous")


class Master:
    """Fixed-step co-simulation of ``components`` (name -> Component) over ``connections``.

    ``record``: "<component>.<variable>" names to record every ``record_every`` steps.
    ``events``: (step index, component, variable, value) applied just before that step.
    ``initialization``: ``"sequential"`` (default): components leave initialization mode one by
    one in initialization order, each with its inputs set from the outputs of those already
    initialized, so the values at t0 are consistent. ``"simultaneous"``: what libcosim's and ecos'
    fixed-step masters do: while every component is in initialization mode, outputs are read and
    copied to the connected inputs, as many rounds as there are components; then all leave
    initialization on those inputs, and their outputs after it reach the inputs only before the
    first step. Components whose outputs are valid in initialization mode (ours are) reach the
    same values at t0 either way; others may start from different values (docs/other-tools.md).
    """

    def __init__(self, components: dict, connections: list[Connection], *, algorithm="gauss-seidel",
                 record=(), record_every=1, events=(), progress=None, initialization="sequential"):
        if algorithm not in ("gauss-seidel", "jacobi"):
            raise CosimError(f"unknown algorithm {algorithm!r} (gauss-seidel or jacobi)")
        if initialization not in INITIALIZATIONS:
            raise CosimError(f"unknown initialization {initialization!r} ({' or '.join(INITIALIZATIONS)})")
        self.components, self.connections = components, list(connections)
        self.algorithm = algorithm
        self.initialization = initialization
        self.order = step_order(components, self.connections)
        self.init_order = initialization_order(components, self.connections)
        self.record = list(record)
        self.record_every = max(1, int(record_every))
        self.events = sorted(events, key=lambda e: e[0])
        self.progress = progress
        # Per component: the outputs read after every step (connected) and those read only when a
        # row is recorded, and its inputs as (source, position in the source's output list).
        needed = {n: [] for n in components}
        for c in self.connections:
            if c.output not in needed[c.src]:
                needed[c.src].append(c.output)
        self.read = {n: list(v) for n, v in needed.items()}
        for r in self.record:
            comp, var = r.split(".", 1)
            if var not in needed[comp]:
                needed[comp].append(var)
        self.read_all = needed
        self.inputs = {n: ([], []) for n in components}  # names, [(src, index)]
        for c in self.connections:
            names, srcs = self.inputs[c.dst]
            names.append(c.input)
            srcs.append((c.src, needed[c.src].index(c.output)))
        self._rec_index = [(r.split(".", 1)[0], needed[r.split(".", 1)[0]].index(r.split(".", 1)[1]))
                           for r in self.record]

    def _exchange(self, name, outs, t, partial=False):
        names, srcs = self.inputs[name]
        if partial:  # initialization: only the sources already initialized
            pairs = [(n, outs[s][i]) for n, (s, i) in zip(names, srcs) if s in outs]
            names, values = [p[0] for p in pairs], [p[1] for p in pairs]
        else:
            values = [outs[s][i] for s, i in srcs]
        if names:
            self.components[name].set_inputs(names, values)

    def _read(self, name, outs, t, all_=True):
        """Read the component's outputs into outs[name]: all of them on recording steps, else the
        connected ones (a prefix of the full list, so positions stay valid)."""
        names = self.read_all[name] if all_ else self.read[name]
        if not names:
            outs[name] = []
            return
        values = self.components[name].get_outputs(names)
        if not math.isfinite(math.fsum(values)):  # one test for all; find the culprit if any
            for v, var in zip(values, names):
                if not math.isfinite(v):
                    raise ComponentError(name, t, f"output {var} = {v!r} is not finite")
        outs[name] = values

    def _snapshot(self, result, outs, t):
        result.times.append(t)
        result.rows.append([outs[c][i] for c, i in self._rec_index])

    def run(self, t0: float, t_end: float, h: float, start_values: dict) -> RunResult:
        n_steps = int(round((t_end - t0) / h))
        result = RunResult(columns=list(self.record), t_end=t0)
        wall = _time.perf_counter()
        outs: dict = {}
        t = t0
        phase = "setup"
        try:
            for name in self.init_order:
                self.components[name].setup(start_values.get(name, {}), t0, t_end)
            phase = "initialization"
            if self.initialization == "simultaneous":
                for name in self.init_order:
                    self._read(name, outs, t0)
                for _ in range(len(self.components)):
                    for name in self.init_order:
                        self._exchange(name, outs, t0)
                    for name in self.init_order:
                        self._read(name, outs, t0)
                for name in self.init_order:
                    self._exchange(name, outs, t0)
                    self.components[name].exit_initialization()
                for name in self.init_order:
                    self._read(name, outs, t0)
            else:
                for name in self.init_order:
                    self._exchange(name, outs, t0, partial=True)
                    self.components[name].exit_initialization()
                    self._read(name, outs, t0)
            self._snapshot(result, outs, t0)
            phase = "step"
            events, ev = self.events, 0
            comps, order, jacobi = self.components, self.order, self.algorithm == "jacobi"
            for k in range(n_steps):
                t = t0 + k * h
                while ev < len(events) and events[ev][0] <= k:
                    _, comp, var, value = events[ev]
                    comps[comp].set_inputs([var], [value])
                    ev += 1
                rec = (k + 1) % self.record_every == 0
                if jacobi:
                    for name in order:
                        self._exchange(name, outs, t)
                    for name in order:
                        comps[name].do_step(t, h)
                    for name in order:
                        self._read(name, outs, t + h, rec)
                else:
                    for name in order:
                        self._exchange(name, outs, t)
                        comps[name].do_step(t, h)
                        self._read(name, outs, t + h, rec)
                result.steps = k + 1
                result.t_end = t0 + (k + 1) * h
                if rec:
                    self._snapshot(result, outs, result.t_end)
                if self.progress is not None:
                    self.progress(k + 1, n_steps)
            result.completed = True
            result.stop_reason = "reached stop time"
        except ComponentError as exc:
            result.stop_reason = str(exc)
            result.failed_component = exc.component
        except CosimError as exc:
            result.stop_reason = f"{phase}: {exc}"
        finally:
            for comp in self.components.values():
                try:
                    comp.terminate()
                except Exception:  # noqa: BLE001 - a failed component must not hide the result
                    pass
            result.wall_time_s = _time.perf_counter() - wall
        return result
