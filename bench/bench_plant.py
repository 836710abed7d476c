"""Plant benchmark (run by hand, not in CI): cost of state_derivative and of each integrator.

    python bench/bench_plant.py

Prints microseconds per state_derivative call from Python, and for each integrator the wall
seconds per simulated second, the paper's 20 s open-loop horizon at a 1 ms communication step,
and the error against a tight reference over 5 s (free vibration from the paper's pose with an
initial deformation, as in tests/test_plant.py).
"""

import time

import numpy as np

import flexrobot.plant as plant

X0 = plant.INITIAL_STATE.copy()
X0[[0, 4, 5, 6, 7, 8, 9]] += [0.01, 0.01, 0.002, 0.005, 0.001, 0.05, -0.05]
X0[10:14] = [0.02, 0.1, -0.2, 0.3]
U = np.zeros(3)
H = 1e-3


def best_of(n_repeat, fn):
    times = []
    for _ in range(n_repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main():
    plant.state_derivative(0.0, X0, U)  # compile / load the cache
    n = 100_000
    wall = best_of(5, lambda: [plant.state_derivative(0.0, X0, U) for _ in range(n)])
    print(f"state_derivative: {wall / n * 1e6:.2f} us per call (best of 5 x {n})")

    tight = plant.Integrator(method="dopri5", rtol=1e-12, atol=1e-15)
    ref = plant.simulate(X0, U, 5.0, H, tight)
    E0 = plant.total_energy(X0)
    print(f"{'integrator':34s} {'s wall / s sim':>15s} {'20 s horizon':>13s} {'max |dq| 5 s':>13s} {'|dE|/E 5 s':>11s}")
    for label, settings in [
        ("dopri5 rtol=1e-9 (default)", dict(method="dopri5")),
        ("dopri5 rtol=1e-7", dict(method="dopri5", rtol=1e-7, atol=1e-10)),
        ("rk4 substep 0.25 ms (fast)", dict(method="rk4")),
        ("rk4 substep 0.5 ms", dict(method="rk4", max_substep=5e-4)),
        ("rk4 substep 1 ms", dict(method="rk4", max_substep=1e-3)),
    ]:
        plant.simulate(X0, U, 0.01, H, plant.Integrator(**settings))
        wall20 = best_of(3, lambda: plant.simulate(X0, U, 20.0, H, plant.Integrator(**settings)))
        X = plant.simulate(X0, U, 5.0, H, plant.Integrator(**settings))
        err = np.abs(X[:, :10] - ref[:, :10]).max()
        dE = max(abs(plant.total_energy(x) - E0) for x in X) / E0
        print(f"{label:34s} {wall20 / 20:15.4f} {wall20:12.3f}s {err:13.2e} {dE:11.2e}")


if __name__ == "__main__":
    main()
