"""The three FMUs' variables as Markdown, generated from the unit declarations:
``docs/fmus.md`` is ``python -m flexrobot.fmus.reference`` (a test keeps them equal)."""

from __future__ import annotations

from ..contract import declaration, unit_class, units
from .adapter import FAILED_VARIABLE
from .adapter3 import extra_variables

_HEADER = """# The FMUs and their variables

Generated from the unit declarations by `python -m flexrobot.fmus.reference`; do not edit.

One FMI 2.0 Co-Simulation FMU per registered unit (entry points `flexrobot.units`), built by
`flexrobot build` (into `build/fmus/`), and their FMI 3.0 versions (below); `vr` is the value
reference. Outputs marked *feedthrough* depend on the inputs
within a step (the controllers compute them from their inputs at the start of the step); the
plant's do not. Parameters are fixed (set before initialization); an Enumeration takes an item
name in scenario files and its position (from 1) in an FMU. Every FMU also has a local Boolean
`{failed}`: true once it refused a value or a step (the reason is logged).

## FMI 3.0

`flexrobot build --fmi 3` (into `build/fmus3/`) builds the same three FMUs as FMI 3.0 (with
pythonfmu3), from the same declarations: the same names, value references, causalities, units,
start values, bounds and descriptions. The FMI 2.0 build stays the default; the master runs both,
side by side in one scenario. FMI 2.0 -> 3.0:

| FMI 2.0 | FMI 3.0 |
|---|---|
| `Real` | `Float64` |
| `Integer` | `Int32` |
| `Boolean`, `String` | the same |
| `Enumeration` of a `SimpleType` | `Enumeration` of an `EnumerationType` (`integrator_type`: `rk6` = 1, `dopri5` = 2, `rk4` = 3), values through `fmi3GetInt64` / `fmi3SetInt64` |
| `ScalarVariable` with a type element | one element per variable: `<Float64 name="q_0" unit="rad" .../>` |
| `ModelStructure` `Outputs` and `InitialUnknowns` by index, `dependencies` by index | `Output` and `InitialUnknown` by value reference, `dependencies` by value reference (the same: a controller's outputs depend on every input, the plant's on none) |
| `guid`, `canGetAndSetFMUstate` | `instantiationToken`, `canGetAndSetFMUState` |
| the time of `fmi2SetupExperiment` | the independent variable `time` (s); the start time of `fmi3EnterInitializationMode` |
| Co-Simulation | Co-Simulation (no Event Mode, no intermediate update, no early return); FlexibleSpaceRobot also Model Exchange |

After the declared variables and `{failed}`, each FMI 3.0 FMU has the variables of its *FMI 3.0
only* table below. **FlexibleSpaceRobot as Model Exchange**: the continuous states are the 20 outputs
`q_b` ... `dq_m2` in the state vector's order; the derivative of a coordinate is its velocity
(`dq_b` carries `derivative` = the value reference of `q_b`), that of a velocity its
acceleration `der(dq_b)` ...; the derivatives are the plant's right-hand side (eqs. 9-12,
`flexrobot.plant.state_derivative`) at the states, the time and the inputs `tau_0`, `tau_m1`,
`tau_m2` the host sets. No event indicators, no discrete states. Derivatives that cannot be
computed (a non-finite input or state) are `fmi3Discard` with the reason logged. The arrays `q`
and `dq` hold the coordinates and the velocities (`fmi3GetFloat64` of one value reference, 10
values); the master exchanges scalars and leaves arrays aside.
"""


def _cell(text) -> str:
    return str(text).replace("|", "\\\\|")


def _row(vr: int, v) -> str:
    bounds = " ".join(f"{k} {getattr(v, k):g}" for k in ("min", "max") if getattr(v, k) is not None)
    kind = v.type + (f" ({', '.join(v.items)})" if v.items else "")
    note = " (feedthrough)" if v.depends_on_inputs else ""
    start = "" if v.causality == "output" else (str(v.start).lower() if isinstance(v.start, bool) else f"{v.start:g}"
                                                if isinstance(v.start, float) else v.start)
    return (f"| {vr} | `{v.name}` | {v.causality}{note} | {kind} | {v.unit} | {_cell(start)} | {bounds} "
            f"| {_cell(v.description)} |")


def markdown() -> str:
    out = [_HEADER.format(failed=FAILED_VARIABLE)]
    for mid, registration in units().items():
        variables = declaration(mid)
        out.append(f"\n## {mid}.fmu\n\n{registration.description}.\n")
        for causality in ("input", "output", "parameter"):
            group = [(vr, v) for vr, v in enumerate(variables) if v.causality == causality]
            out.append(f"\n### {causality.capitalize()}s ({len(group)})\n")
            out.append("| vr | name | causality | type | unit | start | bounds | description |")
            out.append("|---|---|---|---|---|---|---|---|")
            out.extend(_row(vr, v) for vr, v in group)
        extras = [e for e in extra_variables(unit_class(mid)) if e.name != FAILED_VARIABLE]
        out.append(f"\n### FMI 3.0 only ({len(extras)})\n")
        out.append("| vr | name | causality | type | unit | description |")
        out.append("|---|---|---|---|---|---|")
        out.extend(f"| {e.vr} | `{e.name}` | {e.causality} | {e.type}{f'[{len(e.outputs)}]' if e.outputs else ''} "
                   f"| {e.unit} | {_cell(e.description)} |" for e in extras)
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
