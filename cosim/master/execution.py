"""The fixed-step master, common to every engine and algorithm (libcosim's execution).

Phases, in order: ``setup`` (instantiate, start values, enter initialization), ``initialize``
(see below), ``step`` (t_k = t_0 + k h, k an integer) and ``terminate``. The master sequences
these phases and wires the components to its bus; how a macro step runs, in which order, and the
delay each connection sees are its algorithm's (:mod:`.algorithms`: Gauss-Seidel, Jacobi,
iterated). Recording, events and progress are observers (:mod:`.observers`).

Exchange. Every connected output of a numeric type (Real, Integer, Boolean, Enumeration), and
every output an observer reads after every step (an envelope's: *watched*), has a slot in one
float64 array, the *bus*; each component writes those outputs into its part of the bus
(``pull_outputs``) and has its connected inputs gathered from it (``push_inputs``). A component
with a ``bus_outputs(current)`` method (an in-process unit, which keeps all its outputs in one
array) can ask for a part of the bus for all of them; its inputs are gathered in the order it
declares them: it can then compute straight into the bus and read straight from it. A
component's ``stepper()`` may make a step one call (see Component).
String connections are copied one by one. After every step the bus is checked for non-finite
values; the first component in the order with one is the one that failed.

Initialization. ``"sequential"`` (default): components leave initialization mode one by one in
initialization order, each with its inputs set from the outputs of those already initialized, so
the values at t0 are consistent. ``"simultaneous"``: what libcosim's and ecos' fixed-step masters
do: while every component is in initialization mode, outputs are read and copied to the
connected inputs, as many rounds as there are components; then all leave initialization on those
inputs, and their outputs after it reach the inputs only before the first step. Components whose
outputs are valid in initialization mode (ours are) reach the same values at t0 either way.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from ...contract import ComponentError, CosimError, FlexrobotWarning
from .algorithms import DEFAULT, Algorithm, make_algorithm
from .coupling import Connection, initialization_order
from .observers import Events, Observer, Progress, RealTime, Recorder, Recording

INITIALIZATIONS = ("sequential", "simultaneous")
NUMERIC = ("Real", "Integer", "Boolean", "Enumeration")


class Component(Protocol):
    """What the master needs of a component (an in-process unit, an FMU, or a kind of your own)."""

    name: str
    variables: dict  #: name -> VarInfo
    is_sampler: bool  #: some output depends on an input within a step

    def setup(self, start_values: dict, t0: float, t_end: float) -> None: ...
    def bind(self, inputs: list, outputs: list, out: np.ndarray) -> np.ndarray:
        """Fix the connected (numeric) inputs and outputs; ``pull_outputs`` writes the outputs
        into ``out``; returns the array the master fills before each ``push_inputs`` (float64,
        contiguous, one value per input)."""
    def push_inputs(self) -> None: ...
    def pull_outputs(self) -> None: ...
    def exit_initialization(self) -> None: ...
    def do_step(self, t: float, h: float) -> None: ...
    def get(self, names: list) -> list: ...
    # optional: get(names) as a function of no arguments, prepared once (the recorder's)
    def reader(self, names: list): ...
    # optional: push_inputs, do_step and pull_outputs of a step in one callable (t, h), or None
    # (asked once, after initialization)
    def stepper(self): ...
    def set(self, names: list, values: list) -> None: ...
    def terminate(self) -> None: ...
    # for iterative coupling only:
    can_get_state: bool
    def get_state(self): ...
    def set_state(self, state) -> None: ...
    def free_state(self, state) -> None: ...


@dataclass
class RunResult:
    completed: bool = False
    stop_reason: str = ""
    failed_component: str | None = None
    t_end: float = 0.0
    steps: int = 0
    wall_time_s: float = 0.0
    recording: Recording | None = None  #: what the master's own Recorder kept (``record=``)
    iterations: dict | None = None  #: iterative coupling: repetitions per step, convergence
    real_time: dict | None = None  #: paced runs: the factor, the late steps, the largest lag (s)

    @property
    def columns(self) -> list[str]:
        return self.recording.columns if self.recording else []

    @property
    def times(self) -> list[float]:
        return self.recording.times if self.recording else []

    @property
    def rows(self) -> list[list[float]]:
        return self.recording.rows if self.recording else []

    def array(self) -> np.ndarray:
        return self.recording.array() if self.recording else np.zeros((0, 0))

    def column(self, name: str) -> np.ndarray:
        return self.recording.column(name)


@dataclass
class _Port:
    """One component's place in the exchange."""

    name: str
    comp: object
    gather: np.ndarray | None  #: bus positions of its connected inputs, in bind order
    inbuf: np.ndarray | None  #: what bind returned: filled from the bus before push_inputs
    out: slice  #: its outputs' part of the bus
    outputs: list  #: the names of those outputs
    sources: list  #: (input position, bus position, source component) for partial gathers
    strings: list  #: its String input connections, copied one by one


def _gatherable(inbuf, n: int) -> bool:
    """Whether the master's compiled gather can fill inbuf with n values."""
    return (isinstance(inbuf, np.ndarray) and inbuf.dtype == np.float64 and inbuf.shape == (n,)
            and inbuf.flags.c_contiguous and inbuf.flags.writeable)


def _stepper(port: _Port):
    """(t, h) -> None: set the component's gathered inputs (if it has connected inputs), step it,
    write its outputs into the bus: its own stepper where it has one, else its three calls."""
    comp = port.comp
    run = comp.stepper() if hasattr(comp, "stepper") else None
    if run is not None:
        return run
    push, step, pull = comp.push_inputs, comp.do_step, comp.pull_outputs
    if port.gather is None:
        def run(t, h):
            step(t, h)
            pull()
    else:
        def run(t, h):
            push()
            step(t, h)
            pull()
    return run


class Master:
    """Fixed-step co-simulation of ``components`` (name -> Component) over ``connections``.

    ``algorithm``: a name of :data:`.algorithms.ALGORITHMS` or an :class:`.algorithms.Algorithm`;
    ``order``: the order the components step in (default: :func:`.coupling.plan_order`);
    ``iterations``, ``tolerance``: iterative coupling (:class:`.algorithms.Iterated`).
    ``observers``: :class:`.observers.Observer` instances. Shorthands for the usual observers:
    ``record`` (names "<component>.<variable>", every ``record_every`` steps; the result's
    ``recording``, with the minimum, maximum and mean over each interval of the ``envelope``
    ones), ``events`` ((step index, component, variable, value)), ``progress`` (a callback) and
    ``real_time`` (a factor > 0: the steps paced with the wall clock).
    """

    def __init__(self, components: dict, connections: list[Connection], *,
                 algorithm: str | Algorithm = DEFAULT, order=None, initialization=INITIALIZATIONS[0],
                 iterations=1, tolerance=1e-8, observers=(), record=(), record_every=1, envelope=(),
                 events=(), progress=None, real_time=0.0):
        self.algorithm = make_algorithm(algorithm, iterations, tolerance)
        if initialization not in INITIALIZATIONS:
            raise CosimError(f"unknown initialization {initialization!r} ({' or '.join(INITIALIZATIONS)})")
        self.algorithm.check(components)
        self.components, self.connections = components, list(connections)
        self.initialization = initialization
        self.plan = self.algorithm.plan(components, self.connections, order)
        self.order = self.plan.order
        for text in self.algorithm.warnings(self.plan, order):
            warnings.warn(text, FlexrobotWarning, stacklevel=2)
        self.init_order = initialization_order(components, self.connections, self.order)
        self.observers: list[Observer] = list(observers)
        self.recorder = Recorder(record, record_every, envelope) if record or envelope else None
        #: outputs an observer reads after every step (an envelope's): kept in the bus as the
        #: connected ones are, so they arrive with the step's outputs (for an FMU in the same call)
        self._watched = [tuple(ref.split(".", 1)) for ref in envelope]
        extra = [self.recorder] if self.recorder else []
        extra += [Events(events)] if events else []
        extra += [Progress(progress)] if progress is not None else []
        extra += [RealTime(real_time)] if real_time else []
        self.observers += extra
        self.n_steps = 0

    # ---- values, for observers -----------------------------------------------------------------
    def get(self, component: str, names: list) -> list:
        return self.components[component].get(names)

    def set(self, component: str, names: list, values: list) -> None:
        self.components[component].set(names, values)

    def reader(self, component: str, names: list):
        """A function of no arguments that returns the values of ``names`` now, each call: the
        component's own reader where it has one (prepared once: the recorder's)."""
        comp = self.components[component]
        if hasattr(comp, "reader"):
            return comp.reader(names)
        return lambda: comp.get(names)

    def bus_slot(self, component: str, variable: str) -> int | None:
        """Where a connected or watched output's value is in ``bus``, current after every step
        (wired runs only), or None for any other variable."""
        return self._slot.get((component, variable)) if (component, variable) in self._current else None

    # ---- wiring ----------------------------------------------------------------------------------
    def _wire(self) -> None:
        """Bind every component to its part of the bus (after setup: components know their
        variables' types and may allocate buffers)."""
        from . import kernels  # (numba: only once a run is wired)

        comps = self.components
        numeric = [c for c in self.connections if comps[c.src].variables[c.output].type in NUMERIC]
        self._strings = [c for c in self.connections if c not in numeric]
        outputs = {n: [] for n in comps}
        watched = [(n, o) for n, o in self._watched
                   if comps[n].variables[o].causality == "output" and comps[n].variables[o].type in NUMERIC]
        for n, o in [(c.src, c.output) for c in numeric] + watched:
            if o not in outputs[n]:
                outputs[n].append(o)
        self._current = {(n, o) for n in comps for o in outputs[n]}
        for n, comp in comps.items():
            # a component that keeps all its outputs in one array (an in-process unit) gets a
            # part of the bus for all of them, and writes them there itself
            every = comp.bus_outputs(outputs[n]) if hasattr(comp, "bus_outputs") else None
            if every:
                outputs[n] = list(every)
        offsets, total = {}, 0
        for n in comps:
            offsets[n] = total
            total += len(outputs[n])
        self.bus = np.zeros(total)
        #: the step loop's compiled helpers: all_finite(bus), gather(bus, positions, inbuf)
        self.all_finite, self.gather = kernels.all_finite(), kernels.gather()
        self._slot = {(n, o): offsets[n] + i for n in comps for i, o in enumerate(outputs[n])}
        self._ports = {}
        for n, comp in comps.items():
            # gathered in the order the component declares its inputs: an in-process unit then
            # takes the bus values straight into its input array
            rank = {name: i for i, name in enumerate(comp.variables)}
            ins = sorted((c for c in numeric if c.dst == n), key=lambda c: rank[c.input])
            out = slice(offsets[n], offsets[n] + len(outputs[n]))
            inbuf = comp.bind([c.input for c in ins], outputs[n], self.bus[out])
            if ins and not _gatherable(inbuf, len(ins)):
                raise CosimError(f"component {n}: bind must return a writable, contiguous float64 "
                                 f"array of {len(ins)} values (its connected inputs), not {inbuf!r}")
            gather = np.array([self._slot[(c.src, c.output)] for c in ins], dtype=np.intp) if ins else None
            sources = [(i, self._slot[(c.src, c.output)], c.src) for i, c in enumerate(ins)]
            strings = [c for c in self._strings if c.dst == n]
            self._ports[n] = _Port(n, comp, gather, inbuf, out, outputs[n], sources, strings)
        self._sequence = [self._ports[n] for n in self.order]

    def _bind_steps(self) -> None:
        """The algorithm's view of each component, in order, for the steps (after initialization:
        a component's stepper may be made for its initialized state): no lookups per step."""
        self.algorithm.bind(self, [(p.gather, p.inbuf, _stepper(p), p.strings) for p in self._sequence])

    def _push(self, port: _Port, done=None) -> None:
        """Gather a component's inputs from the bus (only those whose source is in ``done``, if
        given: initialization) and set them."""
        if port.gather is not None:
            if done is None:
                self.gather(self.bus, port.gather, port.inbuf)
            else:
                for i, slot, src in port.sources:
                    if src in done:
                        port.inbuf[i] = self.bus[slot]
            port.comp.push_inputs()
        self.copy_strings(port.strings, done)

    def check(self, t: float, ports=None) -> None:
        """ComponentError for the first component (in order) with a non-finite output."""
        bus = self.bus
        if self.all_finite(bus):  # one test for all (a sum that overflows: a closer look)
            return
        for port in ports or self._sequence:
            part = bus[port.out]
            if not np.all(np.isfinite(part)):
                i = int(np.flatnonzero(~np.isfinite(part))[0])
                raise ComponentError(port.name, t, f"output {port.outputs[i]} = {float(part[i])!r} is not finite")

    # ---- phases ----------------------------------------------------------------------------------
    def _initialize(self, t0: float) -> None:
        ports = [self._ports[n] for n in self.init_order]
        if self.initialization == "simultaneous":
            for port in ports:
                port.comp.pull_outputs()
            for _ in range(len(ports)):
                for port in ports:
                    self._push(port)
                for port in ports:
                    port.comp.pull_outputs()
            for port in ports:
                self._push(port)
                port.comp.exit_initialization()
            for port in ports:
                port.comp.pull_outputs()
        else:
            done = set()
            for port in ports:
                self._push(port, done)
                port.comp.exit_initialization()
                port.comp.pull_outputs()
                done.add(port.name)
        self.check(t0, ports)

    def copy_strings(self, connections, done=None) -> None:
        """Copy the values of String connections (only those whose source is in ``done``, if given)."""
        for c in connections:
            if done is None or c.src in done:
                self.components[c.dst].set([c.input], self.components[c.src].get([c.output]))

    def run(self, t0: float, t_end: float, h: float, start_values: dict) -> RunResult:
        self.n_steps = n_steps = int(round((t_end - t0) / h))
        result = RunResult(t_end=t0, recording=self.recorder.recording if self.recorder else None)
        wall = time.perf_counter()
        phase, done = "setup", 0  #: done: the steps taken
        observers = self.observers
        try:
            for name in self.init_order:
                self.components[name].setup(start_values.get(name, {}), t0, t_end)
            self._wire()
            phase = "initialization"
            self._initialize(t0)
            self._bind_steps()
            for obs in observers:
                obs.initialized(self, t0)
            phase = "step"
            step, t = self.algorithm.step, t0
            for k in range(n_steps):
                step(t, h)
                done, t = k + 1, t0 + (k + 1) * h
                for obs in observers:
                    obs.step_complete(self, k, t)
            result.completed = True
            result.stop_reason = "reached stop time"
        except ComponentError as exc:
            result.stop_reason = str(exc)
            result.failed_component = exc.component
        except CosimError as exc:
            result.stop_reason = f"{phase}: {exc}"
        finally:
            result.steps, result.t_end = done, t0 + done * h
            for comp in self.components.values():
                try:
                    comp.terminate()
                except Exception:  # noqa: BLE001 - a failed component must not hide the result
                    pass
            result.wall_time_s = time.perf_counter() - wall
            result.iterations = self.algorithm.statistics(result.steps)
            for obs in observers:
                obs.finished(self, result)
        return result
