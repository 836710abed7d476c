"""Plant benchmark (run by hand; tests/test_plant.py runs it with --quick so that it keeps working).

    python bench/bench_plant.py [--quick]

Prints where the plant's time goes, part by part, so that a change can be judged by them:

1. the right-hand side ``state_derivative``: per call from Python, and inside the compiled kernel
   (a compiled loop over the work-array kernel ``derivative_into``), and the plant unit's derived
   outputs (``outputs`` from Python, ``outputs_into`` on one work array inside: sigma, end
   effector, E_total);
2. one 1 ms macro step of each integrator, on the free vibration below: right-hand-side
   evaluations per step, microseconds inside the kernel (a compiled loop over macro steps), from
   Python (``Integrator.advance``) and as the plant unit's ``do_step`` (inputs, step, outputs);
3. the paper's 20 s open-loop horizon at a 1 ms communication step (``simulate``), and the error
   against a tight reference over 5 s (max coordinate error, rad and m) with the relative energy
   drift: the numbers of the table in docs/plant.md.

The free vibration: the paper's pose with an initial deformation and velocity, no input, as in
tests/test_plant.py. Wall times are the best of several repeats (the machine is shared).
``--quick`` runs every part once on short horizons (numbers not meant to be read).
"""

import argparse
import timeit

import numpy as np
from numba import njit

import flexrobot.plant as plant
from flexrobot.plant import integrate, model
from flexrobot.plant.plantunit import PlantUnit

X0 = plant.INITIAL_STATE.copy()
X0[[0, 4, 5, 6, 7, 8, 9]] += [0.01, 0.01, 0.002, 0.005, 0.001, 0.05, -0.05]
X0[10:14] = [0.02, 0.1, -0.2, 0.3]
U = np.zeros(3)
H = 1e-3
P = plant.DEFAULT_PARAMS

#: (label, Integrator settings): the methods of docs/plant.md
METHODS = [
    ("rk6, one step per 1 ms (default)", dict(method="rk6")),
    ("dopri5, rtol 1e-9, atol 1e-12", dict(method="dopri5")),
    ("dopri5, rtol 1e-7, atol 1e-10", dict(method="dopri5", rtol=1e-7, atol=1e-10)),
    ("rk4, substep <= 0.25 ms", dict(method="rk4")),
    ("rk4, substep <= 0.5 ms", dict(method="rk4", max_substep=5e-4)),
    ("rk4, one step per 1 ms", dict(method="rk4", max_substep=1e-3)),
]
TIGHT = dict(method="dopri5", rtol=1e-12, atol=1e-15)


def best_of(n_repeat, fn):
    return min(timeit.repeat(fn, number=1, repeat=n_repeat))


@njit(cache=True)
def _rhs_loop(x, u, p, G, n):
    """n right-hand sides inside compiled code, inlined as rk6's kernel has it (the state nudged
    so nothing is hoisted)."""
    dx = np.empty(model.N_X)
    ws = model.workspace()
    y = x.copy()
    for _ in range(n):
        model.rhs_inlined(y, u, p, G, dx, ws)
        y[model.N_Q + 1] += 1e-12 * dx[0]
    return dx


@njit(cache=True)
def _outputs_loop(x, p, G, n):
    """n derived outputs inside compiled code, on one work array as the step's kernel has them."""
    out = np.empty(5)
    ws = model.workspace()
    y = x.copy()
    for _ in range(n):
        model.outputs_into(y, p, G, out, ws)
        y[model.N_Q + 1] += 1e-12 * out[4]
    return out


@njit(cache=True)
def _kernel_loop(kernel, x, u, h, work, n):
    """n macro steps of h with an integrator's kernel inside compiled code from x; returns the
    last state and the right-hand sides evaluated (dopri5 counts them in its work array)."""
    x = x.copy()
    evaluations = 0.0
    for _ in range(n):
        kernel(x, u, h, work)
        evaluations += work[integrate.W_SET + integrate.S_EVALUATIONS]
    return x, evaluations


def kernel_macro_step(settings, n, repeat):
    """(us per macro step inside compiled code, RHS evaluations per macro step) over n steps."""
    integ = plant.Integrator(**settings)
    kernel = integrate.KERNELS[integ.method]  # the dispatcher: compiled code calls it directly
    _kernel_loop(kernel, X0, U, H, plant.Integrator(**settings).work, 1)
    wall = best_of(repeat, lambda: _kernel_loop(kernel, X0, U, H, plant.Integrator(**settings).work, n))
    if integ.method == "dopri5":
        return wall / n * 1e6, _kernel_loop(kernel, X0, U, H, integ.work, n)[1] / n
    max_substep = integ.rk6_max_substep if integ.method == "rk6" else integ.max_substep
    return wall / n * 1e6, (7 if integ.method == "rk6" else 4) * integrate.substeps(H, max_substep)


def python_macro_step(settings, n, repeat):
    """us per Integrator.advance call and per PlantUnit.do_step, over n macro steps."""
    def advance():
        integ, x = plant.Integrator(**settings), X0
        for _ in range(n):
            x = integ.advance(x, U, H)

    def do_step():
        unit = PlantUnit(integrator=settings["method"],
                         **{k: v for k, v in settings.items() if k != "method"},
                         **{name + "_start": float(v) for name, v in zip(plant.STATE_NAMES, X0)})
        unit.initialize(0.0)
        for k in range(n):
            unit.do_step(k * H, H)

    advance()
    do_step()
    return best_of(repeat, advance) / n * 1e6, best_of(repeat, do_step) / n * 1e6


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="every part once, short horizons")
    args = ap.parse_args(argv)
    repeat = 1 if args.quick else 10
    n_calls = 1_000 if args.quick else 100_000
    n_steps = 50 if args.quick else 2_000
    horizon, t_err = (0.05, 0.05) if args.quick else (20.0, 5.0)

    print("1. right-hand side and derived outputs")
    plant.state_derivative(0.0, X0, U)
    wall = best_of(repeat, lambda: [plant.state_derivative(0.0, X0, U) for _ in range(n_calls)])
    _rhs_loop(X0, U, P.packed, P.gram, 1)
    kernel = best_of(repeat, lambda: _rhs_loop(X0, U, P.packed, P.gram, n_calls))
    print(f"   state_derivative: {wall / n_calls * 1e6:6.2f} us per call from Python, "
          f"{kernel / n_calls * 1e6:6.3f} us in the kernel")
    out = np.empty(5)
    model.outputs(X0, P.packed, P.gram, out)
    wall = best_of(repeat, lambda: [model.outputs(X0, P.packed, P.gram, out) for _ in range(n_calls)])
    _outputs_loop(X0, P.packed, P.gram, 1)
    kernel = best_of(repeat, lambda: _outputs_loop(X0, P.packed, P.gram, n_calls))
    print(f"   outputs:         {wall / n_calls * 1e6:6.2f} us per call from Python, "
          f"{kernel / n_calls * 1e6:6.3f} us in the kernel")

    print(f"\n2. one 1 ms macro step (free vibration, {n_steps} steps)")
    print(f"   {'integrator':34s} {'RHS/step':>8s} {'kernel us':>10s} {'advance us':>11s} "
          f"{'do_step us':>11s}")
    for label, settings in METHODS:
        k_us, evaluations = kernel_macro_step(settings, n_steps, repeat)
        a_us, s_us = python_macro_step(settings, n_steps, repeat)
        print(f"   {label:34s} {evaluations:8.1f} {k_us:10.2f} {a_us:11.2f} {s_us:11.2f}")

    print(f"\n3. the {horizon:g} s horizon (simulate) and the error over {t_err:g} s against dopri5 "
          f"rtol 1e-12")
    ref = plant.simulate(X0, U, t_err, H, plant.Integrator(**TIGHT))
    E0 = plant.total_energy(X0)
    print(f"   {'integrator':34s} {'horizon wall':>12s} {'max |dq|':>9s} {'|dE|/E':>9s}")
    for label, settings in METHODS:
        wall = best_of(min(repeat, 3),
                       lambda: plant.simulate(X0, U, horizon, H, plant.Integrator(**settings)))
        X = plant.simulate(X0, U, t_err, H, plant.Integrator(**settings))
        err = np.abs(X[:, :10] - ref[:, :10]).max()
        dE = max(abs(plant.total_energy(x) - E0) for x in X) / E0
        print(f"   {label:34s} {wall:11.3f}s {err:9.1e} {dE:9.1e}")


if __name__ == "__main__":
    main()
