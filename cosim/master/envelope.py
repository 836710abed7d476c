"""The envelope of recorded signals, brought up to date at every step in one compiled call
(:class:`.observers.Recorder`): numpy's calls on a handful of values cost more than the arithmetic.
Imported only by a recorder that keeps an envelope, so the master loads numba only then."""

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
