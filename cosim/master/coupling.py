"""Connections, the Gauss-Seidel order, and the delay of every connection.

A component whose outputs depend on its inputs within a step (direct feedthrough: our
controllers, and every FMU that does not declare otherwise) is a *sampler*; one whose outputs
depend only on its state (the plant) is a *state* component.

The Gauss-Seidel order (:func:`plan_order`), unless the scenario gives one (``[experiment]
order``): the samplers first, in topological order of the connections between them, then the
state components; ties in the order the components are declared. So a controller reads the
plant's output at t_k and the plant integrates over [t_k, t_k+1) the torque computed from it.
A cycle among samplers (an algebraic loop) has no such order; it is broken by this rule: when no
remaining sampler has all its sampler inputs ready, the next one is the remaining sampler with
the fewest connections from the remaining samplers (the first declared among equals), and those
connections are *broken*: they carry the value of the previous step (delay 1). Jacobi needs no
order and runs any graph.

Delay of a connection, in steps (:func:`coupling_report`): the value a destination uses in the
step from t_k is the source's output at t_k - delay h. A state source gives its output at t_k
(delay 0) when it steps after the destination, and at t_k+1 (delay -1, a lead) when before; a
sampler's output is computed at the time of its own step, so it has delay 0 when it steps before
the destination and 1 when after. Under Jacobi every component steps on the previous step's
outputs: samplers' outputs have delay 1, state components' delay 0.
"""

from __future__ import annotations

from dataclasses import dataclass

from ...contract import CosimError

ALGORITHMS = ("gauss-seidel", "jacobi")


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


def check_order(components: dict, order) -> None:
    """CosimError unless ``order`` names every component exactly once."""
    unknown = [n for n in order if n not in components]
    repeated = sorted({n for n in order if list(order).count(n) > 1})
    missing = [n for n in components if n not in order]
    problems = ([f"unknown component{'s' if len(unknown) > 1 else ''} {', '.join(unknown)}"] if unknown else []) + \
               ([f"{', '.join(repeated)} more than once"] if repeated else []) + \
               ([f"missing {', '.join(missing)}"] if missing else [])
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


def host_delays(components: dict, connections: list[Connection], algorithm: str, order=None) -> dict:
    """sampler -> the steps its outputs take to reach a state component (the plant): the largest
    sum of connection delays along a path of samplers ending at one. What a controller computes
    from its inputs at t_k acts on the plant over [t_k + d h, t_k+1 + d h): under Gauss-Seidel in
    the default order 0; under Jacobi 1 for a controller feeding the plant, 2 for one feeding it
    through another."""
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


def coupling_report(components: dict, connections: list[Connection], algorithm: str, order=None) -> dict:
    """The order, and each connection's delay in steps (the module docstring defines it)."""
    plan = plan_order(components, connections, order)
    pos = {n: i for i, n in enumerate(plan.order)}
    broken = set(plan.broken)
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
        row = {"connection": str(c), "delay_steps": delay}
        if algorithm != "jacobi" and c in broken:
            row["breaks_loop"] = True
        rows.append(row)
    report = {"algorithm": algorithm, "order": plan.order, "connections": rows}
    if algorithm != "jacobi" and plan.broken and order is None:
        report["broken"] = [str(c) for c in plan.broken]
    return report
