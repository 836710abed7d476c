"""The constant arrays of a per-step kernel in one argument.

Calling a numba kernel from Python costs about 0.085 us per array argument (the dispatcher
types each one), as much as some of the kernels' arithmetic; so a controller hands its per-step
kernel its constant arrays (gains, discretized matrices, trajectory coefficients) packed:
:func:`pack` copies them into one float array, with an index of (offset, rows, columns) per
array, and :func:`matrix` / :func:`vector` give array i back inside the kernel as a view. The
values, their layout (C order) and so the arithmetic are those of the arrays packed.
"""

from __future__ import annotations

import numpy as np
from numba import njit

def pack(*arrays) -> tuple[np.ndarray, np.ndarray]:
    """(data, index): the arrays' values one after the other in one float array, and (offset,
    rows, columns) of each (a vector is one row)."""
    arrays = [np.asarray(a, dtype=float) for a in arrays]
    shapes = [a.shape if a.ndim == 2 else (1, a.size) for a in arrays]
    offsets = np.cumsum([0] + [a.size for a in arrays])
    data = np.concatenate([a.ravel() for a in arrays])
    index = np.array([(o, r, c) for o, (r, c) in zip(offsets[:-1], shapes)], dtype=np.int64)
    return data, index


@njit(cache=True)
def matrix(data, index, i):
    """Array i of pack(), as a (rows, columns) view."""
    o, r, c = index[i, 0], index[i, 1], index[i, 2]
    return data[o:o + r * c].reshape((r, c))


@njit(cache=True)
def vector(data, index, i):
    """Array i of pack(), as a flat view."""
    o = index[i, 0]
    return data[o:o + index[i, 1] * index[i, 2]]
