"""A validated scenario, as the engines and the results take it."""

from __future__ import annotations

from dataclasses import dataclass, field

from ..master.coupling import Connection


@dataclass
class ComponentSpec:
    name: str
    fmu: str  #: a built-in model identifier, or an FMU path (resolved)
    builtin: bool
    parameters: dict  #: start values by variable name, as written


@dataclass
class Check:
    name: str
    variable: str | None = None
    stat: str | None = None
    window: tuple | None = None
    max: float | None = None
    min: float | None = None
    diverges_before: float | None = None


@dataclass
class Scenario:
    name: str
    description: str
    start_time: float
    stop_time: float
    step_size: float
    algorithm: str
    components: dict[str, ComponentSpec]
    connections: list[Connection]
    record: list[str]
    record_every: int
    envelope: list[str]  #: "<instance>.<variable>" of which each interval's min, max and mean are kept
    events: list[tuple]  #: (step index, instance, variable, value)
    checks: list[Check]
    source: str
    initialization: str = "sequential"  #: see master.execution ("simultaneous": as libcosim and ecos)
    order: list | None = None  #: the Gauss-Seidel order as given, or None for the default rule
    iterations: int = 1  #: macro-step iterations (1: none)
    tolerance: float = 1e-8  #: of the iterations: largest change of a coupled input
    animation: bool = False  #: write animation.gif with the results
    real_time: float = 0.0  #: pace the steps with the wall clock at this factor (0: as fast as possible)
    data: dict = field(repr=False, default_factory=dict)  #: the (overridden) TOML content
    variables: dict = field(repr=False, default_factory=dict)  #: instance -> name -> VarInfo
    overrides: dict = field(default_factory=dict)  #: the overrides applied, by dotted key

    @property
    def n_steps(self) -> int:
        return int(round((self.stop_time - self.start_time) / self.step_size))
