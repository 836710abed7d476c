"""The meaning of a scenario, one small validator per section.

Each validator reads its section of the data and appends every problem it finds to the
:class:`Context`, each naming the key and the reason; :func:`flexrobot.cosim.scenario.
load_scenario` runs the schema and every validator, and raises one ScenarioError with all of
their problems. A validator leaves out what the schema refused (``Context.refused``), so a
mistake is reported once, and every other mistake of the file in the same pass. Variables come from a catalogue (the
built-in units' declarations, or an FMU's model description), so validating a scenario of
built-in units imports neither fmpy nor the compiled physics.
"""

from __future__ import annotations

import difflib
import fnmatch
import math
from pathlib import Path

from ...contract import FMUError, ParameterError, catalogue, check_parameters, units
from ..master.algorithms import DEFAULT as DEFAULT_ALGORITHM
from ..master.coupling import Connection, order_problems
from ..master.execution import INITIALIZATIONS
from .spec import Check, ComponentSpec

#: the largest run the master accepts: number of steps, and recorded values (rows x columns)
MAX_STEPS = 10**9
MAX_RECORDED = 2 * 10**8
_PATTERN = "*?["


def close(name, candidates) -> str:
    """' (did you mean ...?)' for the closest candidates, or ''."""
    found = difflib.get_close_matches(name, list(candidates), n=3, cutoff=0.6)
    return f" (did you mean {', '.join(map(repr, found))}?)" if found else ""


class Context:
    """What the validators share: the problems so far, what the schema refused, and what the
    components declare."""

    def __init__(self, data: dict, base: Path, labels: dict, derived=(), refused=()):
        self.data, self.base, self.labels = data, base, labels
        self.derived = tuple(derived)  #: the derived signals a check may name (the layer above's)
        self.refused = [tuple(p) for p in refused]  #: paths of keys the schema refused
        self.components = table(data, "components")
        self.problems: list[str] = []
        self.variables: dict[str, dict] = {}  #: instance -> name -> VarInfo
        self.can_get_state: dict[str, bool] = {}
        self.fed: dict[tuple, str] = {}  #: (instance, input) -> "source.output"

    def broken(self, *path) -> bool:
        """Whether the schema refused the key at ``path``, something below it or above it."""
        n = len(path)
        return any(p[:n] == path or path[:len(p)] == p for p in self.refused)

    def add(self, where: str, text: str) -> None:
        self.problems.append(f"{self.labels.get(where, where)}: {text}")

    def resolve(self, ref: str, where: str):
        """(instance, variable pattern) of '<instance>.<variable>', or None (problem added)."""
        inst, dot, var = ref.partition(".")
        names = self.components
        if inst not in names:
            self.add(where, f"unknown component {inst!r}{close(inst, names)} (components: {', '.join(names)})")
            return None
        if inst not in self.variables:
            return None  # its FMU was reported already
        if not dot or not var:
            self.add(where, f"{ref!r} must be '<component>.<variable>'")
            return None
        return inst, var


def table(data, key: str) -> dict:
    """data[key] where it is a table, else {} (the schema said why)."""
    value = data.get(key, {}) if isinstance(data, dict) else {}
    return value if isinstance(value, dict) else {}


def items(data: dict, key: str, ctx: Context) -> list[tuple[int, dict]]:
    """(index, item) of the array data[key] that the schema let through."""
    value = data.get(key, [])
    if not isinstance(value, list):
        return []
    return [(i, v) for i, v in enumerate(value) if isinstance(v, dict) and not ctx.broken(key, i)]


# ---- experiment -----------------------------------------------------------------------------------

def experiment(ex: dict, ctx: Context) -> dict:
    """The experiment's values, the defaults where a key is absent; t1 and h None where the
    schema refused them (every check that needs them is then left out)."""
    def given(key, default=None, kind=float):
        return kind(ex[key]) if key in ex and not ctx.broken("experiment", key) else default

    t0, t1, h = given("start_time", 0.0), given("stop_time"), given("step_size")
    out = dict(t0=t0, t1=t1, h=h, algorithm=given("algorithm", DEFAULT_ALGORITHM, str),
               initialization=given("initialization", INITIALIZATIONS[0], str), order=given("order", None, list),
               iterations=given("iterations", 1, int), tolerance=given("tolerance", 1e-8),
               real_time=given("real_time", 0.0))
    out["n_steps"] = None
    if t1 is None or h is None:
        return out
    n = (t1 - t0) / h
    if t1 <= t0:
        ctx.add("experiment.stop_time", f"{t1:g} must be after start_time {t0:g}")
    elif n > MAX_STEPS:
        ctx.add("experiment.stop_time", f"[{t0:g}, {t1:g}] s at step_size {h:g} s is {n:.3g} steps; "
                                        f"the master runs at most {MAX_STEPS:.0e}")
    elif abs(n - round(n)) > 1e-9 * max(1.0, n):
        ctx.add("experiment.step_size", f"{h} does not divide the interval [{t0}, {t1}] ({n:.6g} steps)")
    else:
        out["n_steps"] = n
    if "tolerance" in ex and out["iterations"] == 1:
        ctx.add("experiment.tolerance", "is used only with iterations > 1")
    return out


def order(names, ctx: Context) -> None:
    if names is None:
        return
    comps = ctx.components
    for problem in order_problems(comps, names, lambda n: close(n, comps)):
        ctx.add("experiment.order", problem)


def iterations(n: int, ctx: Context) -> None:
    if n > 1:
        for inst, ok in ctx.can_get_state.items():
            if not ok:
                ctx.add("experiment.iterations", f"{inst} cannot get and set its FMU state "
                                                 f"(canGetAndSetFMUstate is false), which repeating a step needs")


# ---- components and parameters --------------------------------------------------------------------

def components(specs: dict, ctx: Context) -> dict[str, ComponentSpec]:
    out = {}
    once: dict[Path, str] = {}  #: FMU files that allow one instance per process -> their instance
    for name, spec in specs.items():
        if not isinstance(spec, dict) or "fmu" not in spec or ctx.broken("components", name, "fmu"):
            continue  # the schema said why; references to it are left out
        fmu, params = spec["fmu"], dict(table(spec, "parameters"))
        if fmu in units():
            out[name] = ComponentSpec(name, fmu, True, params)
            ctx.variables[name], ctx.can_get_state[name] = catalogue(fmu), True
            continue
        where = f"components.{name}.fmu"
        if not fmu.lower().endswith(".fmu"):
            ctx.add(where, f"{fmu!r} is neither a built-in FMU ({', '.join(units())}) nor a path "
                           f"to a .fmu file{close(fmu, units())}")
            continue
        from ..components.fmu import load_description, variable_infos  # fmpy: FMU files only

        path = Path(fmu) if Path(fmu).is_absolute() else ctx.base / fmu
        try:
            md = load_description(path)
        except FMUError as exc:
            ctx.add(where, str(exc))
            continue
        if md.coSimulation.canBeInstantiatedOnlyOncePerProcess:
            first = once.setdefault(path.resolve(), name)
            if first != name:
                ctx.add(where, f"{path.name} allows one instance per process "
                               f"(canBeInstantiatedOnlyOncePerProcess = true), and {first} is one")
        ctx.variables[name] = variable_infos(md)
        ctx.can_get_state[name] = bool(md.coSimulation.canGetAndSetFMUstate)
        out[name] = ComponentSpec(name, str(path), False, params)
    return out


def value_problem(v, value) -> str | None:
    """Why ``value`` cannot be the start value of variable ``v`` (a VarInfo), or None."""
    t = v.type
    if t == "Real":
        ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
        accepted = "a finite number"
    elif t == "Integer":
        ok, accepted = isinstance(value, int) and not isinstance(value, bool), "a whole number"
    elif t == "Boolean":
        ok, accepted = isinstance(value, bool), "true or false"
    elif t == "Enumeration":
        names = [n for n, _ in v.items]
        values = [x for _, x in v.items]
        ok = (value in names) if isinstance(value, str) else (
            isinstance(value, int) and not isinstance(value, bool) and value in values)
        accepted = "one of " + ", ".join(f"{n} ({x})" for n, x in v.items)
    else:
        ok, accepted = isinstance(value, str), "a string"
    if not ok:
        return f"{value!r} is not a valid {t} value ({accepted})"
    if t in ("Real", "Integer"):
        if v.min is not None and value < v.min:
            return f"{value!r} is below the minimum {v.min:g} declared for {v.name}"
        if v.max is not None and value > v.max:
            return f"{value!r} is above the maximum {v.max:g} declared for {v.name}"
    return None


def _a(causality: str) -> str:
    """'an input', 'a parameter': a causality with its article."""
    return ("an " if causality[0] in "aeiou" else "a ") + causality


def parameters(specs: dict[str, ComponentSpec], ctx: Context) -> None:
    for cname, spec in specs.items():
        vars_ = ctx.variables[cname]
        clean = True
        for pname, value in spec.parameters.items():
            where = f"components.{cname}.parameters.{pname}"
            v = vars_.get(pname)
            if ctx.broken("components", cname, "parameters", pname):
                pass  # the schema said why
            elif v is None:
                what = spec.fmu if spec.builtin else "the FMU"
                ctx.add(where, f"{what} has no variable {pname!r}{close(pname, vars_)}")
            elif v.causality not in ("parameter", "input"):
                ctx.add(where, f"{pname!r} is {_a(v.causality)}, not a parameter")
            elif (problem := value_problem(v, value)) is not None:
                ctx.add(where, problem)
            else:
                continue
            clean = False
        if spec.builtin and clean:
            _unit_check(spec, vars_, ctx)


def _unit_check(spec: ComponentSpec, vars_: dict, ctx: Context) -> None:
    """The unit's own check of its parameter values (e.g. a mass must be positive)."""
    declared = {n: v.start for n, v in vars_.items() if v.causality == "parameter"}
    items = {n: dict((x, name) for name, x in v.items) for n, v in vars_.items() if v.items}
    given = {n: items[n].get(x, x) if n in items else x for n, x in spec.parameters.items()}
    values = {**{n: items[n].get(x, x) if n in items else x for n, x in declared.items()}, **given}
    try:
        check_parameters(spec.fmu, values)
    except ParameterError as exc:
        name = exc.parameter if exc.parameter in vars_ else None
        where = f"components.{spec.name}.parameters" + (f".{name}" if name else "")
        ctx.add(where, f"{spec.fmu} refuses the value: {exc}")


# ---- connections ---------------------------------------------------------------------------------


def _outputs(ctx: Context, inst: str) -> dict:
    return {n: v for n, v in ctx.variables[inst].items() if v.causality == "output"}


def _connect(ctx: Context, where: str, src: tuple, dst: tuple, out: str, d_var: str, made: list) -> None:
    s_inst, d_inst = src[0], dst[0]
    s_type, d_type = ctx.variables[s_inst][out].type, ctx.variables[d_inst][d_var].type
    if s_type != d_type and {s_type, d_type} != {"Integer", "Enumeration"}:
        ctx.add(where, f"{s_inst}.{out} is {s_type}, {d_inst}.{d_var} is {d_type}: a connection joins "
                       f"variables of the same type")
        return
    if (d_inst, d_var) in ctx.fed:
        ctx.add(where, f"input {d_inst}.{d_var} is fed twice (also by {ctx.fed[(d_inst, d_var)]})")
        return
    ctx.fed[(d_inst, d_var)] = f"{s_inst}.{out}"
    made.append(Connection(s_inst, out, d_inst, d_var))


def _target(ctx: Context, where: str, d_inst: str, d_var: str) -> bool:
    """Whether d_inst.d_var is an input (a problem added if not)."""
    inputs = ctx.variables[d_inst]
    v = inputs.get(d_var)
    if v is None:
        names = [n for n, x in inputs.items() if x.causality == "input"]
        ctx.add(where, f"{d_inst} has no input {d_var!r}{close(d_var, names)}")
        return False
    if v.causality != "input":
        ctx.add(where, f"{d_inst}.{d_var} is {_a(v.causality)}, not an input"
                       + (" (an output cannot be connected to an output)" if v.causality == "output" else ""))
        return False
    return True


def connections(conns: list, ctx: Context) -> list[Connection]:
    made: list[Connection] = []
    for i, conn in conns:
        where = f"connections[{i}]"
        src = ctx.resolve(conn["from"], f"{where}.from")
        targets = conn["to"] if isinstance(conn["to"], list) else [conn["to"]]
        dsts = [ctx.resolve(t if "." in t else t + ".*", f"{where}.to") for t in targets]
        if src is None or any(d is None for d in dsts):
            continue
        s_inst, s_pat = src
        outs = [n for n in _outputs(ctx, s_inst) if fnmatch.fnmatchcase(n, s_pat)]
        if not outs:
            v = ctx.variables[s_inst].get(s_pat)
            if v is not None:
                ctx.add(f"{where}.from", f"{conn['from']!r} is {_a(v.causality)}, not an output")
            else:
                ctx.add(f"{where}.from", f"{s_inst} has no output {s_pat!r}{close(s_pat, _outputs(ctx, s_inst))}")
            continue
        pattern = any(c in s_pat for c in _PATTERN)
        for d_inst, d_pat in dsts:
            before = len(made)
            if pattern or any(c in d_pat for c in _PATTERN):
                inputs = ctx.variables[d_inst]
                for out in outs:
                    v = inputs.get(out)
                    if v is not None and v.causality == "input" and fnmatch.fnmatchcase(out, d_pat):
                        _connect(ctx, f"{where}.to", src, (d_inst,), out, out, made)
                if len(made) == before and pattern:
                    ctx.add(where, f"no output of {s_inst} matching {s_pat!r} has a same-named input in {d_inst}")
            elif _target(ctx, f"{where}.to", d_inst, d_pat):
                for out in outs:
                    _connect(ctx, f"{where}.to", src, (d_inst,), out, d_pat, made)
    return made


# ---- output, events, checks --------------------------------------------------------------------------

def _matched(spec: dict, key: str, ctx: Context, causalities, numeric: bool = False) -> list[str]:
    """"<instance>.<variable>" of every variable (of these causalities; numeric: not a String)
    that the patterns of output.<key> match."""
    out = []
    refs = spec.get(key, []) if not ctx.broken("output", key) else []
    for i, ref in enumerate(refs):
        where = f"output.{key}[{i}]"
        r = None if ctx.broken("output", key, i) else ctx.resolve(ref, where)
        if r is None:
            continue
        inst, var = r
        vars_ = ctx.variables[inst]
        matched = [n for n in vars_ if fnmatch.fnmatchcase(n, var) and vars_[n].causality in causalities
                   and not (numeric and vars_[n].type == "String")]
        if not matched:
            what = "numeric output" if numeric else "variable"
            ctx.add(where, f"{inst} has no {what} {var!r}{close(var, vars_)}")
        out += [f"{inst}.{m}" for m in matched if f"{inst}.{m}" not in out]
    return out


def output(spec: dict, ex: dict, ctx: Context) -> tuple[list, int, list]:
    """(the recorded variables, steps between recorded rows, the variables with an envelope)."""
    h, n_steps, every = ex["h"], ex["n_steps"], 1
    if h is not None and "interval" in spec and not ctx.broken("output", "interval"):
        interval = float(spec["interval"])
        every = interval / h
        if not math.isfinite(every) or abs(every - round(every)) > 1e-9 * max(1.0, every) or round(every) < 1:
            ctx.add("output.interval", f"{interval} is not a multiple of experiment.step_size {h}")
            every = 1
    record = _matched(spec, "variables", ctx, ("output", "input", "parameter", "local"))
    if "variables" not in spec:
        record = [f"{inst}.{n}" for inst in ctx.variables for n in _outputs(ctx, inst)]
    envelope = _matched(spec, "envelope", ctx, ("output", "local"), numeric=True)
    record += [ref for ref in envelope if ref not in record]  # (its samples beside its envelope)
    rows = n_steps / round(every) + 1 if n_steps is not None else 0
    if rows * max(1, len(record) + 3 * len(envelope)) > MAX_RECORDED:
        ctx.add("output.interval", f"{rows:.3g} rows of {len(record)} variables is {rows * len(record):.3g} "
                                   f"values; at most {MAX_RECORDED:.0e} are kept (record less often or fewer variables)")
    return record, int(round(every)), envelope


def events(evs: list, ex: dict, ctx: Context) -> list[tuple]:
    t0, t1, h = ex["t0"], ex["t1"], ex["h"]
    out = []  # (the times are checked only where the experiment's are valid)
    for i, ev in evs:
        where = f"events[{i}]"
        r = ctx.resolve(ev["variable"], f"{where}.variable")
        if r is None:
            continue
        inst, var = r
        v = ctx.variables[inst].get(var)
        k = (float(ev["time"]) - t0) / h if ex["n_steps"] is not None else 0.0
        if v is None:
            ctx.add(f"{where}.variable", f"{inst} has no variable {var!r}{close(var, ctx.variables[inst])}")
        elif v.causality != "input" and not (v.causality == "parameter" and v.variability == "tunable"):
            kind = f"a {v.variability} parameter" if v.causality == "parameter" else f"an {v.causality}"
            ctx.add(f"{where}.variable", f"{ev['variable']} is {kind}; events set inputs and tunable parameters")
        elif (inst, var) in ctx.fed:
            ctx.add(f"{where}.variable", f"{ev['variable']} is connected (from {ctx.fed[(inst, var)]}); "
                                         f"an event would be overwritten")
        elif (problem := value_problem(v, ev["value"])) is not None:
            ctx.add(f"{where}.value", problem)
        elif ex["n_steps"] is not None and (not 0 <= k <= ex["n_steps"] or abs(k - round(k)) > 1e-9 * max(1.0, k)):
            ctx.add(f"{where}.time", f"{ev['time']} is not a communication point in [{t0}, {t1}]")
        else:
            out.append((int(round(k)), inst, var, ev["value"]))
    return out


def checks(cs: list, record: list, t0: float, ctx: Context) -> list[Check]:
    out = []
    for i, c in cs:
        name = c.get("name", f"check {i}")
        if "diverges_before" in c:
            out.append(Check(name, diverges_before=float(c["diverges_before"])))
            continue
        ref = c["variable"]
        if "." not in ref:
            if ref not in ctx.derived:
                known = f" ({', '.join(ctx.derived)})" if ctx.derived else " (this scenario has none)"
                ctx.add(f"checks[{i}].variable", f"{ref!r} is neither '<component>.<variable>' nor a derived "
                                                 f"signal{known}{close(ref, ctx.derived)}")
        else:
            r = ctx.resolve(ref, f"checks[{i}].variable")
            v = ctx.variables[r[0]].get(r[1]) if r is not None else None
            if v is not None and v.type == "String":
                ctx.add(f"checks[{i}].variable", f"{ref} is a String; a check takes a statistic of a number")
            elif r is not None and ref not in record:
                inst, var = r
                if v is not None:
                    record.append(ref)
                else:
                    ctx.add(f"checks[{i}].variable", f"{inst} has no variable {var!r}{close(var, ctx.variables[inst])}")
        window = tuple(c["window"]) if "window" in c else None
        if window and not (t0 <= window[0] < window[1]):
            ctx.add(f"checks[{i}].window", f"{list(window)} must be [t_a, t_b] with {t0} <= t_a < t_b")
        out.append(Check(name, ref, c["stat"], window, c.get("max"), c.get("min")))
    return out
