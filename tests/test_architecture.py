"""The layers of docs/architecture.md: the public API, light imports, one error tree, imports
that go down only, small functions, observers, and the command line's error contract."""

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
PACKAGES = tuple(p for p in ("contract", "plant", "controllers", "fmus", "cosim", "visuals", "sweeps", "cli")
                 if (ROOT / p / "__init__.py").is_file())
#: package -> the flexrobot packages it may import (docs/architecture.md)
ALLOWED = {
    "contract": set(),
    "plant": {"contract"},
    "controllers": {"contract", "plant"},
    "fmus": {"contract"},
    "cosim": {"contract", "plant", "controllers", "fmus", "visuals", "scenarios"},
    "visuals": {"contract", "plant", "controllers", "cosim"},
    "sweeps": {"contract", "plant", "controllers", "cosim", "visuals", "scenarios"},
    "cli": {"contract", "plant", "controllers", "fmus", "cosim", "visuals", "sweeps", "scenarios"},
}


def _sources():
    for package in PACKAGES:
        for path in sorted((ROOT / package).rglob("*.py")):
            yield package, path


def test_public_api_and_validation_import_neither_fmpy_nor_numba():
    code = ("import sys\n"
            "from flexrobot.cosim import run_scenario, load_scenario, ScenarioError, Scenario, Master\n"
            "from flexrobot.cosim import Connection, shipped_scenarios\n"
            "for name in shipped_scenarios():\n"
            "    load_scenario(name)\n"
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
                    if target and target not in ALLOWED[package] | {package}:
                        wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {target}")
            elif isinstance(node, (ast.Import, ast.ImportFrom)):
                names = [a.name for a in node.names] if isinstance(node, ast.Import) else [node.module or ""]
                for n in names:
                    parts = n.split(".")
                    if parts[0] == "flexrobot" and len(parts) > 1 and parts[1] not in ALLOWED[package] | {package}:
                        if "{" not in n:  # a template of a generated file
                            wrong.append(f"{path.relative_to(ROOT)}:{node.lineno} imports {n}")
    assert wrong == []


def test_no_function_is_longer_than_80_lines():
    long = []
    for _, path in _sources():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                n = node.end_lineno - node.lineno + 1
                if n > 80:
                    long.append(f"{path.relative_to(ROOT)}:{node.lineno} {node.name} ({n} lines)")
    assert long == []



@pytest.mark.slow
def test_observers_see_every_phase():
    from flexrobot.cosim.master import Observer
    from flexrobot.cosim.paper import paper_system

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

    monkeypatch.setattr("flexrobot.cosim.run.run_scenario", broken)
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
        assert "error: " in err and "slow.Qs_ddelta (override): -1 is below the minimum 0" in err
