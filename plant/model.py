"""Equations of motion of the fully flexible space robot (paper, eqs. 1-12), in closed form.

Coordinates (DESIGN.md), SI units::

    x = [q_b, q_0, q_1, q_2, delta_11, delta_12, delta_21, delta_22, q_m1, q_m2,  (10 positions)
         dq_b, dq_0, ...,                                                dq_m2]   (10 velocities)
    u = [tau_0, tau_m1, tau_m2]

q_b (m) base spring deformation, q_0 (rad) base attitude, q_1, q_2 (rad) relative link angles,
delta_ij (m) modal coordinate of link i, mode j, q_mi (rad) motor rotor angles. The first eight
coordinates are the paper's q_bojd. Absolute link angles are th_0 = q_0, th_1 = q_0 + q_1,
th_2 = q_0 + q_1 + q_2; e_i = (cos th_i, sin th_i) and e_i' = e_i turned by +90 degrees.

Kinematics (eq. 1), relative to the base centre r_0::

    p_1(x) = (l_0 + q_b) e_0 + x e_1 + v_1(x) e_1'
    p_2(x) = (l_0 + q_b) e_0 + l_1 e_1 + x e_2 + v_2(x) e_2',   v_i = sum_j sin(j pi x / l_i) delta_ij

Each p_i is sum_n b_n(x) c_n(q) over the basis b = [1, x, phi_i1, phi_i2], so with the centre of
mass fixed (eqs. 2-4) the kinetic energy (eqs. 5-6) is

    T = 1/2 dc^T (G (x) I_2) dc + 1/2 J_0 dq_0^2 + 1/2 sum_i J_mi dq_mi^2,   dc = J(q) dq

with the constant reduced Gram matrix G (PlantParams.gram). Hence the mass matrix and the
Coriolis/centrifugal terms of eq. 9 are

    D(q) = J^T G J + J_0 e_0 e_0^T,     H(q, dq) = J^T G dJ/dt,     h = H dq,

and this H makes dD/dt - 2H skew-symmetric (property 3). The equations of motion (eqs. 9-12)::

    D(q) ddq_bojd + h = [-k_b q_b, tau_0, tau_1, tau_2, -K_delta delta]
    J_m ddq_m + tau = tau_m,      tau = K_m sigma,   sigma = q_m - q_j          (eqs. 11, 12)

The hot kernels are compiled with numba; the functions without a leading underscore are the
plain-numpy interface.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .params import DEFAULT_PARAMS, PlantParams

# Layout of PlantParams.packed.
P_L0, P_L1, P_J0, P_KB, P_KD, P_KM, P_JM, P_L2, P_M, P_W = 0, 1, 2, 3, 4, 8, 10, 12, 13, 14

N_Q = 10  # generalized coordinates
N_X = 20  # state
N_P = P_W + 8  # entries of PlantParams.packed


# ---- compiled kernels --------------------------------------------------------------------------
#
# The right-hand side allocates nothing: it works in the views of one float array (_views), which
# an integrator allocates once (its work array) and the plain interface once per call. Its parts
# are inlined into it (inline="always"), which saves the calls' overhead at this size.
#
# Structure of J = dc/dq (and of dJ/dt, which has the same zeros): column k is zero outside the
# rows of the coefficients _J_FIRST[k] <= n < _J_END[k] (rows 2n, 2n+1). Coefficient c_n = s u(th),
# u a unit vector, depends on its own coordinate s (q_b for the base offsets c_0 and c_4, delta_ij
# for the mode shapes c_2, c_3, c_6, c_7) and on the angles of its direction (q_0 for all,
# q_1 for all but c_0, q_2 for link 2's c_5, c_6, c_7). tests/test_plant.py checks it.
_J_FIRST = (0, 0, 1, 5, 2, 3, 6, 7)
_J_END = (5, 8, 8, 8, 3, 4, 7, 8)
# The products J^T (G (x) I_2) J below skip the rows outside these ranges; within them they add
# the same terms in the same order as the dense sums (a skipped term is an exact zero), so they
# give the same numbers, bit for bit. J and dJ/dt are kept transposed (Jt[k] is column k, whose
# rows the sums run over contiguously); the kinematics writes only their nonzero entries, so the
# zeros of a work array stay zeros from its allocation. Every sum starts from +0.0, so the sign of
# a zero entry never reaches a result.

#: the work arrays of the right-hand side in one float array: (name, shape), in order
_WS_LAYOUT = (("y", (16,)), ("Jt", (8, 16)), ("Jdt", (8, 16)), ("GJt", (8, 16)), ("a", (16,)),
              ("D", (8, 8)), ("h", (8,)), ("r", (8,)), ("L", (8, 8)))
WS_SIZE = 16 + 3 * 128 + 16 + 64 + 8 + 8 + 64  #: floats of a right-hand side's work array


@njit(cache=True)
def _views(w):
    """The work arrays of the right-hand side as views of w (WS_SIZE floats, zeros when
    allocated): y = c(q) (16), Jt = (dc/dq)^T (8x16), Jdt = (dJ/dt)^T (8x16),
    GJt = ((G (x) I_2) J)^T (8x16), a = (dJ/dt) dq (16), D (8x8), h (8), r (8: the right-hand
    side of eq. 9, then ddq_bojd) and L (8x8: the Cholesky factor of D)."""
    return (w[0:16], w[16:144].reshape((8, 16)), w[144:272].reshape((8, 16)),
            w[272:400].reshape((8, 16)), w[400:416], w[416:480].reshape((8, 8)), w[480:488],
            w[488:496], w[496:560].reshape((8, 8)))


@njit(cache=True)
def _workspace():
    """A new work array of the right-hand side, as its views (_views)."""
    return _views(np.zeros(WS_SIZE))


@njit(cache=True, inline="always")
def _term(y, Jt, Jdt, n, s, ds, s_col, ux, uy, n_ang, om, add):
    """Write (add = False) or add (add = True) the coefficient vector c_n = s u (u a unit vector
    at angle th) into y, J, dJ/dt (transposed). A term added writes the column of its coordinate
    and adds to the columns of angles the term written before it wrote.

    s is a coordinate (column s_col) or a constant (s_col = -1); th = q_0 + ... + q_{n_ang-1},
    om = dth/dt. dc/dq = u ds/dq + s u_perp dth/dq; its time derivative is
    u_perp om ds/dq + (ds/dt u_perp - s om u) dth/dq.
    """
    r = 2 * n
    px, py = -uy, ux
    if add:
        y[r] += s * ux
        y[r + 1] += s * uy
    else:
        y[r] = s * ux
        y[r + 1] = s * uy
    if s_col >= 0:  # (no coefficient with two terms has a coordinate in both)
        Jt[s_col, r] = ux
        Jt[s_col, r + 1] = uy
        Jdt[s_col, r] = px * om
        Jdt[s_col, r + 1] = py * om
    for k in range(1, n_ang + 1):
        if add:
            Jt[k, r] += s * px
            Jt[k, r + 1] += s * py
            Jdt[k, r] += ds * px - s * om * ux
            Jdt[k, r + 1] += ds * py - s * om * uy
        else:
            Jt[k, r] = s * px
            Jt[k, r + 1] = s * py
            Jdt[k, r] = ds * px - s * om * ux
            Jdt[k, r + 1] = ds * py - s * om * uy


@njit(cache=True, inline="always")
def _kinematics(x, p, y, Jt, Jdt):
    """Basis coefficients y = c(q) (16), their Jacobian J (16x8) and dJ/dt (16x8), written into
    y and, transposed, into Jt, Jdt (8x16) at their nonzero entries."""
    v = x[N_Q:]
    th0 = x[1]
    th1 = th0 + x[2]
    th2 = th1 + x[3]
    om0 = v[1]
    om1 = om0 + v[2]
    om2 = om1 + v[3]
    c0, s0 = np.cos(th0), np.sin(th0)
    c1, s1 = np.cos(th1), np.sin(th1)
    c2, s2 = np.cos(th2), np.sin(th2)
    lb, dlb = p[P_L0] + x[0], v[0]
    # link 1: [1, x, phi_11, phi_12]
    _term(y, Jt, Jdt, 0, lb, dlb, 0, c0, s0, 1, om0, False)
    _term(y, Jt, Jdt, 1, 1.0, 0.0, -1, c1, s1, 2, om1, False)
    _term(y, Jt, Jdt, 2, x[4], v[4], 4, -s1, c1, 2, om1, False)
    _term(y, Jt, Jdt, 3, x[5], v[5], 5, -s1, c1, 2, om1, False)
    # link 2: [1, x, phi_21, phi_22]; c_4 = l_1 e_1 + (l_0 + q_b) e_0, the wider term first
    _term(y, Jt, Jdt, 4, p[P_L1], 0.0, -1, c1, s1, 2, om1, False)
    _term(y, Jt, Jdt, 4, lb, dlb, 0, c0, s0, 1, om0, True)
    _term(y, Jt, Jdt, 5, 1.0, 0.0, -1, c2, s2, 3, om2, False)
    _term(y, Jt, Jdt, 6, x[6], v[6], 6, -s2, c2, 3, om2, False)
    _term(y, Jt, Jdt, 7, x[7], v[7], 7, -s2, c2, 3, om2, False)


@njit(cache=True, inline="always")
def _gram_times(G, Jt, GJt):
    """GJt = ((G (x) I_2) J)^T (8x16) for J (as Jt) with the structure of dc/dq."""
    for k in range(8):
        for n in range(8):
            s0 = 0.0
            s1 = 0.0
            for m in range(_J_FIRST[k], _J_END[k]):
                g = G[n, m]
                s0 += g * Jt[k, 2 * m]
                s1 += g * Jt[k, 2 * m + 1]
            GJt[k, 2 * n] = s0
            GJt[k, 2 * n + 1] = s1


@njit(cache=True, inline="always")
def _mass_and_h_into(x, p, G, ws):
    """Mass matrix D (8x8) and Coriolis/centrifugal vector h (8) of eq. 9, into the workspace ws
    (with c, J, dJ/dt, (G (x) I_2) J and (dJ/dt) dq on the way)."""
    y, Jt, Jdt, GJt, a, D, h, _, _ = ws
    _kinematics(x, p, y, Jt, Jdt)
    _gram_times(G, Jt, GJt)
    v = x[N_Q:N_Q + 8]
    for r in range(16):  # convective acceleration (dJ/dt) dq of the coefficients c
        s = 0.0
        for k in range(8):
            s += Jdt[k, r] * v[k]
        a[r] = s
    # h = (G (x) I_2 J)^T a and the upper triangle of D = J^T (G (x) I_2) J, mirrored.
    # Explicit loops: numba's matmul calls BLAS, whose overhead dominates at this size.
    for i in range(8):
        s = 0.0
        for r in range(16):
            s += GJt[i, r] * a[r]
        h[i] = s
    for i in range(8):
        for k in range(i, 8):
            s = 0.0
            for r in range(2 * _J_FIRST[i], 2 * _J_END[i]):
                s += Jt[i, r] * GJt[k, r]
            D[i, k] = s
            D[k, i] = s
    D[1, 1] += p[P_J0]


@njit(cache=True)
def _mass_and_h(x, p, G):
    """Mass matrix D (8x8) and Coriolis/centrifugal vector h (8), eq. 9, as new arrays."""
    ws = _workspace()
    _mass_and_h_into(x, p, G, ws)
    return ws[5], ws[6]


@njit(cache=True, inline="always")
def _cholesky_solve_into(A, z, L):
    """Solve A z = b in place (z holds b on entry) for the symmetric positive definite 8x8 A
    (in place of LAPACK); L (8x8) receives the Cholesky factor. A pivot that is not positive makes
    z all NaN."""
    n = 8
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > 0.0:
            z[:] = np.nan
            return
        L[j, j] = np.sqrt(d)
        for i in range(j + 1, n):
            t = A[i, j]
            for k in range(j):
                t -= L[i, k] * L[j, k]
            L[i, j] = t / L[j, j]
    for i in range(n):
        for k in range(i):
            z[i] -= L[i, k] * z[k]
        z[i] /= L[i, i]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            z[i] -= L[k, i] * z[k]
        z[i] /= L[i, i]


@njit(cache=True)
def _derivative(x, u, p, G, dx, ws):
    """dx = f(x, u) (eqs. 9, 11, 12) written into dx; ws: a _workspace()."""
    _mass_and_h_into(x, p, G, ws)
    _, _, _, _, _, D, h, r, L = ws
    sigma1 = x[8] - x[2]
    sigma2 = x[9] - x[3]
    tau1 = p[P_KM] * sigma1
    tau2 = p[P_KM + 1] * sigma2
    r[0] = -p[P_KB] * x[0] - h[0]
    r[1] = u[0] - h[1]
    r[2] = tau1 - h[2]
    r[3] = tau2 - h[3]
    for j in range(4):
        r[4 + j] = -p[P_KD + j] * x[4 + j] - h[4 + j]
    _cholesky_solve_into(D, r, L)
    dx[:N_Q] = x[N_Q:]
    dx[N_Q:N_Q + 8] = r
    dx[N_Q + 8] = (u[1] - tau1) / p[P_JM]
    dx[N_Q + 9] = (u[2] - tau2) / p[P_JM + 1]


@njit(cache=True)
def _state_derivative(x, u, p, G, dx):
    """dx = f(x, u) written into dx, with a workspace of its own."""
    _derivative(x, u, p, G, dx, _workspace())


@njit(cache=True)
def _outputs(x, p, G, out):
    """_outputs_into with a work array of its own."""
    _outputs_into(x, p, G, out, _workspace())


@njit(cache=True, inline="always")
def _outputs_into(x, p, G, out, ws):
    """out = [sigma_1, sigma_2, x_e, y_e, E_total] at state x: the plant unit's derived outputs;
    ws: the right-hand side's work arrays.

    T = 1/2 dc^T (G (x) I_2) dc + 1/2 J_0 dq_0^2 + 1/2 sum J_mi dq_mi^2 with dc = J dq (eq. 6,
    the kinetic energy that D encodes, without forming D).
    """
    y, Jt, Jdt, _, dc, _, _, _, _ = ws
    _kinematics(x, p, y, Jt, Jdt)
    v = x[N_Q:]
    for r in range(16):
        s = 0.0
        for k in range(8):
            s += Jt[k, r] * v[k]
        dc[r] = s
    T = 0.0
    for n in range(8):
        for m in range(8):
            T += G[n, m] * (dc[2 * n] * dc[2 * m] + dc[2 * n + 1] * dc[2 * m + 1])
    T = 0.5 * (T + p[P_J0] * v[1] ** 2 + p[P_JM] * v[8] ** 2 + p[P_JM + 1] * v[9] ** 2)
    s1, s2 = x[8] - x[2], x[9] - x[3]
    V = 0.5 * (p[P_KB] * x[0] ** 2 + p[P_KM] * s1**2 + p[P_KM + 1] * s2**2)
    for j in range(4):
        V += 0.5 * p[P_KD + j] * x[4 + j] ** 2
    rx, ry = 0.0, 0.0
    for n in range(8):
        rx -= p[P_W + n] * y[2 * n] / p[P_M]
        ry -= p[P_W + n] * y[2 * n + 1] / p[P_M]
    out[0], out[1] = s1, s2
    out[2] = rx + y[8] + p[P_L2] * y[10]
    out[3] = ry + y[9] + p[P_L2] * y[11]
    out[4] = T + V


# ---- plain interface ---------------------------------------------------------------------------

def _params(params: PlantParams | None) -> PlantParams:
    return DEFAULT_PARAMS if params is None else params


def _state(x) -> np.ndarray:
    """A float64 state of 20 numbers from x; coordinates alone (8 or 10) get zero velocities."""
    x = np.asarray(x, dtype=float)
    if x.shape == (N_X,):
        return x
    if x.shape in ((8,), (N_Q,)):
        out = np.zeros(N_X)
        out[: x.size] = x
        return out
    raise ValueError(f"state must have 8, 10 or 20 entries, got shape {x.shape}")


def state_derivative(t, x, u, params: PlantParams | None = None) -> np.ndarray:
    """dx/dt = f(t, x, u) of the plant, eqs. 9-12 (time-invariant: t is unused).

    x (20,) as in the module docstring, u = [tau_0, tau_m1, tau_m2] (N.m); returns dx (20,).
    """
    P = _params(params)
    dx = np.empty(N_X)
    _state_derivative(np.asarray(x, dtype=float), np.asarray(u, dtype=float), P.packed, P.gram, dx)
    return dx


def rest_state(q, dq=(0.0, 0.0, 0.0)) -> np.ndarray:
    """The state (20,) at pose q = [q_0, q_1, q_2] moving rigidly at dq: no base, link or joint
    deformation (q_b = 0, delta = 0, q_m = q_j, dq_m = dq_j)."""
    x = np.zeros(N_X)
    x[1:4], x[8:10] = q, np.asarray(q, dtype=float)[1:]
    x[N_Q + 1:N_Q + 4], x[N_Q + 8:] = dq, np.asarray(dq, dtype=float)[1:]
    return x


def _coefficients(x: np.ndarray, P: PlantParams):
    """c(q) (16), J = dc/dq (16x8) and dJ/dt (16x8) at the state x (20,), as new arrays."""
    y, Jt, Jdt = _workspace()[:3]
    _kinematics(x, P.packed, y, Jt, Jdt)
    return y + 0.0, _dense(Jt), _dense(Jdt)


def _dense(At) -> np.ndarray:
    """A (16x8) from At (8x16) as a new C-order array, a zero entry +0.0 whatever the sign of the
    product that made it (+ 0.0)."""
    return np.ascontiguousarray(At.T) + 0.0


def mass_matrix(x, params: PlantParams | None = None) -> np.ndarray:
    """D(q_bojd) (8x8, SI), eq. 9: symmetric positive definite, independent of q_0.

    x: the state or its first 8 (or 10) coordinates; velocities are not used.
    """
    P = _params(params)
    return _mass_and_h(_state(x), P.packed, P.gram)[0]


def coriolis_vector(x, params: PlantParams | None = None) -> np.ndarray:
    """h(q_bojd, dq_bojd) (8,), eq. 9, from the full state x (20,)."""
    P = _params(params)
    return _mass_and_h(_state(x), P.packed, P.gram)[1]


def coriolis_matrix(x, params: PlantParams | None = None) -> np.ndarray:
    """H(q_bojd, dq_bojd) (8x8) of eq. 10, h = H dq_bojd, with dD/dt - 2H skew-symmetric."""
    P = _params(params)
    x = _state(x)
    y, Jt, Jdt, GJt = _workspace()[:4]
    _kinematics(x, P.packed, y, Jt, Jdt)
    _gram_times(P.gram, Jt, GJt)
    return _dense(GJt).T @ _dense(Jdt)


def kinetic_energy(x, params: PlantParams | None = None) -> float:
    """T (J), eq. 6: 1/2 dq^T D dq + 1/2 sum J_mi dq_mi^2."""
    P = _params(params)
    x = _state(x)
    v = x[N_Q:]
    D = mass_matrix(x, P)
    return 0.5 * v[:8] @ D @ v[:8] + 0.5 * P.J_m @ v[8:] ** 2


def potential_energy(x, params: PlantParams | None = None) -> float:
    """V (J), eqs. 7-8: 1/2 k_b q_b^2 + 1/2 sum k_dij delta_ij^2 + 1/2 sum k_mi sigma_i^2."""
    P = _params(params)
    x = _state(x)
    sigma = x[8:10] - x[2:4]
    return 0.5 * (P.k_b * x[0] ** 2 + P.k_delta @ x[4:8] ** 2 + P.K_m @ sigma**2)


def total_energy(x, params: PlantParams | None = None) -> float:
    """E = T + V (J); conserved with no input."""
    return kinetic_energy(x, params) + potential_energy(x, params)


def angular_momentum(x, params: PlantParams | None = None) -> float:
    """Angular momentum of base and links about the system centre of mass (kg.m2/s).

    L = m_0 r_0 x dr_0 + J_0 dq_0 + sum_i int rho_i r_i x dr_i dx, which equals
    sum_nm G_nm c_n x dc_m + J_0 dq_0 (centre of mass at the origin). In the paper's reduced
    model the rotors carry no angular momentum of the carrier (T_m = 1/2 J_m dq_m^2), so L is
    the generalized momentum of q_0 and it is conserved whenever tau_0 = 0.
    """
    P = _params(params)
    x = _state(x)
    y, J, _ = _coefficients(x, P)
    c = y.reshape(8, 2)
    dc = (J @ x[N_Q:N_Q + 8]).reshape(8, 2)
    cross = np.outer(c[:, 0], dc[:, 1]) - np.outer(c[:, 1], dc[:, 0])
    return float(np.sum(P.gram * cross) + P.J_0 * x[N_Q + 1])


def base_position(x, params: PlantParams | None = None) -> np.ndarray:
    """r_0 (m), the base centre of mass, with the system centre of mass at the origin (eq. 3)."""
    P = _params(params)
    y = _coefficients(_state(x), P)[0].reshape(8, 2)
    return -(P.moments @ y) / P.m


def joint_positions(x, params: PlantParams | None = None) -> np.ndarray:
    """[O_1, O_2] (2x2, m): the joints in the inertial frame (centre of mass at the origin)."""
    P = _params(params)
    y = _coefficients(_state(x), P)[0].reshape(8, 2)
    r0 = -(P.moments @ y) / P.m
    return np.array([r0 + y[0], r0 + y[4]])


def end_effector_position(x, params: PlantParams | None = None) -> np.ndarray:
    """[x_e, y_e] (m): the tip of link 2, p_2(l_2) = r_0 + c_4 + l_2 e_2 (v_2(l_2) = 0)."""
    P = _params(params)
    y = _coefficients(_state(x), P)[0].reshape(8, 2)
    r0 = -(P.moments @ y) / P.m
    return r0 + y[4] + P.l_2 * y[5]


def link_deflection(x, link: int, s, params: PlantParams | None = None) -> np.ndarray:
    """v_i(s) = sum_j sin(j pi s / l_i) delta_ij (m), deflection of link i (1 or 2) at s in [0, l_i]."""
    if link not in (1, 2):
        raise ValueError(f"link must be 1 or 2, got {link!r}")
    P = _params(params)
    x = _state(x)
    l = P.l_1 if link == 1 else P.l_2
    s = np.asarray(s, dtype=float)
    delta = x[4:6] if link == 1 else x[6:8]
    return delta[0] * np.sin(np.pi * s / l) + delta[1] * np.sin(2 * np.pi * s / l)


def joint_torque(x, params: PlantParams | None = None) -> np.ndarray:
    """tau = K_m sigma (N.m), eq. 12: the joint spring torques [tau_1, tau_2]."""
    P = _params(params)
    x = _state(x)
    return P.K_m * (x[8:10] - x[2:4])

