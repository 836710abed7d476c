"""The arrays of a per-step kernel in one argument.

Calling a numba kernel from Python costs about 0.1 us per array argument (the dispatcher types
each one and the wrapper unboxes it), as much as some of the kernels' arithmetic; so a
controller hands its per-step kernel everything it works with besides its inputs and outputs
(gains, discretized matrices, trajectory coefficients, its evolving states, scratch space)
packed: :func:`pack` copies the arrays into one float array after a header of (offset, rows,
columns) per array, and :func:`matrix` / :func:`vector` give array i back inside the kernel as
a view. The values, their layout (C order) and so the arithmetic are those of the arrays packed.
The kernels' matrix-vector products are plain loops (:func:`matvec`): at these sizes numba's
call into BLAS costs more than the product, and BLAS's order of summation depends on its build
and on the processor.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ..contract.views import matrix_view


def pack(*arrays) -> tuple[np.ndarray, list[np.ndarray]]:
    """(data, views): the arrays' values one after the other in one float array, after a header
    of (offset, rows, columns) of each (a vector is one row), and a view of data per array (what
    the Python side reads and writes)."""
    arrays = [np.asarray(a, dtype=float) for a in arrays]
    shapes = [a.shape if a.ndim == 2 else (1, a.size) for a in arrays]
    offsets = 3 * len(arrays) + np.cumsum([0] + [a.size for a in arrays])
    header = [(o, r, c) for o, (r, c) in zip(offsets[:-1], shapes)]
    data = np.concatenate([np.ravel(header).astype(float)] + [a.ravel() for a in arrays])
    return data, [data[o:o + a.size].reshape(a.shape) for o, a in zip(offsets, arrays)]


@njit(cache=True, inline="always")
def matrix(data, i):
    """Array i of pack(), as a (rows, columns) view."""
    o, r, c = int(data[3 * i]), int(data[3 * i + 1]), int(data[3 * i + 2])
    return matrix_view(data[o:o + r * c], r, c)


@njit(cache=True, inline="always")
def vector(data, i):
    """Array i of pack(), as a flat view."""
    o = int(data[3 * i])
    return data[o:o + int(data[3 * i + 1]) * int(data[3 * i + 2])]


@njit(cache=True, inline="always")
def matvec(A, x, out):
    """out = A x, each entry summed in column order."""
    for i in range(A.shape[0]):
        s = 0.0
        for j in range(A.shape[1]):
            s += A[i, j] * x[j]
        out[i] = s
