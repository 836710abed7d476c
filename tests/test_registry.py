"""Units register through entry points: flexrobot's three, and a toy unit installed from outside
flexrobot (a package and its dist-info on the path), which the registry, the FMU reference, the
build, the scenario loader and the direct engine then know without any other edit."""

import json
import os
import subprocess
import sys
import textwrap

import pytest

from flexrobot.contract import Registration, RegistryError, units
from flexrobot.contract import registry

TOY = textwrap.dedent('''
    """A unit from another package: y = gain * u."""
    from flexrobot.contract import Registration, Unit, Variable

    VARIABLES = (Variable("u", "input", "N.m", "the input"),
                 Variable("y", "output", "N.m", "gain times the input", depends_on_inputs=True),
                 Variable("gain", "parameter", "", "the gain", start=2.0, min=0.0))


    def check(values):
        return dict(values)


    class Gain(Unit):
        VARIABLES = VARIABLES

        def setup(self):
            pass

        def compute_initial_outputs(self):
            self.y[0] = self.values["gain"] * self.u[0]

        def step(self, t, h):
            self.y[0] = self.values["gain"] * self.u[0]


    REGISTRATION = Registration("ToyGain", "A gain from another package", variables="toygain:VARIABLES",
                                check="toygain:check", unit="toygain:Gain")
''')

SCENARIO = '''
name = "toy"
[experiment]
stop_time = 0.005
step_size = 0.001
[components.source]
fmu = "FlexibleSpaceRobot"
[components.gain]
fmu = "ToyGain"
parameters = { gain = 3.0 }
[[connections]]
from = "source.q_0"
to = "gain.u"
[output]
variables = ["source.q_0", "gain.y"]
'''


@pytest.fixture(scope="module")
def toy_path(tmp_path_factory):
    root = tmp_path_factory.mktemp("toy_install")
    (root / "toygain").mkdir()
    (root / "toygain" / "__init__.py").write_text(TOY)
    info = root / "toygain-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: toygain\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[flexrobot.units]\nToyGain = toygain:REGISTRATION\n")
    return root


def _python(code: str, toy_path, cwd=None) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(toy_path)}
    return subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300,
                          env=env, cwd=cwd)


def test_flexrobots_units_are_registered_by_their_entry_points():
    found = units()
    assert list(found) == sorted(["FlexibleSpaceRobot", "SlowRLC", "FastLQR"])
    assert all(isinstance(r, Registration) and r.model_identifier == mid for mid, r in found.items())
    assert found["SlowRLC"].unit == "flexrobot.controllers.units:SlowUnit" and found["SlowRLC"].package == "flexrobot"


def test_a_unit_from_another_package_is_registered_documented_built_and_run(toy_path, tmp_path):
    code = textwrap.dedent(f'''
        import json, zipfile
        from flexrobot.contract import units
        from flexrobot.cosim.build import build_fmus
        from flexrobot.fmus.reference import markdown
        from flexrobot.robot import run_scenario
        built = build_fmus({str(tmp_path / "fmus")!r})
        with zipfile.ZipFile(built["ToyGain"]) as z:
            bundled = sorted({{n.split("/")[1] for n in z.namelist() if n.startswith("resources/")}})
        direct = run_scenario({str(tmp_path / "toy.toml")!r}, engine="direct")
        fmus = run_scenario({str(tmp_path / "toy.toml")!r}, fmu_dir={str(tmp_path / "fmus")!r})
        print(json.dumps({{"units": list(units()), "built": sorted(built), "bundled": bundled,
                          "doc": "## ToyGain.fmu" in markdown(),
                          "runs": [[s["completed"], s["stop_reason"]] for s in (direct, fmus)]}}))
    ''')
    (tmp_path / "toy.toml").write_text(SCENARIO)
    proc = _python(code, toy_path, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.splitlines()[-1])
    assert "ToyGain" in out["units"] and "ToyGain" in out["built"] and out["doc"]
    assert "toygain" in out["bundled"] and "flexrobot" in out["bundled"]
    assert out["runs"] == [[True, "reached stop time"]] * 2


def test_the_toy_units_values_are_what_it_computes(toy_path, tmp_path):
    (tmp_path / "toy.toml").write_text(SCENARIO)
    code = textwrap.dedent(f'''
        import numpy as np
        from flexrobot.robot import run_scenario
        s = run_scenario({str(tmp_path / "toy.toml")!r}, engine="direct", out_dir={str(tmp_path / "out")!r},
                         plots=False)
        data = np.loadtxt({str(tmp_path / "out" / "results.csv")!r}, delimiter=",", skiprows=1)
        print(float(np.abs(data[:, 2] - 3.0 * data[:, 1]).max()))
    ''')
    proc = _python(code, toy_path, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert float(proc.stdout.split()[-1]) == 0.0  # y = gain u at every recorded step, exactly


def test_an_entry_point_that_is_not_a_registration_is_refused(monkeypatch):
    class Point:
        name, value = "Broken", "somewhere:THING"

        def load(self):
            return object()

    monkeypatch.setattr(registry, "entry_points", lambda group: [Point()])
    registry.units.cache_clear()
    try:
        with pytest.raises(RegistryError, match="Broken = somewhere:THING .* is not a Registration"):
            registry.units()
    finally:
        monkeypatch.undo()
        registry.units.cache_clear()
    assert "SlowRLC" in registry.units()
