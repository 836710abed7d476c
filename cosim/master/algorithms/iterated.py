"""Iterative coupling over another algorithm: every macro step is repeated, each time from the
state at t_k (components must get and set their FMU state), on the outputs the previous
repetition reached at t_k+1, until the coupled outputs change by at most ``tolerance`` relative
to max(1, |value|) between two repetitions, or ``iterations`` repetitions were made (as
MasterSim's iterating Gauss-Seidel and Jacobi do). It converges to the implicit coupling: every
input held over the step at the value its source reaches at the end of it. The order, the
delays reported and the first repetition are those of the inner algorithm."""

from __future__ import annotations

import numpy as np

from ....contract import CosimError
from .base import Algorithm


def check_iterations(iterations, tolerance) -> None:
    """CosimError unless iterations is a whole number >= 1 and tolerance positive."""
    if int(iterations) != iterations or iterations < 1 or not tolerance > 0:
        raise CosimError(f"iterations = {iterations!r} must be a whole number >= 1 and "
                         f"tolerance = {tolerance!r} positive")


class Iterated(Algorithm):
    def __init__(self, inner: Algorithm, iterations: int, tolerance: float = 1e-8):
        check_iterations(iterations, tolerance)
        self.inner, self.iterations, self.tolerance = inner, int(iterations), float(tolerance)
        self.name = inner.name
        self._stats = {"repetitions": 0, "largest": 0, "not_converged": 0}

    def plan(self, components, connections, order=None):
        return self.inner.plan(components, connections, order)

    def delay(self, connection, components, position, plan) -> int:
        return self.inner.delay(connection, components, position, plan)

    # (no warnings: iterated, the connections that break a loop carry the value the step converges to)

    def check(self, components: dict) -> None:
        unable = [n for n, c in components.items() if not getattr(c, "can_get_state", False)]
        if unable:
            raise CosimError(f"iterative coupling repeats steps from a saved state, which "
                             f"{', '.join(unable)} cannot get and set (canGetAndSetFMUstate)")

    def bind(self, master, ports: list) -> None:
        super().bind(master, ports)
        self.inner.bind(master, ports)
        self.components = [master.components[n] for n in master.order]
        self._stats = {"repetitions": 0, "largest": 0, "not_converged": 0}

    def step(self, t: float, h: float) -> None:
        bus, stats = self.master.bus, self._stats
        saved = [(comp, comp.get_state()) for comp in self.components]
        previous = bus.copy()
        try:
            for used in range(1, self.iterations + 1):
                if used > 1:
                    for comp, state in saved:
                        comp.set_state(state)
                self.inner.step(t, h)
                change = np.abs(bus - previous) / np.maximum(1.0, np.abs(bus))
                if used > 1 and (change.size == 0 or change.max() <= self.tolerance):
                    break
                previous[:] = bus
            else:
                stats["not_converged"] += 1
        finally:
            for comp, state in saved:
                comp.free_state(state)
        stats["repetitions"] += used
        stats["largest"] = max(stats["largest"], used)

    def statistics(self, steps: int) -> dict:
        st = self._stats
        return {"limit": self.iterations, "tolerance": self.tolerance,
                "mean": st["repetitions"] / max(1, steps), "largest": st["largest"],
                "steps_not_converged": st["not_converged"]}
