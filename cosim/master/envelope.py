"""The envelope of recorded signals, brought up to date at every step in one compiled call
(:class:`.observers.Recorder`): numpy's calls on a handful of values cost more than the arithmetic.
Imported only by a recorder that keeps an envelope, so the master loads numba only then."""

import functools

from numba import njit


@njit(cache=True)
def update(bus, index, asked, work):
    """work = [minima (m), maxima (m), sums (m)] of the m = index.size + asked.size values,
    bus[index] first, then asked: each one's running minimum, maximum and sum."""
    n = index.size
    m = n + asked.size
    for j in range(m):
        v = bus[index[j]] if j < n else asked[j - n]
        if v < work[j]:
            work[j] = v
        if v > work[m + j]:
            work[m + j] = v
        work[2 * m + j] += v


@functools.cache
def updater():
    """update compiled for the recorder's arrays, called without numba's dispatch (which types
    every argument at every call: about 0.1 us each)."""
    return update.compile("void(float64[::1], intp[::1], float64[::1], float64[::1])")
