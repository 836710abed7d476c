"""The compiled helpers of the master's step loop: numpy's calls on a bus of tens of values cost
more than their arithmetic. Imported when a run is wired, so that importing the package or
validating a scenario loads no numba; called without numba's dispatch (contract.lazy.compiled)."""

import math

from numba import njit

from ...contract.lazy import compiled


@njit(cache=True)
def _all_finite(bus):
    """Whether the sum of bus is finite: every entry is, unless the sum overflows."""
    s = 0.0
    for v in bus:
        s += v
    return math.isfinite(s)


@njit(cache=True)
def _gather(bus, index, out):
    """out[i] = bus[index[i]]: a component's inputs from the bus (half of numpy's take's cost)."""
    for i in range(index.size):
        out[i] = bus[index[i]]


@njit(cache=True)
def _update(bus, work):
    """An envelope's running minimum, maximum and sum of each of m values, and their count, in
    one array (one argument: numba unboxes each array at a call): work = [n, m, the bus positions
    of the first n values (n), the other m - n values (asked: written by the caller), minima (m),
    maxima (m), sums (m), the count of updates]."""
    n, m = int(work[0]), int(work[1])
    at = 2 + m  # the minima
    for j in range(m):
        v = bus[int(work[2 + j])] if j < n else work[2 + j]
        if v < work[at + j]:
            work[at + j] = v
        if v > work[at + m + j]:
            work[at + m + j] = v
        work[at + 2 * m + j] += v
    work[at + 3 * m] += 1.0


def all_finite():
    """all_finite(bus) -> bool, for the master's check."""
    return compiled(_all_finite, "boolean(float64[::1])")


def gather():
    """gather(bus, index, out), for the algorithms' input gathers (out: float64, contiguous)."""
    return compiled(_gather, "void(float64[::1], intp[::1], float64[::1])")


def envelope_update():
    """update(bus, work), for the recorder's envelope (_update)."""
    return compiled(_update, "void(float64[::1], float64[::1])")
