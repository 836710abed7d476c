"""Observers of a run: whatever watches or acts on the master without being part of the algorithm
(libcosim's observers and manipulators). The master calls, in order,

* ``initialized(master, t0)`` once, when every component has left initialization mode;
* ``step_complete(master, k, t)`` after each step k = 0, 1, ... (t = t_0 + (k + 1) h);
* ``finished(master, result)`` once, whether the run completed or stopped.

An observer reads values with ``master.get(component, names)`` and sets them with
``master.set(component, names, values)``; every hook is optional.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np


class Observer:
    """Base with no-op hooks."""

    def initialized(self, master, t0: float) -> None:
        pass

    def step_complete(self, master, k: int, t: float) -> None:
        pass

    def finished(self, master, result) -> None:
        pass


@dataclass
class Recording:
    """What a Recorder kept: ``times`` and one row of ``columns`` per recorded time. Values are
    numbers (an Integer, Boolean or Enumeration as its number), or text in the ``text``
    columns (String variables)."""

    columns: list[str]
    times: list[float] = field(default_factory=list)
    rows: list[list] = field(default_factory=list)
    text: list[int] = field(default_factory=list)  #: positions of the String columns
    #: "<component>.<variable>" -> its minimum, maximum and mean over each output interval (the
    #: steps since the previous recorded time, the value at t_0 for the first), one per time
    envelope: dict = field(default_factory=dict)

    def array(self) -> np.ndarray:
        """The values as numbers, rows x columns; a String column is NaN here (see column)."""
        shape = (len(self.rows), len(self.columns))
        if not self.text:
            return np.asarray(self.rows, dtype=float).reshape(shape)
        text = set(self.text)
        return np.array([[math.nan if i in text else v for i, v in enumerate(row)] for row in self.rows],
                        dtype=float).reshape(shape)

    def column(self, name: str) -> np.ndarray:
        """One column: floats, or the texts (an object array) of a String column."""
        i = self.columns.index(name)
        if i in self.text:
            return np.array([row[i] for row in self.rows], dtype=object)
        return self.array()[:, i]


def _grouped(refs) -> list[tuple[str, tuple[list, list]]]:
    """[(component, ([variable names], [positions in refs]))] of "<component>.<variable>" refs."""
    groups: dict[str, tuple[list, list]] = {}
    for position, ref in enumerate(refs):
        comp, var = ref.split(".", 1)
        groups.setdefault(comp, ([], []))
        groups[comp][0].append(var)
        groups[comp][1].append(position)
    return list(groups.items())


class Recorder(Observer):
    """Records "<component>.<variable>" values at t_0 and after every ``every``-th step, and, of
    the ``envelope`` variables (numeric), the minimum, maximum and mean of the values at every
    step over each output interval: what a signal faster than the interval did between samples."""

    def __init__(self, variables, every: int = 1, envelope=()):
        self.recording = Recording(list(variables))
        self.every = max(1, int(every))
        self._groups = _grouped(self.recording.columns)
        #: per component, where its values go in a row: a slice where they are side by side
        self._places = [slice(p[0], p[-1] + 1) if p == list(range(p[0], p[-1] + 1)) else p
                        for _, (_, p) in self._groups]
        self._env = list(envelope)
        self.recording.envelope = {ref: ([], [], []) for ref in self._env}
        self._intervals = []  #: per interval closed: (the work array at its end, its values)

    def _row(self, master, t):
        row = [0.0] * len(self.recording.columns)
        for read, place in self._readers:
            if type(place) is slice:
                row[place] = read()
            else:
                for p, v in zip(place, read()):
                    row[p] = v
        self.recording.times.append(t)
        self.recording.rows.append(row)

    def initialized(self, master, t0):
        self.recording.text = [p for comp, (names, positions) in self._groups
                               for n, p in zip(names, positions)
                               if master.components[comp].variables[n].type == "String"]
        self._readers = [(master.reader(comp, names), place)
                         for (comp, (names, _)), place in zip(self._groups, self._places)]
        self._row(master, t0)
        if self._env:
            # values current in the bus after every step (the master keeps the watched outputs
            # there) are read there, the others asked for
            from .kernels import envelope_update

            slots = [master.bus_slot(*ref.split(".", 1)) for ref in self._env]
            in_bus = [i for i, s in enumerate(slots) if s is not None]
            asked = [i for i, s in enumerate(slots) if s is None]
            self._update, self._bus = envelope_update(), master.bus
            groups, start = [], 0
            for comp, (names, _) in _grouped([self._env[i] for i in asked]):  # (in groups' order)
                groups.append((comp, names, slice(start, start + len(names))))
                start += len(names)
            self._asked = groups
            #: the envelope position of each value: the bus's, then the asked ones group by group
            self._read_order = [*in_bus, *(self._env.index(f"{c}.{n}") for c, names, _ in groups for n in names)]
            m = len(self._env)
            # the update's one array (kernels._update): the running values (and their count)
            # follow the bus positions and the asked values
            self._packed = np.array([len(in_bus), m, *(slots[i] for i in in_bus), *[0.0] * len(asked),
                                     *[math.inf] * m, *[-math.inf] * m, *[0.0] * m, 0.0], dtype=float)
            self._asked_values = self._packed[2 + len(in_bus):2 + m]
            self._work = self._packed[2 + m:]
            self._fresh = self._work.copy()
            self._intervals = []
            self.step_complete(master, -1, t0)  # the first interval: the value at t_0 (no row)

    def _ask(self, master) -> None:
        values = self._asked_values
        for comp, names, at in self._asked:
            values[at] = master.get(comp, names)

    def step_complete(self, master, k, t):
        if self._env:  # the values now, into the running minima, maxima and sums
            if self._asked:
                self._ask(master)
            self._update(self._bus, self._packed)
        if (k + 1) % self.every == 0:
            if k >= 0:
                self._row(master, t)
            if self._env:  # the interval closed, a new one begins
                self._intervals.append(self._work.copy())
                self._work[:] = self._fresh

    def finished(self, master, result):
        """The minimum, maximum and mean over each interval closed, into the recording."""
        if not self._env or not self._intervals:
            return
        m = len(self._env)
        work = np.array(self._intervals)
        n = work[:, 3 * m]  # the values in each interval
        for j, i in enumerate(self._read_order):
            self.recording.envelope[self._env[i]] = (work[:, j].tolist(), work[:, m + j].tolist(),
                                                     (work[:, 2 * m + j] / n).tolist())


class Events(Observer):
    """Sets inputs (or tunable parameters) at given steps: (step index, component, variable,
    value) is applied just before that step starts."""

    def __init__(self, events):
        self.events = sorted(events, key=lambda e: e[0])
        self._next = 0

    def _apply(self, master, k):
        events = self.events
        while self._next < len(events) and events[self._next][0] <= k:
            _, comp, var, value = events[self._next]
            master.set(comp, [var], [value])
            self._next += 1

    def initialized(self, master, t0):
        self._next = 0
        self._apply(master, 0)

    def step_complete(self, master, k, t):
        if self._next < len(self.events):
            self._apply(master, k + 1)


class Progress(Observer):
    """Calls ``callback(steps done, steps in all)`` after every step."""

    def __init__(self, callback):
        self.callback = callback

    def step_complete(self, master, k, t):
        self.callback(k + 1, master.n_steps)


class RealTime(Observer):
    """Paces the steps with the wall clock, as for hardware in the loop: the step that ends at
    simulated time t is held until t_0 + (t - t_0) / factor seconds of wall time have passed since
    initialization (factor 1: real time, 2: twice as fast). A step that ends after that moment
    is late; the result's ``real_time`` reports the factor, the late steps and the largest lag."""

    def __init__(self, factor: float):
        if not factor > 0:
            raise ValueError(f"real_time factor {factor!r} must be positive")
        self.factor = float(factor)

    def initialized(self, master, t0):
        self.t0, self.start, self.late, self.lag = t0, time.perf_counter(), 0, 0.0

    def step_complete(self, master, k, t):
        wait = self.start + (t - self.t0) / self.factor - time.perf_counter()
        if wait > 0:
            time.sleep(wait)
        else:
            self.late += 1
            self.lag = max(self.lag, -wait)

    def finished(self, master, result):
        if hasattr(self, "start"):
            result.real_time = {"factor": self.factor, "late_steps": self.late, "max_lag_s": self.lag}
