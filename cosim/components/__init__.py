"""The two component kinds of the master: any FMI 2.0 Co-Simulation FMU (:class:`FMUComponent`,
on fmpy) and a built-in unit in this process (:class:`UnitComponent`, the direct engine).

``make_components(scenario, engine)`` builds a scenario's components. Importing this package
imports neither fmpy nor the compiled physics; each kind is loaded on first use.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

from ...contract import ScenarioError, unit_class

ENGINES = ("fmpy", "direct")


def __getattr__(name):
    if name in ("FMUComponent", "load_description", "variable_infos"):
        from . import fmu

        return getattr(fmu, name)
    if name == "UnitComponent":
        from .inprocess import UnitComponent

        return UnitComponent
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def make_components(scenario, engine: str = "fmpy", fmu_dir: Path | str | None = None,
                    notify=None) -> dict:
    """name -> component of every instance of the scenario, on the given engine: ``"fmpy"`` (the
    FMUs; the built-in ones are built first where missing or stale, ``notify(message)`` told) or
    ``"direct"`` (the built-in units in this process)."""
    if engine not in ENGINES:
        raise ScenarioError(scenario.source, [f"engine: unknown engine {engine!r} (one of {', '.join(ENGINES)})"])
    if engine == "direct":
        from .inprocess import UnitComponent

        foreign = [f"components.{n}: the direct engine runs only the built-in units, not {s.fmu}; "
                   f"use engine fmpy" for n, s in scenario.components.items() if not s.builtin]
        if foreign:
            raise ScenarioError(scenario.source, foreign)
        return {name: UnitComponent(name, spec.fmu) for name, spec in scenario.components.items()}
    from .fmu import FMUComponent

    built = {}
    if any(s.builtin for s in scenario.components.values()):
        from ..build import DEFAULT_OUT, ensure_fmus

        built = ensure_fmus(fmu_dir or DEFAULT_OUT, notify)
    return {name: FMUComponent(name, built[spec.fmu] if spec.builtin else spec.fmu)
            for name, spec in scenario.components.items()}


def warm_up(model_identifiers, step_size: float = 1e-3, notify=None, after: float = 1.0,
            message: str = "compiling the physics kernels (first run only) ...") -> None:
    """Compile the kernels of these registered units (numba, cached on disk: long only on a
    first run), or load them in this process, by what a run's first steps run: initialization,
    two steps with the defaults (a unit's first step takes another path than the steps after it)
    and a read of its lazy outputs, so that the run's own steps pay neither; the FMUs of a Python
    host share them. ``notify`` hears ``message`` when it takes longer than ``after`` seconds, and
    how long it took."""
    mids = sorted(set(model_identifiers))
    if not mids:
        return
    start, told = time.perf_counter(), []

    def tell():
        told.append(True)
        notify(message)

    timer = threading.Timer(after, tell) if notify else None
    if timer:
        timer.start()
    try:
        for mid in mids:
            unit = unit_class(mid)()
            unit.initialize(0.0)
            for k in range(2):
                unit.do_step(k * step_size, step_size)
            unit.refresh_outputs()
    finally:
        if timer:
            timer.cancel()
            timer.join()
    if told:
        notify(f"compiled in {time.perf_counter() - start:.1f} s")
