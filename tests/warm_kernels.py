"""Compile every numba kernel the tests use into numba's on-disk cache (or load it from there).

    python tests/warm_kernels.py

conftest.py runs this once, in a process of its own, before pytest-xdist starts its workers: the
workers and the processes they start then load the kernels instead of compiling them, and no two
of them compile the same kernel into the cache at once. A kernel missing here is compiled where
it is first used, as without the workers (numba writes each cache file to a temporary name and
renames it, so that a reader never sees half a file).
"""

import numpy as np

import flexrobot.plant as plant
from flexrobot.contract import unit_class
from flexrobot.plant.declaration import METHODS

H = 1e-3
PAPER_STATE = {"q_0": 1.9, "q_1": 0.7, "q_2": 0.5}


def steps(unit, n=2):
    """Initialization and n steps (a unit's first step takes another path than the next ones)."""
    unit.initialize(0.0)
    for k in range(n):
        unit.do_step(k * H, H)
    unit.refresh_outputs()


def main():
    for method in METHODS:
        steps(unit_class("FlexibleSpaceRobot")(integrator=method, **PAPER_STATE))
    for delay in (0, 2):  # 2: the law on the predicted state, in two calls instead of one
        steps(unit_class("SlowRLC")(input_delay=delay, **PAPER_STATE))
        steps(unit_class("FastLQR")(input_delay=delay))
    x = plant.INITIAL_STATE
    plant.state_derivative(0.0, x, [0.0, 1.0, -1.0])
    plant.simulate(x, [0.0, 1.0, -1.0], t_end=2 * H, h=H)
    plant.slow_manifold(x, 1.0, np.ones(2), np.zeros(2))


if __name__ == "__main__":
    main()
