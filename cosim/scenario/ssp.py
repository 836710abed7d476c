"""SSP 1.0 export and import of scenarios (``flexrobot export SCENARIO --ssp OUT.ssp``).

Export writes a flat SSP 1.0 package, the form libcosim, ecos and fmpy.ssp accept unchanged
(docs/fmu-robustness.md)::

    OUT.ssp (zip)
      SystemStructure.ssd
      resources/<file>.fmu        every FMU the scenario uses, copied as built

SystemStructure.ssd holds, per component, an ``ssd:Component source="resources/X.fmu"`` with
``ssd:Connectors`` for every input and output and for every bound parameter, one
``ssd:ParameterBinding`` with an inline ``ssv:ParameterSet`` named ``default`` (the parameters the
scenario sets, typed as the FMU declares them: libcosim silently skips a parameter of the wrong
type); one ``ssd:Connection`` per expanded connection; and the ``ssd:DefaultExperiment`` (start,
stop) with the ``osp:FixedStepAlgorithm baseStepSize`` annotation libcosim takes its step from.

Only the parameters the scenario sets are bound: every other parameter keeps the FMU's own start
value, which is what our master uses too, so libcosim and ecos reproduce the run and an import
gives back exactly the scenario's parameters.

What SSP 1.0 cannot say (the Gauss-Seidel order, events, checks) is returned as warnings and also
kept, with the scenario's name, description and [output], in a ``org.flexrobot.scenario``
annotation that only flexrobot reads; other tools ignore it. Our master's Jacobi is the
algorithm of libcosim's and ecos' fixed-step masters; see docs/other-tools.md for how they
initialize.

Import (:func:`import_ssp`) returns scenario data in our TOML schema. The FMUs are extracted to a
cache folder next to the SSP (``.flexrobot-cache/<stem>-<hash>/``, or the temporary directory when
that is not writable), keyed by the content of the SSP. A component whose FMU is the FMU of a
registered unit *built from the flexrobot code installed now* (same model identifier, and the code
hash its entry script carries equals the hash of the imported code) maps back to the unit's name
(``fmu = "<model identifier>"``): it is then the same code, so running the unit in-process is
running that FMU, and the direct engine works. Any other FMU, including one of ours built from
other code, stays a path to its extracted copy.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import tempfile
import warnings
import zipfile
from pathlib import Path, PurePosixPath

from lxml import etree

from ...contract import ScenarioError, SSPWarning, catalogue, units, xml_value

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
    "fr": "urn:flexrobot:scenario",
}
SSD_NAME = "SystemStructure.ssd"
PARAMETER_SET = "default"  #: the name of every component's parameter set (ecos: init(parameter_set=...))
ANNOTATION_TYPE = "org.flexrobot.scenario"
OSP_ANNOTATION_TYPE = "com.opensimulationplatform"
_TYPES = ("Real", "Integer", "Boolean", "String")


def _q(prefix: str, name: str) -> str:
    return f"{{{NS[prefix]}}}{name}"


def _py_value(type_: str, text: str):
    if type_ == "Real":
        return float({"INF": "inf", "-INF": "-inf", "NaN": "nan"}.get(text, text))
    if type_ in ("Integer", "Enumeration"):
        return int(text)
    if type_ == "Boolean":
        return text.strip() in ("true", "1")
    return text


# ---- export -------------------------------------------------------------------------------------

def _variables(spec):
    if spec.builtin:
        return catalogue(spec.fmu)
    from ..components.fmu import load_description, variable_infos

    return variable_infos(load_description(Path(spec.fmu)))


#: the algorithm of the fixed-step masters that run SSPs (libcosim, ecos)
SSP_ALGORITHM = "jacobi"


def ssp_warnings(written, scenario) -> list[str]:
    """What of the scenario (``written``, as exported: ``scenario``) SSP 1.0 cannot carry to other
    tools, or what the export changed for them, one sentence each."""
    out = []
    if scenario.algorithm != SSP_ALGORITHM:
        out.append(f"experiment.algorithm = {scenario.algorithm!r} is not part of SSP 1.0: libcosim and ecos "
                   "run the SSP with their fixed-step Jacobi master (every component on the outputs of the "
                   "previous step, so controller -> plant values arrive one step later than under "
                   "Gauss-Seidel); their results match flexrobot's algorithm = 'jacobi', not this run")
    elif written.algorithm != SSP_ALGORITHM:
        told = ", ".join(f"{n}.{k} = {v}" for n, spec in scenario.components.items()
                         for k, v in spec.parameters.items() if written.components[n].parameters.get(k) != v)
        out.append("exported for the Jacobi masters of libcosim and ecos (every component on the outputs "
                   "of the previous step), not as the scenario's Gauss-Seidel: algorithm = 'jacobi'"
                   + (f", and the controllers predict across its delay: {told}" if told else "")
                   + " (--as-written exports the scenario unchanged)")
    foreign = [n for n, c in scenario.components.items() if not c.builtin]
    if scenario.initialization == "sequential" and foreign:
        out.append("experiment.initialization = 'sequential' (flexrobot's default) is not part of SSP "
                   "1.0: libcosim and ecos exchange values only while every component is still in "
                   f"initialization mode; unless {', '.join(foreign)} compute their outputs there (ours "
                   "do), the values at t0 differ; flexrobot reproduces the tools' runs with "
                   "initialization = 'simultaneous'")
    if scenario.events:
        n = len(scenario.events)
        out.append(f"{n} event{'s' if n > 1 else ''} ([[events]]) {'are' if n > 1 else 'is'} not part of "
                   f"SSP 1.0: kept in the flexrobot annotation for flexrobot, ignored by other tools "
                   f"(in libcosim, use its scenario file with an override action instead)")
    if scenario.checks:
        n = len(scenario.checks)
        out.append(f"{n} check{'s' if n > 1 else ''} ([[checks]]) {'are' if n > 1 else 'is'} not part of "
                   f"SSP 1.0: kept in the flexrobot annotation; only 'flexrobot run OUT.ssp' evaluates them")
    return out


def _annotation_payload(scenario) -> dict:
    data = scenario.data
    extra = {"format": 1, "name": scenario.name, "description": scenario.description,
             "algorithm": scenario.algorithm}
    if "initialization" in data.get("experiment", {}):
        extra["initialization"] = scenario.initialization
    for key in ("output", "events", "checks"):
        if key in data:
            extra[key] = data[key]
    return extra


def _resource_names(scenario, built: dict) -> dict:
    """component -> (source file, resources/<name>): one resource per distinct file."""
    by_file, taken, out = {}, set(), {}
    for name, spec in scenario.components.items():
        src = Path(built[spec.fmu] if spec.builtin else spec.fmu).resolve()
        if src not in by_file:
            stem, n = src.stem, 1
            res = f"{stem}.fmu"
            while res.lower() in taken:
                n += 1
                res = f"{stem}_{n}.fmu"
            taken.add(res.lower())
            by_file[src] = f"resources/{res}"
        out[name] = (src, by_file[src])
    return out


def build_ssd(scenario, sources: dict) -> etree._Element:
    """The SystemStructure.ssd tree of a loaded scenario; sources: component -> "resources/X.fmu"."""
    root = etree.Element(_q("ssd", "SystemStructureDescription"), nsmap=NS,
                         version="1.0", name=scenario.name)
    system = etree.SubElement(root, _q("ssd", "System"), name=scenario.name)
    if scenario.description:
        system.set("description", scenario.description)
    elements = etree.SubElement(system, _q("ssd", "Elements"))
    for name, spec in scenario.components.items():
        variables = _variables(spec)
        comp = etree.SubElement(elements, _q("ssd", "Component"), name=name,
                                type="application/x-fmu-sharedlibrary", source=sources[name])
        connectors = etree.SubElement(comp, _q("ssd", "Connectors"))
        for v in variables.values():
            kind = v.causality if v.causality in ("input", "output") else (
                "parameter" if v.causality == "parameter" and v.name in spec.parameters else None)
            type_ = "Integer" if v.type == "Enumeration" else v.type
            if kind is None or type_ not in _TYPES:
                continue
            conn = etree.SubElement(connectors, _q("ssd", "Connector"), name=v.name, kind=kind)
            etree.SubElement(conn, _q("ssc", type_))
        if spec.parameters:
            bindings = etree.SubElement(comp, _q("ssd", "ParameterBindings"))
            binding = etree.SubElement(bindings, _q("ssd", "ParameterBinding"))
            values = etree.SubElement(binding, _q("ssd", "ParameterValues"))
            pset = etree.SubElement(values, _q("ssv", "ParameterSet"), version="1.0", name=PARAMETER_SET)
            params = etree.SubElement(pset, _q("ssv", "Parameters"))
            for pname, value in spec.parameters.items():
                v = variables[pname]
                if v.items:  # an Enumeration is set as the Integer of its item, as FMI 2.0 does
                    value = dict(v.items).get(value, value)
                p = etree.SubElement(params, _q("ssv", "Parameter"), name=pname)
                type_ = v.type if v.type in _TYPES else "Integer"
                etree.SubElement(p, _q("ssv", type_), value=xml_value(value, type_))
    if scenario.connections:
        conns = etree.SubElement(system, _q("ssd", "Connections"))
        for c in scenario.connections:
            etree.SubElement(conns, _q("ssd", "Connection"), startElement=c.src, startConnector=c.output,
                             endElement=c.dst, endConnector=c.input)
    ex = etree.SubElement(root, _q("ssd", "DefaultExperiment"),
                          startTime=xml_value(scenario.start_time, "Real"),
                          stopTime=xml_value(scenario.stop_time, "Real"))
    anns = etree.SubElement(ex, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=OSP_ANNOTATION_TYPE)
    alg = etree.SubElement(ann, _q("osp", "Algorithm"))
    etree.SubElement(alg, _q("osp", "FixedStepAlgorithm"), baseStepSize=xml_value(scenario.step_size, "Real"))
    anns = etree.SubElement(root, _q("ssd", "Annotations"))
    ann = etree.SubElement(anns, _q("ssc", "Annotation"), type=ANNOTATION_TYPE)
    payload = etree.SubElement(ann, _q("fr", "Scenario"), encoding="application/json")
    payload.text = json.dumps(_annotation_payload(scenario), sort_keys=True)
    return root


def export_ssp(source, out_path, *, overrides: dict | None = None, fmu_dir=None,
               emit_warnings: bool = True, as_written: bool = False, load=None, notify=None) -> list[str]:
    """Write the scenario (a path or dict, with overrides) as an SSP 1.0 package at out_path and
    return the warnings (what other tools will not see); they are also issued as
    :class:`SSPWarning` unless ``emit_warnings`` is false.

    The SSP is made for the hosts that run SSPs, whose fixed-step masters are Jacobi (libcosim,
    ecos): it says ``algorithm = "jacobi"``, and every controller with an ``input_delay``
    parameter the scenario leaves unset gets the delay of that master (the slow controller 2 steps,
    the fast one 1), so that it predicts across it. ``as_written`` exports the scenario unchanged.
    ``load(source, overrides)`` reads the scenario (default :func:`.load.load_scenario`; the
    robot's loader, which tells the controllers their host's delay, for its scenarios).
    Built-in FMUs come from ``fmu_dir`` (default build/fmus), built first where missing or stale
    (``notify(message)`` told).
    Raises ScenarioError for an invalid scenario.
    """
    from .load import load_scenario

    load = load or load_scenario
    jacobi = {} if as_written else {"experiment.algorithm": SSP_ALGORITHM}
    scenario = load(source, {**(overrides or {}), **jacobi})
    written = scenario if as_written else load(source, overrides)
    built = {}
    if any(s.builtin for s in scenario.components.values()):
        from ..build import DEFAULT_OUT, ensure_fmus

        built = ensure_fmus(fmu_dir or DEFAULT_OUT, notify)
    resources = _resource_names(scenario, built)
    root = build_ssd(scenario, {n: r for n, (_, r) in resources.items()})
    xml = etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)
    out = Path(out_path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(f".{out.name}.tmp{os.getpid()}")
    try:
        with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
            z.writestr(SSD_NAME, xml)
            for src, res in sorted(set(resources.values()), key=lambda x: x[1]):
                z.write(src, res, compress_type=zipfile.ZIP_STORED)  # FMUs are zips already
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    found = ssp_warnings(written, scenario)
    if emit_warnings:
        for w in found:
            warnings.warn(w, SSPWarning, stacklevel=2)
    return found


# ---- import -------------------------------------------------------------------------------------

def _cache_root(ssp: Path, digest: str) -> Path:
    name = f"{ssp.stem}-{digest[:16]}"
    for base in (ssp.resolve().parent / ".flexrobot-cache", Path(tempfile.gettempdir()) / "flexrobot-ssp-cache"):
        try:
            base.mkdir(parents=True, exist_ok=True)
            probe = base / f".probe{os.getpid()}"
            probe.touch()
            probe.unlink()
            return base / name
        except OSError:
            continue
    raise OSError(f"{ssp}: no writable folder to extract the FMUs to")


def _extract(ssp: Path, members: list[str]) -> Path:
    """The cache folder holding the given archive members (extracted once per SSP content)."""
    digest = hashlib.sha256(ssp.read_bytes()).hexdigest()
    dest = _cache_root(ssp, digest)
    if all((dest / m).is_file() for m in members):
        return dest
    tmp = Path(tempfile.mkdtemp(prefix=".extract-", dir=dest.parent))
    try:
        with zipfile.ZipFile(ssp) as z:
            for m in members:
                z.extract(m, tmp)
        if dest.exists():
            shutil.rmtree(dest, ignore_errors=True)
        os.replace(tmp, dest)
    except OSError:
        if not all((dest / m).is_file() for m in members):  # not another process's finished copy
            raise
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return dest


def builtin_of(fmu_path: Path) -> str | None:
    """The built-in model identifier when the FMU is one of ours built from the code imported now."""
    from ...fmus.adapter import imported_code

    try:
        with zipfile.ZipFile(fmu_path) as z:
            md = etree.fromstring(z.read("modelDescription.xml"))
            cs = md.find("CoSimulation")
            mid = cs.get("modelIdentifier") if cs is not None else None
            if mid not in units():
                return None
            script = z.read(f"resources/flexrobot_fmu_{mid}.py").decode("utf-8", "replace")
    except (KeyError, OSError, zipfile.BadZipFile, etree.XMLSyntaxError):
        return None
    found = re.search(r'^\s*CODE_HASH\s*=\s*"([0-9a-f]{64})"', script, re.M)
    if found is None:
        return None
    if found.group(1) != imported_code()[0]:
        warnings.warn(f"{fmu_path.name}: a {mid} FMU built from other flexrobot code (hash "
                      f"{found.group(1)[:12]}, installed {imported_code()[0][:12]}): imported as a path, "
                      f"and it will refuse to run in a process that imported the installed flexrobot",
                      SSPWarning, stacklevel=3)
        return None
    return mid


def _parameter_set(node, origin, problems) -> dict:
    params = {}
    for p in node.iterfind("ssv:Parameters/ssv:Parameter", NS):
        typed = [c for c in p if isinstance(c.tag, str) and etree.QName(c).localname in _TYPES + ("Enumeration",)]
        if not typed or typed[0].get("value") is None:
            problems.append(f"parameter {p.get('name')!r}: no typed value")
            continue
        type_ = etree.QName(typed[0]).localname
        try:
            params[p.get("name")] = _py_value(type_, typed[0].get("value"))
        except ValueError:
            problems.append(f"parameter {p.get('name')!r}: {typed[0].get('value')!r} is not a valid {type_}")
    return params


def import_ssp(path) -> dict:
    """Scenario data (our TOML schema) from an SSP 1.0 package (.ssp), for load_scenario.

    Reads the components, their parameter bindings (inline or .ssv files in the archive; of
    several sets the one named ``default``, else the first), the connections and the default
    experiment (step from libcosim's baseStepSize); name, description, algorithm, [output],
    events and checks from the flexrobot annotation when present. An SSP without the annotation
    runs under ``algorithm = "jacobi"``, which is what it means in libcosim and ecos. Raises
    ScenarioError for what is not supported (nested systems, system connectors, transformations
    on connections, non-FMU components).
    """
    ssp = Path(path)
    origin = str(ssp)
    try:
        z = zipfile.ZipFile(ssp)
    except (OSError, zipfile.BadZipFile) as exc:
        raise ScenarioError(origin, [f"not an SSP package ({exc})"]) from exc
    problems: list[str] = []
    with z:
        root, system = _ssd(z, origin)
        extra = _annotation(root, problems)
        components = _components(system, z, origin, problems)
        connections = _connections(system, problems)
        experiment = _experiment(root, extra)
        if problems:
            raise ScenarioError(origin, problems)
        cache = _extract(ssp, sorted({c["member"] for c in components.values()}))
    data = {"name": extra.get("name") or _safe_name(root.get("name") or ssp.stem),
            "description": extra.get("description", system.get("description", "")),
            "experiment": experiment, "components": {}}
    for name, comp in components.items():
        fmu_path = cache / comp["member"]
        mid = builtin_of(fmu_path)
        entry = {"fmu": mid or str(fmu_path)}
        if comp["parameters"]:
            entry["parameters"] = _item_names(comp["parameters"], mid, fmu_path)
        data["components"][name] = entry
    if connections:
        data["connections"] = [{"from": c["from"], "to": c["to"][0] if len(c["to"]) == 1 else c["to"]}
                               for c in connections]
    for key in ("output", "events", "checks"):
        if key in extra:
            data[key] = extra[key]
    return data


def _ssd(z: zipfile.ZipFile, origin: str):
    """(root, system) of the package's SystemStructure.ssd; ScenarioError if it is not one."""
    if SSD_NAME not in z.namelist():
        raise ScenarioError(origin, [f"no {SSD_NAME} in the package"])
    try:
        root = etree.fromstring(z.read(SSD_NAME))
    except etree.XMLSyntaxError as exc:
        raise ScenarioError(origin, [f"{SSD_NAME}: not valid XML ({exc})"]) from exc
    if root.tag != _q("ssd", "SystemStructureDescription"):
        raise ScenarioError(origin, [f"{SSD_NAME}: not an SSP 1.0 system structure description"])
    system = root.find("ssd:System", NS)
    if system is None:
        raise ScenarioError(origin, [f"{SSD_NAME}: no ssd:System"])
    return root, system


def _annotation(root, problems: list) -> dict:
    """What only flexrobot reads: the org.flexrobot.scenario annotation ({} without one)."""
    for ann in root.iterfind("ssd:Annotations/ssc:Annotation", NS):
        if ann.get("type") == ANNOTATION_TYPE:
            node = ann.find("fr:Scenario", NS)
            try:
                return json.loads(node.text or "{}") if node is not None else {}
            except ValueError:
                problems.append(f"annotation {ANNOTATION_TYPE}: not valid JSON")
    return {}


def _components(system, z: zipfile.ZipFile, origin: str, problems: list) -> dict:
    """name -> {"member": FMU file in the package, "parameters": {...}} of every component."""
    names = set(z.namelist())
    out = {}
    for el in system.iterfind("ssd:Elements/*", NS):
        local, name = etree.QName(el).localname, el.get("name")
        src = el.get("source", "")
        member = str(PurePosixPath(src.removeprefix("./")))
        if local != "Component":
            problems.append(f"element {name!r}: ssd:{local} is not supported (a flat system of FMU components only)")
        elif el.get("type", "application/x-fmu-sharedlibrary") != "application/x-fmu-sharedlibrary":
            problems.append(f"component {name!r}: type {el.get('type')!r} is not an FMU")
        elif "://" in src or src.startswith("/") or member not in names:
            problems.append(f"component {name!r}: source {src!r} is not a file in the package")
        else:
            out[name] = {"member": member, "parameters": _bindings(el, name, z, origin, problems)}
    return out


def _bindings(el, name: str, z: zipfile.ZipFile, origin: str, problems: list) -> dict:
    """The parameter values of a component's bindings (the set named ``default``, else the first)."""
    params = {}
    for b in el.iterfind("ssd:ParameterBindings/ssd:ParameterBinding", NS):
        if b.get("prefix"):
            problems.append(f"component {name!r}: parameter binding prefixes are not supported")
        if b.get("source"):
            ssv = str(PurePosixPath(b.get("source").removeprefix("./")))
            if ssv not in z.namelist():
                problems.append(f"component {name!r}: parameter file {b.get('source')!r} is not in the package")
                continue
            sets = [etree.fromstring(z.read(ssv))]
        else:
            sets = list(b.iterfind("ssd:ParameterValues/ssv:ParameterSet", NS))
        if sets:
            chosen = next((s for s in sets if s.get("name") == PARAMETER_SET), sets[0])
            params.update(_parameter_set(chosen, origin, problems))
    return params


def _connections(system, problems: list) -> list[dict]:
    """[{"from": "a.x", "to": ["b.u", ...]}] of the system's connections, in order."""
    out = []
    for c in system.iterfind("ssd:Connections/ssd:Connection", NS):
        src = f"{c.get('startElement')}.{c.get('startConnector')}"
        dst = f"{c.get('endElement')}.{c.get('endConnector')}"
        if c.get("startElement") is None or c.get("endElement") is None:
            problems.append(f"connection to {c.get('endConnector')!r}: connectors of the system itself are not supported")
        elif c.find("ssc:LinearTransformation", NS) is not None or c.find("ssc:MapTransformation", NS) is not None:
            problems.append(f"connection {src} -> {dst}: transformations are not supported")
        elif out and out[-1]["from"] == src:
            out[-1]["to"].append(dst)
        else:
            out.append({"from": src, "to": [dst]})
    return out


def _experiment(root, extra: dict) -> dict:
    """The [experiment] table: the default experiment, libcosim's step, our algorithm."""
    experiment = {}
    ex = root.find("ssd:DefaultExperiment", NS)
    if ex is not None:
        for attr, key in (("startTime", "start_time"), ("stopTime", "stop_time")):
            if ex.get(attr) is not None:
                experiment[key] = float(ex.get(attr))
        for ann in ex.iterfind("ssd:Annotations/ssc:Annotation", NS):
            fixed = ann.find("osp:Algorithm/osp:FixedStepAlgorithm", NS) if ann.get("type") == OSP_ANNOTATION_TYPE else None
            if fixed is not None and fixed.get("baseStepSize") is not None:
                experiment["step_size"] = float(fixed.get("baseStepSize"))
    # without our annotation: what the SSP means in libcosim and ecos (docs/other-tools.md)
    experiment["algorithm"] = extra.get("algorithm", SSP_ALGORITHM)
    if "initialization" in extra or not extra:
        experiment["initialization"] = extra.get("initialization", "simultaneous")
    return experiment


def _item_names(params: dict, mid: str | None, fmu_path: Path) -> dict:
    """The parameters with each Enumeration value (an Integer in SSP) as its item's name."""
    if mid:
        variables = catalogue(mid)
    else:
        from ..components.fmu import load_description, variable_infos

        variables = variable_infos(load_description(fmu_path))
    out = {}
    for name, value in params.items():
        v = variables.get(name)
        names = {x: n for n, x in v.items} if v is not None and v.items else {}
        out[name] = names.get(value, value) if isinstance(value, int) else value
    return out


def _safe_name(name: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", name).strip("-") or "ssp"


# ---- validation (for the tests and for users) ------------------------------------------------------

def schema_dir() -> Path:
    """fmpy's copy of the SSP 1.0 schemas."""
    import fmpy

    return Path(fmpy.__file__).parent / "ssp" / "schema"


def validate_ssd(xml: bytes) -> list[str]:
    """Problems of an SSD against the SSP 1.0 schemas (the SSD, and each inline ParameterSet against
    SystemStructureParameterValues.xsd, which the SSD schema leaves to lax validation); [] if valid."""
    root = etree.fromstring(xml)
    problems = []
    for schema_file, nodes in (("SystemStructureDescription.xsd", [root]),
                               ("SystemStructureParameterValues.xsd", root.findall(".//ssv:ParameterSet", NS))):
        schema = etree.XMLSchema(etree.parse(str(schema_dir() / schema_file)))
        for node in nodes:
            if not schema.validate(etree.ElementTree(node) if node is root else etree.fromstring(etree.tostring(node))):
                problems += [f"{schema_file}: line {e.line}: {e.message}" for e in schema.error_log]
    return problems
