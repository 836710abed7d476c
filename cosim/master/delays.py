"""The delay every connection sees, asked of the algorithm (:mod:`.algorithms`), and what it
means for a sampler: the steps its outputs take to reach a state component (the host delay a
controller can predict across)."""

from __future__ import annotations

from .algorithms import make_algorithm
from .coupling import Connection


def coupling_report(components: dict, connections: list[Connection], algorithm="gauss-seidel", order=None) -> dict:
    """The order, and each connection's delay in steps (:mod:`.algorithms.base` defines it);
    ``algorithm`` is a name of :data:`.algorithms.ALGORITHMS` or an Algorithm."""
    alg = make_algorithm(algorithm)
    plan = alg.plan(components, connections, order)
    position = {n: i for i, n in enumerate(plan.order)}
    broken = set(plan.broken)
    rows = []
    for c in connections:
        row = {"connection": str(c), "delay_steps": alg.delay(c, components, position, plan)}
        if c in broken:
            row["breaks_loop"] = True
        rows.append(row)
    report = {"algorithm": alg.name, "order": plan.order, "connections": rows}
    if plan.broken and order is None:
        report["broken"] = [str(c) for c in plan.broken]
    return report


def host_delays(components: dict, connections: list[Connection], algorithm="gauss-seidel", order=None) -> dict:
    """sampler -> the steps its outputs take to reach a state component: the largest sum of
    connection delays along a path of samplers ending at one. What a sampler computes from its
    inputs at t_k acts on the state component over [t_k + d h, t_k+1 + d h): under Gauss-Seidel in
    the default order 0; under Jacobi 1 for a sampler feeding it, 2 for one feeding it through
    another."""
    rows = coupling_report(components, connections, algorithm, order)["connections"]
    delay = {str(c): r["delay_steps"] for c, r in zip(connections, rows)}
    out: dict = {}

    def reach(name, seen=()):
        best = None
        for c in connections:
            if c.src != name or c.dst in seen or c.dst == name:
                continue
            step = max(delay[str(c)], 0)
            rest = 0 if not components[c.dst].is_sampler else reach(c.dst, (*seen, name))
            if rest is not None:
                best = max(best or 0, step + rest)
        return best

    for name, comp in components.items():
        if comp.is_sampler:
            d = reach(name)
            if d is not None:
                out[name] = d
    return out
