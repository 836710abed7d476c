"""What a validated sweep file means: its parameters, derived keys, design, classification and
checks (:func:`flexrobot.sweeps.load.load_sweep` makes them)."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

#: the distributions a parameter can be drawn from, and what their two numbers are
DISTRIBUTIONS = {"normal": ("mean", "standard deviation"), "uniform": ("low", "high"),
                 "loguniform": ("low", "high")}
DESIGNS = ("grid", "random", "latin-hypercube", "sobol")
#: how a run is classified (the ``outcome`` column), see :mod:`flexrobot.sweeps.checks`
OUTCOMES = ("converged", "limit_cycle", "diverged", "failed")


@dataclass(frozen=True)
class Parameter:
    """One varying parameter: a list of ``values`` (grid points, or drawn from uniformly by a
    random design), or a ``distribution`` (one of DISTRIBUTIONS) with its two numbers ``args``.
    A ``key`` with a dot is a scenario key (as for ``--set``); without one it is a sweep variable
    that only [derived] expressions read."""

    key: str
    values: tuple = ()
    distribution: str | None = None
    args: tuple = ()

    @property
    def scenario_key(self) -> bool:
        return "." in self.key


@dataclass(frozen=True)
class Classify:
    """A run's outcome from ``metric`` (a metric column, or a per-axis metric by its largest
    axis): not
    completed or above ``diverged_above`` is diverged, at or below ``converged_below`` converged,
    in between a limit cycle; a run that left no result (it raised, or killed its workers) failed."""

    metric: str = "final_error"
    converged_below: float = 1e-2
    diverged_above: float = 3.0


@dataclass(frozen=True)
class SweepCheck:
    """One [[checks]] entry over the whole sweep (see :mod:`flexrobot.sweeps.checks`)."""

    name: str
    stat: str
    where: str | None = None
    column: str | None = None
    q: float | None = None
    filter: dict = field(default_factory=dict)
    max: float | None = None
    min: float | None = None


@dataclass(frozen=True)
class Sweep:
    """A sweep file, validated. ``scenario`` is the scenario file every run starts from; a run's
    overrides are ``set``, then its scenario-key parameters, then ``derived`` evaluated on its
    parameters."""

    name: str
    description: str
    source: str
    scenario: Path
    set: dict
    parameters: tuple[Parameter, ...]
    derived: dict  #: scenario key -> (expression text, parsed expression)
    design: str
    samples: int | None
    seed: int
    classify: Classify
    checks: tuple[SweepCheck, ...]
    data: dict = field(repr=False, default_factory=dict)
    #: the scenario loaded at the first probe (each parameter's first value or center), and the
    #: overrides it was loaded with: the metric columns and the workers' warm-up come from it
    probe: object = field(repr=False, default=None)
    probe_overrides: dict = field(repr=False, default_factory=dict)

    @property
    def keys(self) -> list[str]:
        """The varying columns of runs.csv: the parameters as written, then the derived keys."""
        return [p.key for p in self.parameters] + list(self.derived)
