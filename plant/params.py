"""Physical parameters of the fully flexible space robot (paper, sections 1.1 and 4).

One frozen object, :class:`PlantParams`, holds every physical constant with the paper's value as
default; every derived quantity (total mass, modal stiffness, the links' Gram matrix) is computed
here and nowhere else.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ..contract import ParameterError

#: name -> (unit, description), for every physical field of PlantParams (declared once; the FMU
#: and the documentation read it from here).
PARAMETER_INFO: dict[str, tuple[str, str]] = {
    "m_0": ("kg", "mass of the base B0"),
    "l_0": ("m", "distance from the base centre of mass O_C0 to joint O_1, undeformed base spring"),
    "l_1": ("m", "length of link B1"),
    "l_2": ("m", "length of link B2"),
    "J_0": ("kg.m2", "moment of inertia of the base about its centre of mass"),
    "rho_1": ("kg/m", "mass per unit length of link B1"),
    "rho_2": ("kg/m", "mass per unit length of link B2"),
    "J_m1": ("kg.m2", "rotor inertia of motor 1"),
    "J_m2": ("kg.m2", "rotor inertia of motor 2"),
    "EI_1": ("N.m2", "bending stiffness of link B1"),
    "EI_2": ("N.m2", "bending stiffness of link B2"),
    "k_m1": ("N.m/rad", "torsional stiffness of joint 1"),
    "k_m2": ("N.m/rad", "torsional stiffness of joint 2"),
    "k_b": ("N/m", "stiffness of the base spring"),
}


@dataclass(frozen=True)
class PlantParams:
    """Physical constants of the robot, SI units, the paper's section-4 values as defaults.

    ``printed_modal_stiffness`` selects the modal stiffness printed in section 1.1,
    ``k_delta_ij = EI_i * l_i / 2``, instead of the one that follows from the strain energy of
    eq. 7, ``k_delta_ij = EI_i (j pi / l_i)^4 l_i / 2`` (docs/paper-corrections.md); it exists only to compare
    with the paper.

    Raises :class:`~flexrobot.contract.ParameterError` (a ValueError) naming the first field
    that is not a finite positive number, and its value.
    """

    m_0: float = 40.0
    l_0: float = 1.5
    l_1: float = 1.5
    l_2: float = 1.5
    J_0: float = 30.0
    rho_1: float = 3.5
    rho_2: float = 1.1
    J_m1: float = 0.1
    J_m2: float = 0.1
    EI_1: float = 100.0
    EI_2: float = 100.0
    k_m1: float = 50.0
    k_m2: float = 50.0
    k_b: float = 500.0
    printed_modal_stiffness: bool = False

    def __post_init__(self) -> None:
        for name in PARAMETER_INFO:
            value = getattr(self, name)
            try:
                ok = bool(np.isfinite(value)) and value > 0
            except TypeError:
                ok = False
            if not ok:
                raise ParameterError(f"{name} = {value!r} must be a finite positive number", name)
            object.__setattr__(self, name, float(value))

    def replace(self, **changes) -> "PlantParams":
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    # ---- derived quantities --------------------------------------------------------------
    @property
    def m(self) -> float:
        """Total mass, eq. 2: m = m_0 + rho_1 l_1 + rho_2 l_2 (kg)."""
        return self.m_0 + self.rho_1 * self.l_1 + self.rho_2 * self.l_2

    @property
    def mu(self) -> float:
        """Singular-perturbation factor mu = 1 / min(k_b, k_m1, k_m2) (section 2.1)."""
        return 1.0 / min(self.k_b, self.k_m1, self.k_m2)

    @cached_property
    def k_delta(self) -> np.ndarray:
        """Modal stiffness [k_d11, k_d12, k_d21, k_d22] (N/m), the diagonal of K_delta (eq. 9).

        Correct (default): k_dij = EI_i int_0^l (phi_ij'')^2 dx = EI_i (j pi / l_i)^4 l_i / 2,
        with phi_ij = sin(j pi x / l_i). Printed (section 1.1): EI_i l_i / 2.
        """
        out = []
        for EI, l in ((self.EI_1, self.l_1), (self.EI_2, self.l_2)):
            for j in (1, 2):
                scale = 1.0 if self.printed_modal_stiffness else (j * np.pi / l) ** 4
                out.append(EI * scale * l / 2.0)
        return np.array(out)

    @property
    def K_m(self) -> np.ndarray:
        """Joint stiffness [k_m1, k_m2] (N.m/rad), the diagonal of K_m (eq. 9)."""
        return np.array([self.k_m1, self.k_m2])

    @property
    def J_m(self) -> np.ndarray:
        """Rotor inertia [J_m1, J_m2] (kg.m2), the diagonal of J_m (eq. 9)."""
        return np.array([self.J_m1, self.J_m2])

    @cached_property
    def gram(self) -> np.ndarray:
        """Reduced Gram matrix G (8x8) of the links' shape basis, centre of mass eliminated.

        Each link's position relative to the base centre, p_i(x) = r_i(x) - r_0 (eq. 1), is a
        combination of the basis b(x) = [1, x, phi_i1(x), phi_i2(x)] with planar coefficient
        vectors c_n(q). With the system centre of mass fixed (eq. 3, r_C = 0), the translational
        kinetic energy of eq. 5 is 1/2 sum_nm G_nm dc_n . dc_m with

            G = blockdiag(rho_1 Gamma(l_1), rho_2 Gamma(l_2)) - w w^T / m,   w_n = int rho b_n,

        where Gamma(l)_nm = int_0^l b_n b_m dx, all in closed form.
        """
        G = np.zeros((8, 8))
        G[:4, :4] = self.rho_1 * _link_gram(self.l_1)
        G[4:, 4:] = self.rho_2 * _link_gram(self.l_2)
        return G - np.outer(self.moments, self.moments) / self.m

    @cached_property
    def moments(self) -> np.ndarray:
        """w_n = int rho_i b_n dx (8,), the first moments of the basis (see ``gram``), kg or kg.m."""
        return np.concatenate([self.rho_1 * _link_gram(self.l_1)[0],
                               self.rho_2 * _link_gram(self.l_2)[0]])

    @cached_property
    def packed(self) -> np.ndarray:
        """The constants as one float64 array for the compiled kernels (layout: model.P_*)."""
        return np.array([
            self.l_0, self.l_1, self.J_0, self.k_b, *self.k_delta, self.k_m1, self.k_m2,
            self.J_m1, self.J_m2, self.l_2, self.m, *self.moments,
        ])


def _link_gram(l: float) -> np.ndarray:
    """Gamma(l)_nm = int_0^l b_n(x) b_m(x) dx for b = [1, x, sin(pi x/l), sin(2 pi x/l)]."""
    pi = np.pi
    # int phi_j = l (1 - (-1)^j) / (j pi); int x phi_j = l^2 (-1)^(j+1) / (j pi);
    # int phi_j phi_k = l/2 delta_jk.
    i1 = [l * (1 - (-1) ** j) / (j * pi) for j in (1, 2)]
    ix = [l**2 * (-1) ** (j + 1) / (j * pi) for j in (1, 2)]
    return np.array([
        [l, l**2 / 2, i1[0], i1[1]],
        [l**2 / 2, l**3 / 3, ix[0], ix[1]],
        [i1[0], ix[0], l / 2, 0.0],
        [i1[1], ix[1], 0.0, l / 2],
    ])


DEFAULT_PARAMS = PlantParams()
