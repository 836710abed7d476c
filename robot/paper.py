"""The paper's closed loop built in code, without a scenario file: the three built-in units and
their connections by name, and :func:`closed_loop`, which runs it in the direct engine (the
studies and tests use it)."""

from __future__ import annotations

from ..cosim.components.inprocess import UnitComponent
from ..cosim.master import Master, RunResult, connect_by_name

#: The paper's closed loop: plant -> slow, plant -> fast, slow -> fast, slow -> plant (tau_0),
#: fast -> plant (tau_m), all by name.
PAPER_WIRING = (("plant", "slow"), ("plant", "fast"), ("slow", "fast"), ("slow", "plant"), ("fast", "plant"))

#: instance name -> model identifier of the paper's closed loop
PAPER_COMPONENTS = {"plant": "FlexibleSpaceRobot", "slow": "SlowRLC", "fast": "FastLQR"}


def paper_system(factory=UnitComponent):
    """Components (made by ``factory(name, model_identifier)``) and connections of the paper's
    closed loop."""
    comps = {name: factory(name, mid) for name, mid in PAPER_COMPONENTS.items()}
    return comps, connect_by_name(comps, PAPER_WIRING)


def closed_loop(t_end: float = 20.0, h: float = 1e-3, *, plant: dict | None = None,
                slow: dict | None = None, fast: dict | None = None, record=None,
                record_every: int = 1, algorithm="gauss-seidel") -> RunResult:
    """Run the paper's closed loop in the direct engine with start values per unit (by variable
    name); records every output of every unit unless ``record`` names some."""
    comps, conns = paper_system()
    if record is None:
        record = [f"{n}.{v}" for n, c in comps.items() for v, info in c.variables.items()
                  if info.causality == "output"]
    master = Master(comps, conns, algorithm=algorithm, record=record, record_every=record_every)
    return master.run(0.0, t_end, h, {"plant": plant or {}, "slow": slow or {}, "fast": fast or {}})
