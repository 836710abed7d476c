"""Compare the plant's model functions with those of another git revision, bit for bit.

    python bench/compare_rhs.py REV [--states N] [--time]

Loads ``plant/model.py`` and ``plant/params.py`` of revision REV (a commit, branch or tag of this
repository) as a separate package and evaluates both versions on N random states and inputs (the
distribution of tests/test_plant.py, velocities scaled by up to 3): ``state_derivative``, the
work-array kernel ``derivative_into`` of this tree with one work array for all the states (as an
integrator calls it), ``mass_matrix``, ``coriolis_vector``, ``coriolis_matrix`` and the plant
unit's derived outputs ``outputs``, each on its own. Prints, for each, the number of states where they differ
and the largest difference in units in the last place (ulp) of the largest entry of REV's value.
A change of the right-hand side that is meant to keep the arithmetic prints 0 differences. With
``--time``, also the cost of one right-hand side in both versions, inside compiled code and as
state_derivative from Python (best of 20 loops of 20 000 calls), and of one rk6 step of 1 ms with
the derived outputs, as the plant unit calls its kernel from Python (both versions' kernels in
turn, best of 20 loops of 2000 steps; REV's ``plant/integrate.py`` too, where its Integrator
takes the same arguments), which a shared machine's changes of speed reach alike.
"""

import argparse
import importlib
import subprocess
import sys
import tempfile
from pathlib import Path

import time

import numpy as np
from numba import njit

import flexrobot.plant as plant
from flexrobot.plant import integrate, model
from flexrobot.plant.declaration import DERIVED_OUTPUTS

ROOT = Path(__file__).resolve().parent.parent
OUTPUTS = [v.name for v in DERIVED_OUTPUTS]  #: the derived outputs, in their order


def load_revision(rev: str, where: Path):
    """plant/model.py and plant/params.py of rev as the package ``plant_<rev>`` in where."""
    name = "plant_" + "".join(c if c.isalnum() else "_" for c in rev)
    pkg = where / name
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    for f in ("model.py", "params.py", "integrate.py"):
        text = subprocess.run(["git", "-C", str(ROOT), "show", f"{rev}:plant/{f}"], check=True,
                              capture_output=True, text=True).stdout
        # outside the package; the plant's declaration is this tree's
        text = text.replace("from ..", "from flexrobot.").replace("from .declaration", "from flexrobot.plant.declaration")
        (pkg / f).write_text(text)
    sys.path.insert(0, str(where))
    return importlib.import_module(name + ".model")


def random_input(rng):
    x = np.zeros(model.N_X)
    x[0] = rng.normal(0, 0.02)
    x[1:4] = rng.uniform(-np.pi, np.pi, 3)
    x[4:8] = rng.normal(0, [0.02, 0.005, 0.02, 0.005])
    x[8:10] = x[2:4] + rng.normal(0, 0.05, 2)
    x[10:] = rng.normal(0, 0.5, 10) * rng.uniform(0, 3)
    x[[10, 14, 15, 16, 17]] *= 0.1
    return x, rng.normal(0, 5, 3)


def ulps(a, b) -> float:
    """The largest difference, in units in the last place of the largest entry of b."""
    return float(np.max(np.abs(a - b)) / np.spacing(np.max(np.abs(b))))


def revision_kernel(mod, name: str):
    """mod's kernel ``name`` (derivative_into, workspace, outputs), under its name before the
    kernels were public (_derivative, ...) in older revisions; None where it has neither."""
    return getattr(mod, name, None) or getattr(mod, {"derivative_into": "_derivative"}.get(name, "_" + name), None)


def _kernel_loop(mod):
    """A compiled loop of n right-hand sides of the model module mod (its derivative_into takes a
    workspace where it has one)."""
    derivative = revision_kernel(mod, "derivative_into")
    workspace = revision_kernel(mod, "workspace")
    if workspace is not None:

        @njit
        def loop(x, u, p, G, n):
            dx, ws, y = np.empty(x.size), workspace(), x.copy()
            for _ in range(n):
                derivative(y, u, p, G, dx, ws)
                y[11] += 1e-12 * dx[0]  # the next state depends on this one: nothing is hoisted
            return dx
    else:
        @njit
        def loop(x, u, p, G, n):
            dx, y = np.empty(x.size), x.copy()
            for _ in range(n):
                derivative(y, u, p, G, dx)
                y[11] += 1e-12 * dx[0]
            return dx
    return loop


def _best_of_20(fn, n) -> float:
    """Microseconds per call of fn(n) (n calls), best of 20."""
    fn(1)
    best = float("inf")
    for _ in range(20):
        t = time.perf_counter()
        fn(n)
        best = min(best, time.perf_counter() - t)
    return best / n * 1e6


def costs(mod, x, u, P) -> tuple[float, float]:
    """Microseconds per right-hand side inside compiled code and from Python."""
    loop = _kernel_loop(mod)

    def from_python(n):
        for _ in range(n):
            mod.state_derivative(0.0, x, u, P)

    return (_best_of_20(lambda n: loop(x, u, P.packed, P.gram, n), 20_000),
            _best_of_20(from_python, 20_000))


def rk6_steps(integrate_modules, P) -> list[float]:
    """Microseconds per rk6 step of 1 ms (derived outputs on) of each integrate module's kernel,
    called from Python as the plant unit calls it, the modules in turn, best of 20."""
    kernels = []
    for mod in integrate_modules:
        integ = mod.Integrator(P, "rk6", 1e-9, 1e-12, 1e-3, 1e-3)
        integ.derive_outputs(True)
        kernels.append((integ.kernel, integ.work))
    x0 = np.zeros(model.N_X + 5)
    x0[:model.N_X] = model.rest_state([0.1, 0.4, -0.3], [0.0, 0.2, 0.0])
    x0[[0, 4]] = 1e-3
    u = np.array([0.1, 0.5, -0.3])
    best = [float("inf")] * len(kernels)
    for _ in range(20):
        for i, (kernel, work) in enumerate(kernels):
            y = x0.copy()
            t = time.perf_counter()
            for _ in range(2000):
                kernel(y, u, 1e-3, work)
            best[i] = min(best[i], time.perf_counter() - t)
    return [b / 2000 * 1e6 for b in best]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="git revision to compare with, e.g. main or a commit")
    ap.add_argument("--states", type=int, default=2000, help="number of random states")
    ap.add_argument("--time", action="store_true", help="also the kernels' cost per call")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        old = load_revision(args.rev, Path(tmp))
        P_old = old.DEFAULT_PARAMS
        P = plant.DEFAULT_PARAMS
        p_old, G_old = P_old.packed, P_old.gram
        assert np.array_equal(p_old, P.packed) and np.array_equal(G_old, P.gram)
        rng = np.random.default_rng(20200101)
        out_new, out_old = np.empty(5), np.empty(5)
        names = ("state_derivative", "derivative_into, reused", "mass_matrix", "coriolis_vector",
                 "coriolis_matrix", *(f"outputs: {n}" for n in OUTPUTS))
        stats = {name: [0, 0.0] for name in names}
        ws, dx = model.workspace(), np.empty(model.N_X)
        for _ in range(args.states):
            x, u = random_input(rng)
            model.outputs(x, P.packed, P.gram, out_new)
            revision_kernel(old, "outputs")(x, p_old, G_old, out_old)
            model.derivative_into(x, u, P.packed, P.gram, dx, ws)
            reference = old.state_derivative(0.0, x, u, P_old)
            pairs = {
                "state_derivative": (plant.state_derivative(0.0, x, u), reference),
                "derivative_into, reused": (dx, reference),
                "mass_matrix": (plant.mass_matrix(x), old.mass_matrix(x, P_old)),
                "coriolis_vector": (plant.coriolis_vector(x), old.coriolis_vector(x, P_old)),
                "coriolis_matrix": (plant.coriolis_matrix(x), old.coriolis_matrix(x, P_old)),
                **{f"outputs: {n}": (out_new[i:i + 1], out_old[i:i + 1]) for i, n in enumerate(OUTPUTS)},
            }
            for name, (a, b) in pairs.items():
                if not np.array_equal(a, b):
                    stats[name][0] += 1
                    stats[name][1] = max(stats[name][1], ulps(a, b))
        print(f"this tree against {args.rev}, {args.states} random states:")
        for name, (n, worst) in stats.items():
            print(f"   {name:23s} differs at {n:5d} states, by at most {worst:g} ulp")
        if args.time:
            x, u = random_input(rng)
            print("one right-hand side, us per call:   in the kernel   from Python")
            for label, mod, params in (("this tree", model, P), (args.rev, old, P_old)):
                kernel, python = costs(mod, x, u, params)
                print(f"   {label:30s} {kernel:10.3f} {python:13.2f}")
            try:
                old_integrate = importlib.import_module(old.__name__.rsplit(".", 1)[0] + ".integrate")
                ours, theirs = rk6_steps([integrate, old_integrate], P)
            except (ImportError, AttributeError, TypeError) as exc:
                print(f"one rk6 step: not compared ({args.rev}'s integrator differs: {exc})")
            else:
                print(f"one rk6 step of 1 ms with the derived outputs, us, from Python: this tree {ours:.3f}, "
                      f"{args.rev} {theirs:.3f} ({ours / theirs - 1:+.1%})")


if __name__ == "__main__":
    main()
