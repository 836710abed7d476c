"""The layers of docs/architecture.md: the public API, light imports, one error tree, imports
that go down only (no exceptions), a generic master that names no unit of ours, small
functions, observers, and the command line's error contract."""

import ast
import importlib
import inspect
import pkgutil
import subprocess
import sys
from pathlib import Path

import pytest

import flexrobot.cosim as cosim
from flexrobot import cli
from flexrobot.contract import FlexrobotError

ROOT = Path(__file__).parents[1]
#: package -> the flexrobot packages it may import (docs/architecture.md): the layers, bottom
#: first; the generic master (cosim) and the pictures (visuals) know neither each other nor the
#: controllers, and the master knows no physics. Every package may read the shipped scenarios.
ALLOWED = {
    "contract": set(),
    "plant": {"contract"},
    "controllers": {"contract", "plant"},
    "fmus": {"contract"},
    "cosim": {"contract", "fmus"},
    "visuals": {"contract", "plant"},
    "robot": {"contract", "plant", "controllers", "fmus", "cosim", "visuals"},
    "sweeps": {"contract", "cosim", "robot", "visuals"},
    "cli": {"contract", "plant", "controllers", "fmus", "cosim", "visuals", "robot", "sweeps"},
}
PACKAGES = tuple(ALLOWED)
#: our units, which the generic master (cosim) and the contract never name in code
MODEL_IDENTIFIERS = ("FlexibleSpaceRobot", "SlowRLC", "FastLQR")


def _sources():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield package, path


def test_public_api_and_validation_import_neither_fmpy_nor_numba():
    code = ("import sys\n"
            "from flexrobot.cosim import load_scenario, ScenarioError, Scenario, Master\n"
            "from flexrobot.cosim import Connection, shipped_scenarios\n"
            "from flexrobot.robot import run_scenario, load_scenario as load_robot_scenario\n"
            "for name in shipped_scenarios():\n"
            "    load_robot_scenario(name)\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'fmpy', 'numba', 'pythonfmu', 'matplotlib'}))\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[]"


def test_public_names_resolve():
    for name in cosim.__all__:
        assert getattr(cosim, name) is not None, name
    assert cosim.ScenarioError.__module__ == "flexrobot.contract.errors"


def test_every_exception_class_derives_from_flexrobot_error():
    found = []
    for package in PACKAGES:
        pkg = importlib.import_module(f"flexrobot.{package}")
        modules = [pkg] + [importlib.import_module(m.name) for m in
                           pkgutil.walk_packages(pkg.__path__, f"flexrobot.{package}.")
                           if not m.name.endswith("__main__")]
        for module in modules:
            for _, obj in inspect.getmembers(module, inspect.isclass):
                if issubclass(obj, BaseException) and obj.__module__.startswith("flexrobot."):
                    found.append(obj)
    assert len(set(found)) >= 14
    assert [c for c in found if not issubclass(c, FlexrobotError)] == []


def test_imports_go_down_only():
    wrong = []
    for package, path in _sources():
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and node.level:
                depth = len(path.relative_to(ROOT / package).parts) - 1  # folders below the package
                if node.level > depth + 1:  # leaves the package: ..<other> or deeper
                    target = (node.module or "").split(".")[0]
                    if target and target not in ALLOWED[package] | {package, "scenarios"}:
                        wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {target}")
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for n in names:
                    parts = n.split(".")
                    if parts[0] == "flexrobot" and len(parts) > 1 and parts[1] not in ALLOWED[package] | {package, "scenarios"}:
                        if "{" not in n:  # a template of a generated file
                            wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {n}")
    assert wrong == []


def test_the_layers_have_no_cycle_and_every_package_folder_is_in_one():
    placed: list[str] = []
    while len(placed) < len(ALLOWED):  # take the packages whose imports are all placed
        ready = [p for p, deps in ALLOWED.items() if p not in placed and deps <= set(placed)]
        assert ready, f"a cycle among {set(ALLOWED) - set(placed)}"
        placed += ready
    folders = {p.parent.name for p in ROOT.glob("*/__init__.py")} - {"scenarios", "tests", "bench"}
    assert folders == set(PACKAGES)


def _code_strings(tree):
    """String constants of a module that are not docstrings."""
    docs = {id(node.body[0].value) for node in ast.walk(tree)
            if isinstance(node, (ast.Module, ast.ClassDef, ast.FunctionDef, ast.AsyncFunctionDef))
            and node.body and isinstance(node.body[0], ast.Expr) and isinstance(node.body[0].value, ast.Constant)}
    return [n for n in ast.walk(tree) if isinstance(n, ast.Constant) and isinstance(n.value, str) and id(n) not in docs]


def test_the_master_and_the_contract_name_no_unit_and_no_package_above_them():
    wrong = []
    for package, path in _sources():
        if package not in ("contract", "cosim"):
            continue
        tree = ast.parse(path.read_text())
        names = [n.id for n in ast.walk(tree) if isinstance(n, ast.Name)]
        for node in _code_strings(tree):
            named = [m for m in MODEL_IDENTIFIERS if m in node.value]
            named += [f"flexrobot.{p}" for p in PACKAGES if f"flexrobot.{p}" in node.value
                      and p not in ALLOWED[package] | {package}]
            wrong += [f"{path.relative_to(ROOT)}:{node.lineno} names {n}" for n in named]
        wrong += [f"{path.relative_to(ROOT)} names {n}" for n in names if n in MODEL_IDENTIFIERS]
    assert wrong == []


def _imported_modules() -> set[str]:
    """The top-level modules the package imports, anywhere in its code."""
    found = set()
    for _, path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                found |= {a.name.split(".")[0] for a in node.names}
            elif isinstance(node, ast.ImportFrom) and not node.level and node.module:
                found.add(node.module.split(".")[0])
    return found


def test_every_third_party_module_imported_is_a_declared_dependency():
    import re
    from importlib.metadata import packages_distributions

    from flexrobot.cosim.scenario.load import tomllib

    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    requirements = project["dependencies"] + [r for extra in project["optional-dependencies"].values() for r in extra]
    declared = {re.split(r"[<>=!~;\[ ]", r, maxsplit=1)[0].lower().replace("_", "-") for r in requirements}
    distributions = packages_distributions()
    third_party = sorted(m for m in _imported_modules() - set(sys.stdlib_module_names) - {"flexrobot"})
    undeclared = [f"{m} ({', '.join(distributions.get(m, ['not installed']))})" for m in third_party
                  if not {d.lower().replace("_", "-") for d in distributions.get(m, [m])} & declared]
    assert undeclared == []


def test_no_function_is_longer_than_80_lines():
    long = []
    for _, path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 80:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n} lines)")
    assert long == []


def test_no_module_imports_another_modules_private_names():
    """A name with a leading underscore is its module's own: what another module uses is public."""
    private = []
    for _, path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                names = [a.name for a in node.names if a.name.startswith("_") and not a.name.startswith("__")]
                if names:
                    private.append(f"{path.relative_to(ROOT)}:{node.lineno} {', '.join(names)}")
    assert private == []


@pytest.mark.slow
def test_observers_see_every_phase():
    from flexrobot.cosim.master import Observer
    from flexrobot.robot.paper import paper_system

    class Count(Observer):
        def __init__(self):
            self.calls = []

        def initialized(self, master, t0):
            self.calls.append(("initialized", t0, master.get("plant", ["q_0"])[0]))

        def step_complete(self, master, k, t):
            self.calls.append(("step", k, t))

        def finished(self, master, result):
            self.calls.append(("finished", result.completed, result.steps))

    comps, conns = paper_system()
    obs = Count()
    result = cosim.Master(comps, conns, observers=[obs]).run(0.0, 0.005, 1e-3, {})
    assert result.completed and result.recording is None
    assert obs.calls[0] == ("initialized", 0.0, 1.9)
    assert [c[1] for c in obs.calls[1:-1]] == [0, 1, 2, 3, 4]
    assert obs.calls[-2][2] == pytest.approx(0.005, abs=1e-15)
    assert obs.calls[-1] == ("finished", True, 5)


def test_cli_internal_error_is_one_line_exit_1_and_a_traceback_with_debug(monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr("flexrobot.robot.run.run_scenario", broken)
    assert cli.main(["run", "paper-ilrci", "--engine", "direct"]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert err == ["internal error (RuntimeError): a bug (--debug shows the traceback)"]
    with pytest.raises(RuntimeError, match="a bug"):
        cli.main(["run", "paper-ilrci", "--engine", "direct", "--debug"])


def test_cli_user_error_exits_2_with_or_without_debug(capsys):
    for argv in (["run", "paper-ilrci", "--set", "slow.Qs_ddelta=-1"],
                 ["--debug", "run", "paper-ilrci", "--set", "slow.Qs_ddelta=-1"],
                 ["run", "paper-ilrci", "--set", "slow.Qs_ddelta=-1", "--debug"]):
        assert cli.main(argv) == 2, argv
        err = capsys.readouterr().err
        assert "error: " in err and "--set slow.Qs_ddelta=-1: -1 is below the minimum 0" in err
