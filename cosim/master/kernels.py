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
def _update(bus, index, asked, work):
    """work = [minima (m), maxima (m), sums (m)] of the m = index.size + asked.size values,
    bus[index] first, then asked: each one's running minimum, maximum and sum (an envelope's)."""
    n = index.size
    m = n + asked.size
    for j in range(m):
        v = bus[index[j]] if j < n else asked[j - n]
        if v < work[j]:
            work[j] = v
        if v > work[m + j]:
            work[m + j] = v
        work[2 * m + j] += v


def all_finite():
    """all_finite(bus) -> bool, for the master's check."""
    return compiled(_all_finite, "boolean(float64[::1])")


def envelope_update():
    """update(bus, index, asked, work), for the recorder's envelope."""
    return compiled(_update, "void(float64[::1], intp[::1], float64[::1], float64[::1])")
