"""The master algorithms, each a class behind :class:`.base.Algorithm` (libcosim's algorithm
interface): the order the components step in, the delay every connection sees, and one macro step.

:data:`ALGORITHMS` is the one table of them, by the name a scenario gives (``[experiment]
algorithm``); :func:`make_algorithm` builds one, wrapped in :class:`.iterated.Iterated` when the
scenario asks for iterations. A new algorithm is a module here with an :class:`.base.Algorithm`
subclass, and one line in the table.
"""

from __future__ import annotations

from ....contract import CosimError
from .base import Algorithm
from .gauss_seidel import GaussSeidel
from .iterated import Iterated, check_iterations
from .jacobi import Jacobi

#: name -> algorithm class; the first is the default
ALGORITHMS: dict[str, type[Algorithm]] = {"gauss-seidel": GaussSeidel, "jacobi": Jacobi}
DEFAULT = next(iter(ALGORITHMS))


def make_algorithm(algorithm: str | Algorithm = DEFAULT, iterations: int = 1, tolerance: float = 1e-8) -> Algorithm:
    """The algorithm of that name (or ``algorithm`` itself, an instance), iterated ``iterations``
    times per macro step when that is more than 1 (:class:`.iterated.Iterated`)."""
    check_iterations(iterations, tolerance)
    if isinstance(algorithm, Algorithm):
        inner = algorithm
    elif algorithm in ALGORITHMS:
        inner = ALGORITHMS[algorithm]()
    else:
        raise CosimError(f"unknown algorithm {algorithm!r} ({' or '.join(ALGORITHMS)})")
    return Iterated(inner, iterations, tolerance) if iterations != 1 else inner


__all__ = ["ALGORITHMS", "DEFAULT", "Algorithm", "GaussSeidel", "Iterated", "Jacobi", "make_algorithm"]
