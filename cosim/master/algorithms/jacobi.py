"""Jacobi, the fixed-step algorithm of libcosim and ecos: every input is gathered first, then
every component steps (its gathered inputs set, its outputs written into the bus as it ends:
no component reads the bus before all have stepped). Every component so steps on the outputs of
the previous step: a sampler's output reaches its destination one step late (delay 1), a state
component's at t_k (delay 0). No order is needed, and any graph runs; the plan's order only
decides which component is named first when several fail."""

from __future__ import annotations

from ..coupling import StepPlan
from .base import Algorithm


class Jacobi(Algorithm):
    name = "jacobi"

    def plan(self, components, connections, order=None) -> StepPlan:
        return StepPlan(super().plan(components, connections, order).order, [])  # nothing to break

    def delay(self, connection, components, position, plan) -> int:
        return 1 if components[connection.src].is_sampler else 0

    def step(self, t: float, h: float) -> None:
        bus, gather_into = self.bus, self.gather
        for gather, inbuf, _, strings in self.ports:
            if gather is not None:
                gather_into(bus, gather, inbuf)
            if strings:
                self.copy_strings(strings)
        for _, _, run, _ in self.ports:
            run(t, h)
        if not self.all_finite(bus):
            self.check_bus(t + h)
