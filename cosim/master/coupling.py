"""Connections, the order the components step in, and what closes an algebraic loop.

A component whose outputs depend on its inputs within a step (direct feedthrough: our
controllers, and every FMU that does not declare otherwise) is a *sampler*; one whose outputs
depend only on its state (the plant) is a *state* component.

The order (:func:`plan_order`), unless the scenario gives one (``[experiment] order``): the
samplers first, in topological order of the connections between them, then the state
components; ties in the order the components are declared. So under Gauss-Seidel a controller
reads the plant's output at t_k and the plant integrates over [t_k, t_k+1) the torque computed
from it. A cycle among samplers (an algebraic loop) has no such order; it is broken by this rule:
when no remaining sampler has all its sampler inputs ready, the next one is the remaining sampler
with the fewest connections from the remaining samplers (the first declared among equals), and
those connections are *broken*: they carry the value of the previous step (delay 1). What each
connection's delay is under each algorithm: :mod:`.algorithms`, reported by :mod:`.delays`.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...contract import CosimError


@dataclass(frozen=True)
class Connection:
    src: str  #: component
    output: str
    dst: str
    input: str

    def __str__(self):
        return f"{self.src}.{self.output} -> {self.dst}.{self.input}"


@dataclass(frozen=True)
class StepPlan:
    order: list  #: the Gauss-Seidel order of the components
    broken: list  #: connections that close an algebraic loop and so carry a delay of one step


def connect_by_name(components: dict, pairs) -> list[Connection]:
    """For each (src, dst) pair, connect every output of src to the same-named input of dst."""
    out = []
    for src, dst in pairs:
        inputs = {n for n, v in components[dst].variables.items() if v.causality == "input"}
        for name, v in components[src].variables.items():
            if v.causality == "output" and name in inputs:
                out.append(Connection(src, name, dst, name))
    return out


def plan_order(components: dict, connections: list[Connection], order=None) -> StepPlan:
    """The Gauss-Seidel order (the module docstring's rule, or ``order`` as given) and the
    connections it breaks."""
    if order is not None:
        check_order(components, order)
        pos = {n: i for i, n in enumerate(order)}
        broken = [c for c in connections if components[c.src].is_sampler
                  and c.src != c.dst and pos[c.src] > pos[c.dst]]
        return StepPlan(list(order), broken)
    samplers = [n for n, c in components.items() if c.is_sampler]
    sampler_set = set(samplers)
    feeds = {n: [c for c in connections if c.dst == n and c.src in sampler_set and c.src != n]
             for n in samplers}
    done, out, broken = set(), [], []
    while len(out) < len(samplers):
        remaining = [n for n in samplers if n not in done]
        pending = {n: [c for c in feeds[n] if c.src not in done] for n in remaining}
        # min() keeps the first of equals: a free sampler if any, else the loop-breaking rule
        nxt = min(remaining, key=lambda n: len(pending[n]))
        broken += pending[nxt]
        out.append(nxt)
        done.add(nxt)
    return StepPlan(out + [n for n, c in components.items() if not c.is_sampler], broken)


def loop_warning(broken: list[Connection]) -> str:
    """The warning for the connections that break algebraic loops under Gauss-Seidel."""
    return (f"algebraic loop between components with direct feedthrough: Gauss-Seidel breaks it at "
            f"{', '.join(map(str, broken))} (delay 1 step; give [experiment] order, or use "
            f"algorithm = 'jacobi' or iterations)")


def order_problems(components, order, hint=lambda name: "") -> list[str]:
    """What is wrong with an order that must name every component exactly once, one problem each
    (none: []); ``hint(name)`` is appended to an unknown name (a "did you mean")."""
    order = list(order)
    repeated = sorted({n for n in order if order.count(n) > 1})
    missing = [n for n in components if n not in order]
    return ([f"unknown component {n!r}{hint(n)}" for n in order if n not in components]
            + ([f"{', '.join(repeated)} named more than once"] if repeated else [])
            + ([f"misses {', '.join(missing)}: the order names every component once"] if missing else []))


def check_order(components: dict, order) -> None:
    """CosimError unless ``order`` names every component exactly once."""
    problems = order_problems(components, order)
    if problems:
        raise CosimError("the order must name every component once: " + "; ".join(problems))


def step_order(components: dict, connections: list[Connection], order=None) -> list[str]:
    """The Gauss-Seidel order (see :func:`plan_order`)."""
    return plan_order(components, connections, order).order


def initialization_order(components: dict, connections: list[Connection], order=None) -> list[str]:
    """State components first (their outputs follow from their start values), then the samplers,
    each group in Gauss-Seidel order."""
    gs = step_order(components, connections, order)
    return [n for n in gs if not components[n].is_sampler] + [n for n in gs if components[n].is_sampler]
