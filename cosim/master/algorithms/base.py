"""What every master algorithm answers (libcosim's ``algorithm.hpp``, reduced to what a
fixed-step master needs).

The master wires the components to its bus and calls the algorithm's :meth:`~Algorithm.bind` once,
with the components' *ports* in the algorithm's order: for each component, ``(gather, inbuf,
run, strings)``: the bus positions of its connected inputs (or None), the array they are
gathered into (float64, contiguous), ``run(t, h)``, which sets those inputs, steps the component from t over h and
writes its outputs into the bus, and its String input connections; ``master.bus`` is the bus, ``master.copy_strings(connections)`` copies String
values, ``master.check(t)`` raises ComponentError for the first non-finite output. Then every
macro step is one :meth:`~Algorithm.step`.

Delay of a connection, in steps: the value the destination uses in the step from t_k is the
source's output at t_k - delay h (negative: a lead). A sampler's output (a component whose outputs
depend on its inputs within a step) is computed at the time of its own step; a state component's
output after its step is that at t_k+1.
"""

from __future__ import annotations

from ..coupling import Connection, StepPlan, plan_order


class Algorithm:
    """Base of the master algorithms: subclasses set ``name`` and implement ``delay`` and ``step``."""

    name = ""

    def plan(self, components: dict, connections: list[Connection], order=None) -> StepPlan:
        """The order the components step in and the connections that close an algebraic loop
        (:func:`..coupling.plan_order`; given, ``order`` is checked and kept)."""
        return plan_order(components, connections, order)

    def delay(self, connection: Connection, components: dict, position: dict, plan: StepPlan) -> int:
        """The delay in steps of ``connection`` (position: component -> its place in the order)."""
        raise NotImplementedError

    def warnings(self, plan: StepPlan, order) -> list[str]:
        """What a user should hear about this plan before the run."""
        return []

    def check(self, components: dict) -> None:
        """CosimError when a component cannot run under this algorithm."""

    def bind(self, master, ports: list) -> None:
        """Fix the master and its ports (in the plan's order) for the steps that follow, and what
        a step calls: ``gather(bus, positions, inbuf)``, ``copy_strings``, ``check_bus`` (the
        master's check) and ``all_finite(bus)`` (its first, quick test: check_bus needs to be
        called only when it is False)."""
        self.master, self.ports, self.bus = master, ports, master.bus
        self.gather, self.copy_strings, self.check_bus = master.gather, master.copy_strings, master.check
        self.all_finite = master.all_finite

    def step(self, t: float, h: float) -> None:
        """One macro step from t: every component advanced to t + h, the bus updated and checked."""
        raise NotImplementedError

    def statistics(self, steps: int) -> dict | None:
        """What the run's summary reports of the algorithm's work over ``steps`` macro steps
        (iterations), or None."""
        return None
