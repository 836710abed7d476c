"""The three FMUs' variables as Markdown, generated from the unit declarations:
``docs/fmus.md`` is ``python -m flexrobot.fmus.reference`` (a test keeps them equal)."""

from __future__ import annotations

from ..contract import declaration, units
from .adapter import FAILED_VARIABLE

_HEADER = """# The FMUs and their variables

Generated from the unit declarations by `python -m flexrobot.fmus.reference`; do not edit.

One FMI 2.0 Co-Simulation FMU per registered unit (entry points `flexrobot.units`), built by
`flexrobot build` (into `build/fmus/`); `vr` is the value reference. Outputs marked *feedthrough* depend on the inputs
within a step (the controllers compute them from their inputs at the start of the step); the
plant's do not. Parameters are fixed (set before initialization); an Enumeration takes an item
name in scenario files and its position (from 1) in an FMU. Every FMU also has a local Boolean
`{failed}`: true once it refused a value or a step (the reason is logged).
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
    return "\n".join(out) + "\n"


if __name__ == "__main__":
    print(markdown(), end="")
