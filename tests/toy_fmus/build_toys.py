"""Build the toy FMUs of tests/test_master.py: ``python build_toys.py DEST``.

Run in a fresh process (the session fixture does), so that pythonfmu's builder, which imports the
entry scripts and leaves this folder on sys.path, cannot pre-empt the module names the FMUs
import when the tests instantiate them.
"""
import contextlib
import io
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
BASE = HERE / "flexrobot_toy_base.py"
TOYS = {name: HERE / f"flexrobot_toy_{name.lower()}.py"
        for name in ("Mass", "Spring", "Integrator", "Stepper", "Copy", "Oscillator", "Affine", "Plant", "Typed")}
#: toys that save and restore their state (the others keep pythonfmu's default: they cannot)
WITH_STATE = ("Oscillator", "Affine", "Plant", "Typed")


def build(dest: Path) -> dict:
    from pythonfmu.builder import FmuBuilder

    from flexrobot.cosim.native import add_native_loader

    dest.mkdir(parents=True, exist_ok=True)
    out = {}
    for name, script in TOYS.items():
        with contextlib.redirect_stdout(io.StringIO()):
            out[name] = Path(FmuBuilder.build_FMU(script, dest=dest / f"{name}.fmu", project_files=[BASE],
                                                  canGetAndSetFMUstate=name in WITH_STATE))
    add_native_loader(out.values())  # as `flexrobot build` does: no heap corruption at exit
    return out


if __name__ == "__main__":
    for name, path in build(Path(sys.argv[1])).items():
        print(name, path)
