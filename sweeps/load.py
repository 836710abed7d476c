"""Reading a sweep file: the schema, then every section's meaning, then the scenario itself,
loaded with the [set] overrides and probe values of every parameter through
:func:`flexrobot.robot.load_scenario`, so that an unknown key or a refused value is
reported with the scenario's own message before anything runs. One ScenarioError lists every
problem, each naming the file, the key and the reason."""

from __future__ import annotations

import ast
import math
from dataclasses import replace
from pathlib import Path

from ..contract import ScenarioError
from ..cosim.scenario import read_toml, scenario_path, shipped_scenarios
from ..cosim.scenario.load import override_label
from ..cosim.scenario.schema import schema_problems
from ..cosim.scenario.validate import close
from ..robot.scenario import load_scenario
from . import designs
from .checks import WHERE, parse_where
from .schema import SWEEP_SCHEMA
from .spec import DISTRIBUTIONS, Classify, Parameter, Sweep, SweepCheck
from .table import metric_columns, numeric_columns

SHIPPED_FOLDER = "sweeps"  #: of the package flexrobot.scenarios


def shipped_sweeps() -> dict[str, Path]:
    """name -> file of every sweep shipped with flexrobot (scenarios/sweeps/)."""
    return shipped_scenarios(SHIPPED_FOLDER)


def quoted(section: str, key: str) -> str:
    """``parameters."slow.Q0_0"``: a section's key as TOML would write it."""
    return f'{section}."{key}"' if "." in key else f"{section}.{key}"


class Problems(list):
    """The problems found so far, each 'key: reason'."""

    def add(self, where: str, text: str) -> None:
        self.append(f"{where}: {text}")


def load_sweep(source) -> Sweep:
    """Read and validate a sweep file (a path, or a shipped sweep's name); raise ScenarioError
    listing every problem."""
    path = scenario_path(source, SHIPPED_FOLDER, "sweep")
    raw = read_toml(path)
    problems = Problems(schema_problems(raw, SWEEP_SCHEMA))
    if problems:
        raise ScenarioError(str(path), problems)
    params = tuple(_parameter(k, v, raw.get("set", {}), problems) for k, v in raw["parameters"].items())
    params = tuple(p for p in params if p is not None)  # those with a problem are left out below
    kind, samples, seed = _design(raw.get("design", {}), params, problems)
    derived = _derived(raw.get("derived", {}), raw, problems)
    scenario = _scenario_file(raw["scenario"], path.resolve().parent, problems)
    sweep = Sweep(name=raw["name"], description=raw.get("description", ""), source=str(path),
                  scenario=scenario, set=dict(raw.get("set", {})), parameters=params,
                  derived=derived, design=kind, samples=samples, seed=seed,
                  classify=Classify(**raw.get("classify", {})), checks=(), data=raw)
    loaded, overrides = _probe(sweep, problems) if scenario is not None else (None, {})
    if loaded is not None:
        columns = numeric_columns(sweep, metric_columns(loaded))
        _classify(sweep.classify, columns, problems)
        checks = tuple(_check(i, c, sweep, columns, problems) for i, c in enumerate(raw.get("checks", [])))
        sweep = replace(sweep, checks=checks, probe=loaded, probe_overrides=overrides)
    if problems:
        raise ScenarioError(str(path), problems)
    return sweep


# ---- parameters, design, derived keys ---------------------------------------------------------

def _parameter(key: str, spec, fixed: dict, problems: Problems) -> Parameter | None:
    """The parameter, or None (its problems added)."""
    where, before, p = quoted("parameters", key), len(problems), None
    if key in fixed:
        problems.add(where, "is also in [set]: a key is either fixed or varied")
    if isinstance(spec, dict):
        p = _distribution(key, spec, problems)
    elif not isinstance(spec, list):
        problems.add(where, f"{spec!r} is a single value (it belongs in [set]); a parameter takes a "
                            f"list of values or a distribution: {_DISTRIBUTION_HELP}")
    elif not spec:
        problems.add(where, "an empty list: give at least one value")
    elif any(isinstance(v, (list, dict)) for v in spec):
        problems.add(where, "a list of values holds numbers, booleans or strings, not lists or tables")
    else:
        p = Parameter(key, values=tuple(spec))
    return p if len(problems) == before else None


_DISTRIBUTION_HELP = "normal = [mean, sd], uniform = [low, high] or loguniform = [low, high]"


def _distribution(key: str, spec: dict, problems: Problems) -> Parameter | None:
    where = quoted("parameters", key)
    if len(spec) != 1 or next(iter(spec)) not in DISTRIBUTIONS:
        names = ", ".join(map(repr, spec)) or "nothing"
        problems.add(where, f"{{{names}}} is not a distribution: one of {_DISTRIBUTION_HELP}")
        return None
    (name, args), = spec.items()
    what = " and ".join(DISTRIBUTIONS[name])
    if not (isinstance(args, list) and len(args) == 2 and all(designs.is_number(a) and math.isfinite(a) for a in args)):
        problems.add(where, f"{name} = {args!r}: give two finite numbers, its {what}")
        return None
    a, b = float(args[0]), float(args[1])
    if name == "normal" and b <= 0:
        problems.add(where, f"normal = {args}: the standard deviation must be positive")
    elif name != "normal" and not (a < b and (name == "uniform" or a > 0)):
        need = "0 < low < high" if name == "loguniform" else "low < high"
        problems.add(where, f"{name} = {args}: needs {need}")
    return Parameter(key, distribution=name, args=(a, b))


def _design(spec: dict, params, problems: Problems) -> tuple[str, int | None, int]:
    kind, samples, seed = spec.get("kind", "grid"), spec.get("samples"), spec.get("seed", 0)
    if kind == "grid":
        for p in params:
            if p.distribution is not None:
                problems.add(quoted("parameters", p.key), f"is a distribution ({p.distribution}); a grid "
                             f"takes lists of values (or design.kind = random, latin-hypercube or sobol)")
        for extra in ("samples", "seed"):
            if extra in spec:
                problems.add(f"design.{extra}", "is for random designs: a grid runs every point of the product")
    elif samples is None:
        problems.add("design.samples", f"a {kind} design needs samples (the number of runs)")
    return kind, samples, seed


def _derived(spec: dict, raw: dict, problems: Problems) -> dict:
    """key -> (text, parsed expression); every sweep variable must be used."""
    variables = [k for k in raw["parameters"] if "." not in k]
    out, used, parsed_all = {}, set(), True
    for key, text in spec.items():
        where = quoted("derived", key)
        if "." not in key:
            problems.add(where, "a derived key is a scenario key, e.g. slow.Q0_0")
        elif key in raw.get("set", {}) or key in raw["parameters"]:
            problems.add(where, f"is also in [{'set' if key in raw.get('set', {}) else 'parameters'}]")
        tree, why = designs.parse_expression(text, variables)
        if why:
            problems.add(where, why)
            parsed_all = False
            continue
        used |= {n.id for n in ast.walk(tree) if isinstance(n, ast.Name)}
        out[key] = (text, tree)
    for name in variables:
        if name not in used and parsed_all:
            problems.add(quoted("parameters", name), "is not a scenario key (it has no dot) and no [derived] "
                                                    "expression uses it")
    return out


def _scenario_file(text: str, base: Path, problems: Problems) -> Path | None:
    path = Path(text)
    candidate = path if path.is_absolute() else base / path
    if candidate.exists() or path.suffix or len(path.parts) > 1:
        if not candidate.is_file():
            problems.add("scenario", f"{text!r}: no such file ({candidate})")
            return None
        return candidate
    shipped = shipped_scenarios()
    if text in shipped:
        return shipped[text]
    problems.add("scenario", f"{text!r}: no such file, and no shipped scenario of that name"
                             f"{close(text, shipped)} (flexrobot scenarios lists them)")
    return None


# ---- the scenario, with probe values -----------------------------------------------------------

def _center(p: Parameter):
    if p.distribution is None:
        return p.values[0]
    a, b = p.args
    return a if p.distribution == "normal" else (a + b) / 2 if p.distribution == "uniform" else math.sqrt(a * b)


def probes(sweep: Sweep) -> list[dict]:
    """Parameter values to load the scenario with: the first value (or the distribution's center)
    of each, then each parameter in turn at its other values (or the bounds) with the others
    there."""
    base = {p.key: _center(p) for p in sweep.parameters}
    out = [base]
    for p in sweep.parameters:
        others = p.values[1:] if p.distribution is None else (p.args if p.distribution != "normal" else ())
        out += [{**base, p.key: v} for v in others]
    return out


def _probe(sweep: Sweep, problems: Problems):
    """(the scenario loaded at the first probe or None, its overrides); every problem of every
    probe added once.
    Parameters with problems of their own are left out, and so are the derived keys that read
    them."""
    valid = {p.key for p in sweep.parameters}
    usable = {k: v for k, v in sweep.derived.items()
              if {n.id for n in ast.walk(v[1]) if isinstance(n, ast.Name)} <= valid}
    sweep = replace(sweep, derived=usable)
    first, seen = (None, {}), set()
    for i, values in enumerate(probes(sweep)):
        try:
            overrides = designs.run_overrides(sweep, values)
        except ArithmeticError as exc:
            _add_once(problems, seen, f"derived: at {_point(values)}: {type(exc).__name__} ({exc})")
            continue
        try:
            loaded = load_scenario(sweep.scenario, overrides)
        except ScenarioError as exc:
            for text in exc.problems:
                _add_once(problems, seen, _relabel(text, sweep, overrides, values))
            continue
        if i == 0:
            first = (loaded, overrides)
    return first


def _add_once(problems: Problems, seen: set, line: str) -> None:
    if line not in seen:
        seen.add(line)
        problems.append(line)


def _point(values: dict) -> str:
    return ", ".join(f"{k} = {v!r}" for k, v in values.items()) or "the scenario as set"


def _relabel(text: str, sweep: Sweep, overrides: dict, values: dict) -> str:
    """A scenario problem named by the sweep's own key where an override caused it."""
    for key, value in overrides.items():
        head = f"{override_label(key, value)}: "
        if text.startswith(head):
            reason = text[len(head):]
            if key in sweep.derived:
                return f"{quoted('derived', key)} (= {overrides[key]!r} at {_point(values)}): {reason}"
            return f"{quoted('parameters' if key in values else 'set', key)}: {reason}"
    return f"scenario {sweep.scenario} at {_point(values)}: {text}"


# ---- classification and checks ------------------------------------------------------------------

def _classify(c: Classify, columns: list[str], problems: Problems) -> None:
    if c.metric not in columns and not any(col.startswith(c.metric + "_") for col in columns):
        metrics = sorted({col.rsplit("_", 1)[0] for col in columns if col[-1].isdigit()})
        problems.add("classify.metric", f"{c.metric!r} is not a metric of the runs{close(c.metric, metrics)}")
    if c.converged_below >= c.diverged_above:
        problems.add("classify.converged_below", f"{c.converged_below:g} must be below diverged_above {c.diverged_above:g}")


def _check(i: int, spec: dict, sweep: Sweep, columns: list[str], problems: Problems) -> SweepCheck:
    where, stat = f"checks[{i}]", spec["stat"]
    counting = stat in ("fraction", "count")
    if counting and "where" not in spec:
        problems.add(where, f"stat {stat!r} needs where (what to count: {', '.join(WHERE)}, or 'not ...')")
    if counting and "column" in spec:
        problems.add(f"{where}.column", f"stat {stat!r} counts runs; a column is for max, min, mean, median, quantile")
    if not counting and spec.get("column") not in columns:
        col = spec.get("column")
        problems.add(f"{where}.column", f"stat {stat!r} needs a numeric column of runs.csv" if col is None
                     else f"{col!r} is not a numeric column of runs.csv{close(col, columns)}")
    if (stat == "quantile") != ("q" in spec):
        problems.add(f"{where}.q", "quantile needs q (0 to 1)" if stat == "quantile" else "q is for stat = 'quantile'")
    if "where" in spec and parse_where(spec["where"]) is None:
        problems.add(f"{where}.where", f"{spec['where']!r} is not one of {', '.join(WHERE)} (or 'not ...')")
    if "max" not in spec and "min" not in spec:
        problems.add(where, "a check needs max and/or min")
    for key, value in spec.get("filter", {}).items():
        _filter_problem(f"{where}.filter", key, value, sweep, problems)
    return SweepCheck(spec.get("name", f"check {i}"), stat, spec.get("where"), spec.get("column"),
                      spec.get("q"), dict(spec.get("filter", {})), spec.get("max"), spec.get("min"))


def _filter_problem(where: str, key: str, value, sweep: Sweep, problems: Problems) -> None:
    if key not in sweep.keys:
        problems.add(quoted(where, key), f"is not a parameter of the sweep{close(key, sweep.keys)}")
    elif isinstance(value, dict) and (not value or set(value) - {"min", "max"}
                                      or not all(designs.is_number(v) for v in value.values())):
        problems.add(quoted(where, key), f"{value!r}: a range is {{ min = a, max = b }} (either or both)")
    elif isinstance(value, list) and not value:
        problems.add(quoted(where, key), "an empty list matches no run")
