"""Gauss-Seidel: the components step one after another in the plan's order, each on the outputs
current just before its step. A sampler stepped before its destination gives it its output at
t_k (delay 0), after it the one of the previous step (delay 1: the connections that break an
algebraic loop); a state component stepped before its destination gives its output at t_k+1
(delay -1, a lead), after it that at t_k (delay 0)."""

from __future__ import annotations

from ..coupling import loop_warning
from .base import Algorithm


class GaussSeidel(Algorithm):
    name = "gauss-seidel"

    def delay(self, connection, components, position, plan) -> int:
        before = position[connection.src] < position[connection.dst]
        if components[connection.src].is_sampler:
            return 0 if before else 1
        return -1 if before else 0

    def warnings(self, plan, order) -> list[str]:
        return [loop_warning(plan.broken)] if plan.broken and order is None else []

    def step(self, t: float, h: float) -> None:
        bus, gather_into = self.bus, self.gather
        for gather, inbuf, run, strings in self.ports:
            if gather is not None:
                gather_into(bus, gather, inbuf)
            if strings:
                self.copy_strings(strings)
            run(t, h)
        if not self.all_finite(bus):
            self.check_bus(t + h)
