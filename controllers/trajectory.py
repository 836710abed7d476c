"""Desired trajectories q_d(t) of base attitude and joints (section 3.1, eqs. 37-39)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..contract import ParameterError

#: the paper's target (section 4), printed as a constant
PAPER_TARGET = (1.0, 0.8, 1.2)


@dataclass(frozen=True)
class Trajectory:
    """Fourier series of period T, per axis [base, joint 1, joint 2] (rad)::

        q_d(t) = offset + sum_k [a_k cos(k w t) + b_k sin(k w t)],   w = 2 pi / T

    ``cos`` and ``sin`` are (K, 3) arrays of a_k, b_k (k = 1..K); K = 0 is the constant target.
    """

    offset: tuple = PAPER_TARGET
    cos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    sin: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    period: float = 10.0
    is_constant: bool = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "offset", np.asarray(self.offset, float).reshape(3))
        cos = np.asarray(self.cos, float).reshape(-1, 3)
        sin = np.asarray(self.sin, float).reshape(-1, 3)
        if cos.shape != sin.shape:
            raise ParameterError("trajectory: cos and sin need the same number of harmonics")
        if not (np.isfinite(self.period) and self.period > 0):
            raise ParameterError(f"period = {self.period!r} must be positive", "period")
        object.__setattr__(self, "cos", cos)
        object.__setattr__(self, "sin", sin)
        object.__setattr__(self, "_k", np.arange(1, cos.shape[0] + 1)[:, None] * self.omega)
        object.__setattr__(self, "is_constant", not (np.any(cos) or np.any(sin)))

    @classmethod
    def sinusoid(cls, offset=PAPER_TARGET, amplitude=(0.0, 0.0, 0.0), period=10.0):
        """q_d(t) = offset + amplitude sin(2 pi t / T)."""
        amplitude = np.asarray(amplitude, float).reshape(1, 3)
        return cls(offset, np.zeros((1, 3)), amplitude, period)

    @property
    def omega(self) -> float:
        """w = 2 pi / T (rad/s)."""
        return 2.0 * np.pi / self.period

    def __call__(self, t: float):
        """(q_d, dq_d, ddq_d) at time t, each (3,)."""
        if self.is_constant:
            z = np.zeros(3)
            return self.offset.copy(), z, z.copy()
        kw = self._k  # (K, 1)
        c, s = np.cos(kw * t), np.sin(kw * t)
        a, b = self.cos, self.sin
        q = self.offset + np.sum(a * c + b * s, axis=0)
        dq = np.sum(kw * (b * c - a * s), axis=0)
        ddq = -np.sum(kw**2 * (a * c + b * s), axis=0)
        return q, dq, ddq
