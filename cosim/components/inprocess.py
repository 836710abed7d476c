"""A built-in unit as a master component, in this process (the direct engine).

It is the reference the FMU engine is checked against: both follow the contract of
:mod:`flexrobot.contract.unit`, so the two give the same numbers. The master's input buffer is
the unit's own input array where the connected inputs are all of them in order.
"""

from __future__ import annotations

import numpy as np

from ...contract import STEP_ERRORS, ComponentError, UnitError, catalogue, unit_class


class UnitComponent:
    """A built-in unit (by FMU model identifier) as a master component."""

    def __init__(self, name: str, model_identifier: str):
        self.name = name
        self.model_identifier = model_identifier
        self.unit_class = unit_class(model_identifier)
        self.variables = catalogue(model_identifier)
        self.is_sampler = any(v.depends_on_inputs for v in self.variables.values())
        self.can_get_state = True
        self.unit = None
        self._reads: dict = {}  #: names -> their reader
        self._t0 = 0.0
        self._initializing = False

    def setup(self, start_values: dict, t0: float, t_end: float) -> None:
        try:
            self.unit = self.unit_class(**start_values)
        except UnitError as exc:
            raise ComponentError(self.name, t0, str(exc)) from exc
        self._t0 = t0
        self.unit.time = t0
        self._step = self.unit.step
        self._initializing = True
        self._current = None  #: the outputs read after every step (bus_outputs), if told

    def bus_outputs(self, current):
        """All the unit's outputs, for the master to give them one part of its bus (see bind);
        ``current``: those read after every step (connected or watched), the lazy ones of which
        (y[LAZY_FROM:]) are then brought up to date in the bus after every step."""
        self._current = list(current)
        return self.unit.OUTPUTS

    def bind(self, inputs, outputs, out):
        """Inputs and outputs on the master's arrays: where they are all of the unit's, in order,
        the unit's own arrays become those (no copy at a step)."""
        unit = self.unit
        self._out = out
        self._outputs = np.array([unit.OUTPUTS.index(n) for n in outputs], dtype=np.intp)
        current = self._current if self._current is not None else outputs
        self._refresh = unit.needs_refresh([unit.OUTPUTS.index(n) for n in current])
        if tuple(outputs) == unit.OUTPUTS:
            unit.keep_outputs_in(out)
            self._outputs = None
        if tuple(inputs) == unit.INPUTS:
            self._inputs = None  # the master writes straight into the unit's inputs
            return unit.u
        self._inputs = np.array([unit.INPUTS.index(n) for n in inputs], dtype=np.intp)
        self._inbuf = np.zeros(len(inputs))
        return self._inbuf

    def push_inputs(self) -> None:
        unit = self.unit
        if self._inputs is not None:
            unit.u[self._inputs] = self._inbuf
        unit.stale = True

    def pull_outputs(self) -> None:
        unit = self.unit
        if self._initializing:  # as the FMU does in initialization mode
            unit.outputs_in_initialization()
        if self._refresh:
            unit.refresh_outputs()
        if self._outputs is not None:  # (else the unit computes straight into the bus)
            unit.y.take(self._outputs, out=self._out, mode="clip")

    def stepper(self):
        """The unit's own stepper (Unit.stepper: after initialization, its compiled call where it
        has one), where the inputs are the unit's own array and it computes straight into the
        bus (push_inputs and pull_outputs then have nothing to do after initialization: the
        steps' common case); else None."""
        if self._inputs is not None or self._outputs is not None:
            return None
        unit = self.unit
        eager = self._refresh and unit.eager_outputs()  # (first: the unit's stepper depends on it)
        run = unit.stepper(self._failed)
        if not self._refresh or eager:
            return run
        refresh = unit.refresh_outputs

        def run_and_refresh(t: float, h: float) -> None:
            run(t, h)
            refresh()

        return run_and_refresh

    def _failed(self, t: float, exc: Exception):
        """The ComponentError for a step from t that raised exc (one of STEP_ERRORS)."""
        text = str(exc) if isinstance(exc, UnitError) else f"{type(exc).__name__}: {exc}"
        raise ComponentError(self.name, t, text) from exc

    def exit_initialization(self) -> None:
        self._initializing = False
        try:
            self.unit.initialize(self._t0)
        except UnitError as exc:
            raise ComponentError(self.name, self._t0, str(exc)) from exc

    def do_step(self, t: float, h: float) -> None:
        try:
            self._step(t, h)
            self.unit.time = t + h
        except STEP_ERRORS as exc:
            self._failed(t, exc)

    def get(self, names) -> list:
        return self.reader(names)()

    def reader(self, names):
        """A function of no arguments that returns the values of ``names`` now, each call (the
        recorder's: outputs only are read from the unit's array at once)."""
        key = tuple(names)
        read = self._reads.get(key)
        if read is None:
            read = self._reads[key] = self._make_reader(list(names))
        return read

    def _make_reader(self, names):
        unit = self.unit
        slots = [unit.SLOTS.get(n) for n in names]
        if not all(s is not None and s[0] == "y" for s in slots):
            def read():
                if self._initializing:
                    unit.outputs_in_initialization()
                return [unit.fmi_value(n) for n in names]
            return read
        index = [s[1] for s in slots]
        refresh = unit.refresh_outputs if unit.needs_refresh(index) else None
        # side by side (the usual case): a slice, cheaper than a gather
        at = slice(index[0], index[-1] + 1) if index == list(range(index[0], index[-1] + 1)) \
            else np.array(index, dtype=np.intp)

        def read():
            if self._initializing:
                unit.outputs_in_initialization()
            if refresh is not None:
                refresh()
            return unit.y[at].tolist()
        return read

    def set(self, names, values) -> None:
        unit = self.unit
        try:
            for n, v in zip(names, values):
                unit[n] = v
        except UnitError as exc:
            raise ComponentError(self.name, unit.time, str(exc)) from exc

    def get_state(self):
        return self.unit.get_state()

    def set_state(self, state) -> None:
        self.unit.set_state(state)

    def free_state(self, state) -> None:
        pass

    def terminate(self) -> None:
        pass
