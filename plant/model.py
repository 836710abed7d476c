"""Equations of motion of the fully flexible space robot (paper, eqs. 1-12), in closed form.

Coordinates (docs/conventions.md), SI units::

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

from ..contract.views import matrix_view
from .params import DEFAULT_PARAMS, PlantParams

# Layout of PlantParams.packed.
P_L0, P_L1, P_J0, P_KB, P_KD, P_KM, P_JM, P_L2, P_M, P_W = 0, 1, 2, 3, 4, 8, 10, 12, 13, 14

N_Q = 10  # generalized coordinates
N_X = 20  # state
N_P = P_W + 8  # entries of PlantParams.packed


# ---- compiled kernels --------------------------------------------------------------------------
#
# The kernels allocate nothing: they work in the views of one float array (work_views), which an
# integrator allocates once (its work array) and the plain interface once per call. The parts of
# the right-hand side are inlined into it (inline="always": the shapes of the views are then
# known where they are used), but for its LDL^T solve, which it calls; and it into rk6's kernel at
# one place.

WS_SIZE = 16 + 2 * 128 + 16 + 64 + 8 + 8 + 9 * 8  #: floats of a kernels' work array


@njit(cache=True, inline="always")
def work_views(w):
    """The work arrays of the kernels as views of w (WS_SIZE floats, zeros when allocated):
    y = c(q) (16), Jt = (dc/dq)^T (8x16), Jdt = (dJ/dt)^T (8x16), dc = J dq (16); D (8x8), h (8),
    r (8: the right-hand side of eq. 9, then ddq_bojd) and the sums of the closed form (9x8,
    _mass_and_h_into)."""
    return (w[0:16], matrix_view(w[16:144], 8, 16), matrix_view(w[144:272], 8, 16), w[272:288],
            matrix_view(w[288:352], 8, 8), w[352:360], w[360:368], matrix_view(w[368:440], 9, 8))


@njit(cache=True)
def workspace():
    """A new work array of the kernels, as its views (work_views)."""
    return work_views(np.zeros(WS_SIZE))


# Kinematics of the coefficients (eq. 1), for the plant's derived outputs and the plain interface.
# J and dJ/dt are kept transposed (Jt[k] is column k); the kinematics writes only their nonzero
# entries (the same ones at every state), so the zeros of a work array stay zeros from its
# allocation; every sum over them starts from +0.0, so the sign of a zero entry never reaches a
# result.

@njit(cache=True, inline="always")
def _term(y, Jt, Jdt, n, s, ds, s_col, ux, uy, n_ang, om, add, rates):
    """Write (add = False) or add (add = True) the coefficient vector c_n = s u (u a unit vector
    at angle th) into y, J, dJ/dt (transposed). A term added writes the column of its coordinate
    and adds to the columns of angles the term written before it wrote.

    s is a coordinate (column s_col) or a constant (s_col = -1); th = q_0 + ... + q_{n_ang-1},
    om = dth/dt. dc/dq = u ds/dq + s u_perp dth/dq; its time derivative is
    u_perp om ds/dq + (ds/dt u_perp - s om u) dth/dq (written only if rates).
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
        if rates:
            Jdt[s_col, r] = px * om
            Jdt[s_col, r + 1] = py * om
    for k in range(1, n_ang + 1):
        if add:
            Jt[k, r] += s * px
            Jt[k, r + 1] += s * py
        else:
            Jt[k, r] = s * px
            Jt[k, r + 1] = s * py
        if not rates:
            continue
        if add:
            Jdt[k, r] += ds * px - s * om * ux
            Jdt[k, r + 1] += ds * py - s * om * uy
        else:
            Jdt[k, r] = ds * px - s * om * ux
            Jdt[k, r + 1] = ds * py - s * om * uy


@njit(cache=True)
def _kinematics(x, p, y, Jt, Jdt, rates):
    """Basis coefficients y = c(q) (16), their Jacobian J (16x8) and, if rates, dJ/dt (16x8),
    written into y and, transposed, into Jt, Jdt (8x16) at their nonzero entries."""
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
    _term(y, Jt, Jdt, 0, lb, dlb, 0, c0, s0, 1, om0, False, rates)
    _term(y, Jt, Jdt, 1, 1.0, 0.0, -1, c1, s1, 2, om1, False, rates)
    _term(y, Jt, Jdt, 2, x[4], v[4], 4, -s1, c1, 2, om1, False, rates)
    _term(y, Jt, Jdt, 3, x[5], v[5], 5, -s1, c1, 2, om1, False, rates)
    # link 2: [1, x, phi_21, phi_22]; c_4 = l_1 e_1 + (l_0 + q_b) e_0, the wider term first
    _term(y, Jt, Jdt, 4, p[P_L1], 0.0, -1, c1, s1, 2, om1, False, rates)
    _term(y, Jt, Jdt, 4, lb, dlb, 0, c0, s0, 1, om0, True, rates)
    _term(y, Jt, Jdt, 5, 1.0, 0.0, -1, c2, s2, 3, om2, False, rates)
    _term(y, Jt, Jdt, 6, x[6], v[6], 6, -s2, c2, 3, om2, False, rates)
    _term(y, Jt, Jdt, 7, x[7], v[7], 7, -s2, c2, 3, om2, False, rates)


# The mass matrix and the Coriolis/centrifugal vector in closed form (docs/plant.md, "The
# right-hand side in closed form"). Each term of a coefficient, c = s u, points along one frame's
# e_f or e_f' (f = 0: the base, 1: link 1, 2: link 2), with s the coordinate or constant it is
# scaled by; dc/dq is u for that coordinate and s u' for each angle th_f depends on (q_0 ... q_f).
# The terms fall into five direction groups, each a vector s_Y over the Gram indices:
#
#     A  = (l_0 + q_b) (i_0 + i_4)   along e_0   (c_0 and c_4's base term)
#     Be = i_1 + l_1 i_4             along e_1   (c_1 and c_4's link term)
#     Bp = delta_11 i_2 + delta_12 i_3   along e_1'
#     Ce = i_5                       along e_2
#     Cp = delta_21 i_6 + delta_22 i_7   along e_2'
#
# (i_n: the unit vector of index n), and D_ik = sum_nm G_nm dc_n/dq_i . dc_m/dq_k needs only the
# Gram sums s_X^T G s_Y and the products of the frames' vectors: e_f . e_g = e_f' . e_g' = C_fg =
# cos(th_f - th_g) and e_f . e_g' = -e_f' . e_g = S_fg = sin(th_f - th_g), functions of q_1 and
# q_2 alone (D does not depend on q_0). h = J^T (G (x) I_2) a with a = (dJ/dt) dq, the
# convective accelerations 2 ds/dt om_f u' - s om_f^2 u of the terms, is formed in the base's
# frame.

@njit(cache=True, inline="always")
def _h_into(x, p, G, h, sums, c1, s1, c12, s12):
    """The Coriolis/centrifugal vector h (8) of eq. 9 into h, for _mass_and_h_into (the cos/sin of
    the frames given; sums[5:9] of scratch)."""
    lb, l1 = p[P_L0] + x[0], p[P_L1]
    d11, d12, d21, d22 = x[4], x[5], x[6], x[7]
    v = x[N_Q:]
    om0 = v[1]
    om1 = om0 + v[2]
    om2 = om1 + v[3]
    # h: a per Gram index in the base's frame (e_0 = (1, 0), e_0' = (0, 1)), then g = G a
    ax, ay, gx, gy = sums[5], sums[6], sums[7], sums[8]
    ax[0], ay[0] = -lb * om0 * om0, 2.0 * v[0] * om0
    a1 = -om1 * om1
    ax[1], ay[1] = a1 * c1, a1 * s1
    for j in range(2):  # al e_1 + be e_1'
        al, be = -2.0 * v[4 + j] * om1, -x[4 + j] * om1 * om1
        ax[2 + j], ay[2 + j] = al * c1 - be * s1, al * s1 + be * c1
    ax[4], ay[4] = ax[0] + l1 * a1 * c1, ay[0] + l1 * a1 * s1
    a2 = -om2 * om2
    ax[5], ay[5] = a2 * c12, a2 * s12
    for j in range(2):
        al, be = -2.0 * v[6 + j] * om2, -x[6 + j] * om2 * om2
        ax[6 + j], ay[6 + j] = al * c12 - be * s12, al * s12 + be * c12
    for n in range(8):
        sx = 0.0
        sy = 0.0
        for m in range(8):
            sx += G[n, m] * ax[m]
            sy += G[n, m] * ay[m]
        gx[n], gy[n] = sx, sy
    # h_k = sum over the terms of dc/dq_k . g: e_1' = (-s1, c1), e_2' = (-s12, c12)
    hA = lb * (gy[0] + gy[4])
    hB = ((-s1 * gx[1] + c1 * gy[1]) + l1 * (-s1 * gx[4] + c1 * gy[4])
          - (d11 * (c1 * gx[2] + s1 * gy[2]) + d12 * (c1 * gx[3] + s1 * gy[3])))
    hC = (-s12 * gx[5] + c12 * gy[5]) - (d21 * (c12 * gx[6] + s12 * gy[6]) + d22 * (c12 * gx[7] + s12 * gy[7]))
    h[0] = gx[0] + gx[4]
    h[1] = hA + hB + hC
    h[2] = hB + hC
    h[3] = hC
    h[4], h[5] = -s1 * gx[2] + c1 * gy[2], -s1 * gx[3] + c1 * gy[3]
    h[6], h[7] = -s12 * gx[6] + c12 * gy[6], -s12 * gx[7] + c12 * gy[7]


@njit(cache=True, inline="always")
def _mass_and_h_into(x, p, G, D, h, sums):
    """Mass matrix D (8x8) and Coriolis/centrifugal vector h (8) of eq. 9, into D and h (the
    closed form above; sums: 9x8 of scratch)."""
    lb, l1 = p[P_L0] + x[0], p[P_L1]
    d11, d12, d21, d22 = x[4], x[5], x[6], x[7]
    c1, s1 = np.cos(x[2]), np.sin(x[2])  # e_1 = (c1, s1) in the base's frame
    c2, s2 = np.cos(x[3]), np.sin(x[3])
    c12 = c1 * c2 - s1 * s2  # e_2 = (c12, s12)
    s12 = s1 * c2 + c1 * s2
    C01, S01, C02, S02, C12, S12 = c1, -s1, c12, -s12, c2, -s2
    # G s_Y for the groups Y (A without its factor l_0 + q_b)
    GA, GBe, GBp, GCe, GCp = sums[0], sums[1], sums[2], sums[3], sums[4]
    for n in range(8):
        GA[n] = G[n, 0] + G[n, 4]
        GBe[n] = G[n, 1] + l1 * G[n, 4]
        GBp[n] = d11 * G[n, 2] + d12 * G[n, 3]
        GCe[n] = G[n, 5]
        GCp[n] = d21 * G[n, 6] + d22 * G[n, 7]
    # angles: Q_XY = sum over the terms n in X, m in Y of G_nm (s_n u_n') . (s_m u_m')
    QAA = lb * lb * (GA[0] + GA[4])
    QAB = lb * (C01 * (GBe[0] + GBe[4]) + S01 * (GBp[0] + GBp[4]))
    QAC = lb * (C02 * (GCe[0] + GCe[4]) + S02 * (GCp[0] + GCp[4]))
    QBB = (GBe[1] + l1 * GBe[4]) + (d11 * GBp[2] + d12 * GBp[3])
    QBC = (C12 * ((GCe[1] + l1 * GCe[4]) + (d11 * GCp[2] + d12 * GCp[3]))
           + S12 * ((GCp[1] + l1 * GCp[4]) - (d11 * GCe[2] + d12 * GCe[3])))
    QCC = GCe[5] + (d21 * GCp[6] + d22 * GCp[7])
    # q_0 moves every group, q_1 groups B and C, q_2 group C
    D[3, 3] = QCC
    D[2, 3] = QBC + QCC
    D[1, 3] = QAC + D[2, 3]
    D[2, 2] = QBB + 2.0 * QBC + QCC
    D[1, 2] = QAB + QAC + D[2, 2]
    D[1, 1] = QAA + 2.0 * (QAB + QAC) + D[2, 2] + p[P_J0]
    # q_b: its terms (group A) move along e_0, normal to group A's motion with the angles
    RB = S01 * (GBe[0] + GBe[4]) - C01 * (GBp[0] + GBp[4])
    RC = S02 * (GCe[0] + GCe[4]) - C02 * (GCp[0] + GCp[4])
    D[0, 0] = GA[0] + GA[4]
    D[0, 1] = RB + RC
    D[0, 2] = RB + RC
    D[0, 3] = RC
    D[0, 4], D[0, 5] = S01 * GA[2], S01 * GA[3]
    D[0, 6], D[0, 7] = S02 * GA[6], S02 * GA[7]
    # the modal coordinates: their terms move along e_1' (link 1) or e_2' (link 2)
    for c in (2, 3):
        TB = GBe[c]
        TC = C12 * GCe[c] + S12 * GCp[c]
        D[1, c + 2] = C01 * lb * GA[c] + TB + TC
        D[2, c + 2] = TB + TC
        D[3, c + 2] = TC
    for c in (6, 7):
        TB = C12 * GBe[c] - S12 * GBp[c]
        TC = GCe[c]
        D[1, c] = C02 * lb * GA[c] + TB + TC
        D[2, c] = TB + TC
        D[3, c] = TC
    D[4, 4], D[4, 5], D[5, 5] = G[2, 2], G[2, 3], G[3, 3]
    D[6, 6], D[6, 7], D[7, 7] = G[6, 6], G[6, 7], G[7, 7]
    D[4, 6], D[4, 7] = C12 * G[2, 6], C12 * G[2, 7]
    D[5, 6], D[5, 7] = C12 * G[3, 6], C12 * G[3, 7]
    for i in range(8):
        for k in range(i + 1, 8):
            D[k, i] = D[i, k]
    _h_into(x, p, G, h, sums, c1, s1, c12, s12)


@njit(cache=True, inline="always")
def mass_and_h_at(x, p, G, ws):
    """_mass_and_h_into into the work arrays ws (work_views)."""
    _mass_and_h_into(x, p, G, ws[4], ws[5], ws[7])


@njit(cache=True)
def mass_and_h(x, p, G):
    """Mass matrix D (8x8) and Coriolis/centrifugal vector h (8), eq. 9, as new arrays."""
    ws = workspace()
    mass_and_h_at(x, p, G, ws)
    return ws[4], ws[5]


def _ldl_source(n: int) -> str:
    """The source of ldl_solve_into for an n x n matrix: the loops below, written out.

    Solve A z = b in place (z holds b on entry) for the symmetric positive definite A by
    A = L diag(d) L^T (in place of LAPACK); a pivot that is not positive makes z all NaN::

        for j:  U_ji = A_ji - sum_k<j (U_ki U_kj) / d_k   (i >= j, summed k = 0, 1, ...), d_j = U_jj
        forward:  z_i -= (U_ki / d_k) z_k,  k = 0, 1, ..., i > k;   then z_i /= d_i
        back:     z_i -= (U_ik / d_i) z_k,  i = n-1, ..., 0, k = i+1, ...

    with U = (L diag(d))^T and each division by d_k a product with 1 / d_k. Written out, the
    factor lives in registers; numba compiled the loops, inlined into rk6's kernel, as loops that
    load and store every entry and test for their end at each one, and rk6's step cost about a
    fifth more (the same arithmetic in the same order: the same bits)."""
    u = [[f"u{j}_{i}" for i in range(n)] for j in range(n)]
    lines = ["def ldl_solve_into(A, z):"]
    for j in range(n):
        lines += [f"    {u[j][i]} = A[{j}, {i}]" for i in range(j, n)]
        for k in range(j):
            lines += [f"    {u[j][i]} -= {u[k][i]} * {u[k][j]} * r{k}" for i in range(j, n)]
        lines += [f"    if not {u[j][j]} > 0.0:", "        z[:] = np.nan", "        return",
                  f"    r{j} = 1.0 / {u[j][j]}"]
    lines += [f"    z{i} = z[{i}]" for i in range(n)]
    lines += [f"    z{i} -= {u[k][i]} * r{k} * z{k}" for k in range(n) for i in range(k + 1, n)]
    lines += [f"    z{i} *= r{i}" for i in range(n)]
    lines += [f"    z{i} -= {u[i][k]} * r{i} * z{k}" for i in range(n - 1, -1, -1) for k in range(i + 1, n)]
    lines += [f"    z[{i}] = z{i}" for i in range(n)]
    return "\n".join(lines) + "\n"


_generated: dict = {"np": np}
exec(compile(_ldl_source(8), f"<{__name__}: ldl_solve_into>", "exec"), _generated)
#: ldl_solve_into(A, z): z = A^-1 z for the 8x8 symmetric positive definite A (_ldl_source). It
#: has no file for numba's cache: its callers' caches hold it. It is called, not inlined: inlined,
#: rk6's kernel took 1-2 s longer to compile and stepped no faster.
ldl_solve_into = njit(_generated["ldl_solve_into"])


@njit(cache=True)
def derivative_into(x, u, p, G, dx, ws):
    """dx = f(x, u) (eqs. 9, 11, 12) written into dx; ws: a workspace()."""
    rhs_inlined(x, u, p, G, dx, ws)


@njit(cache=True, inline="always")
def rhs_inlined(x, u, p, G, dx, ws):
    """derivative_into, inlined where it is called (rk6's kernel: once)."""
    D, h, r = ws[4], ws[5], ws[6]
    _mass_and_h_into(x, p, G, D, h, ws[7])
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
    ldl_solve_into(D, r)
    dx[:N_Q] = x[N_Q:]
    dx[N_Q:N_Q + 8] = r
    dx[N_Q + 8] = (u[1] - tau1) / p[P_JM]
    dx[N_Q + 9] = (u[2] - tau2) / p[P_JM + 1]


@njit(cache=True)
def _state_derivative(x, u, p, G, dx):
    """dx = f(x, u) written into dx, with a workspace of its own."""
    derivative_into(x, u, p, G, dx, workspace())


@njit(cache=True)
def outputs(x, p, G, out):
    """outputs_into with a work array of its own."""
    outputs_into(x, p, G, out, workspace())


@njit(cache=True, inline="always")
def outputs_into(x, p, G, out, ws):
    """out = [sigma_1, sigma_2, x_e, y_e, E_total] at state x: the plant unit's derived outputs;
    ws: the right-hand side's work arrays.

    T = 1/2 dc^T (G (x) I_2) dc + 1/2 J_0 dq_0^2 + 1/2 sum J_mi dq_mi^2 with dc = J dq (eq. 6,
    the kinetic energy that D encodes, without forming D).
    """
    y, Jt, Jdt, dc = ws[0], ws[1], ws[2], ws[3]
    _kinematics(x, p, y, Jt, Jdt, False)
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


def as_state(x) -> np.ndarray:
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
    y, Jt, Jdt = workspace()[:3]
    _kinematics(x, P.packed, y, Jt, Jdt, True)
    return y.copy(), Jt.T.copy(), Jdt.T.copy()


def mass_matrix(x, params: PlantParams | None = None) -> np.ndarray:
    """D(q_bojd) (8x8, SI), eq. 9: symmetric positive definite, independent of q_0.

    x: the state or its first 8 (or 10) coordinates; velocities are not used.
    """
    P = _params(params)
    return mass_and_h(as_state(x), P.packed, P.gram)[0]


def coriolis_vector(x, params: PlantParams | None = None) -> np.ndarray:
    """h(q_bojd, dq_bojd) (8,), eq. 9, from the full state x (20,)."""
    P = _params(params)
    return mass_and_h(as_state(x), P.packed, P.gram)[1]


def coriolis_matrix(x, params: PlantParams | None = None) -> np.ndarray:
    """H(q_bojd, dq_bojd) (8x8) of eq. 10, h = H dq_bojd, with dD/dt - 2H skew-symmetric."""
    P = _params(params)
    x = as_state(x)
    _, J, Jd = _coefficients(x, P)
    return (np.kron(P.gram, np.eye(2)) @ J).T @ Jd


def kinetic_energy(x, params: PlantParams | None = None) -> float:
    """T (J), eq. 6: 1/2 dq^T D dq + 1/2 sum J_mi dq_mi^2."""
    P = _params(params)
    x = as_state(x)
    v = x[N_Q:]
    D = mass_matrix(x, P)
    return 0.5 * v[:8] @ D @ v[:8] + 0.5 * P.J_m @ v[8:] ** 2


def potential_energy(x, params: PlantParams | None = None) -> float:
    """V (J), eqs. 7-8: 1/2 k_b q_b^2 + 1/2 sum k_dij delta_ij^2 + 1/2 sum k_mi sigma_i^2."""
    P = _params(params)
    x = as_state(x)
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
    x = as_state(x)
    y, J, _ = _coefficients(x, P)
    c = y.reshape(8, 2)
    dc = (J @ x[N_Q:N_Q + 8]).reshape(8, 2)
    cross = np.outer(c[:, 0], dc[:, 1]) - np.outer(c[:, 1], dc[:, 0])
    return float(np.sum(P.gram * cross) + P.J_0 * x[N_Q + 1])


def base_position(x, params: PlantParams | None = None) -> np.ndarray:
    """r_0 (m), the base centre of mass, with the system centre of mass at the origin (eq. 3)."""
    P = _params(params)
    y = _coefficients(as_state(x), P)[0].reshape(8, 2)
    return -(P.moments @ y) / P.m


def joint_positions(x, params: PlantParams | None = None) -> np.ndarray:
    """[O_1, O_2] (2x2, m): the joints in the inertial frame (centre of mass at the origin)."""
    P = _params(params)
    y = _coefficients(as_state(x), P)[0].reshape(8, 2)
    r0 = -(P.moments @ y) / P.m
    return np.array([r0 + y[0], r0 + y[4]])


def end_effector_position(x, params: PlantParams | None = None) -> np.ndarray:
    """[x_e, y_e] (m): the tip of link 2, p_2(l_2) = r_0 + c_4 + l_2 e_2 (v_2(l_2) = 0)."""
    P = _params(params)
    y = _coefficients(as_state(x), P)[0].reshape(8, 2)
    r0 = -(P.moments @ y) / P.m
    return r0 + y[4] + P.l_2 * y[5]


def link_deflection(x, link: int, s, params: PlantParams | None = None) -> np.ndarray:
    """v_i(s) = sum_j sin(j pi s / l_i) delta_ij (m), deflection of link i (1 or 2) at s in [0, l_i]."""
    if link not in (1, 2):
        raise ValueError(f"link must be 1 or 2, got {link!r}")
    P = _params(params)
    x = as_state(x)
    l = P.l_1 if link == 1 else P.l_2
    s = np.asarray(s, dtype=float)
    delta = x[4:6] if link == 1 else x[6:8]
    return delta[0] * np.sin(np.pi * s / l) + delta[1] * np.sin(2 * np.pi * s / l)


def joint_torque(x, params: PlantParams | None = None) -> np.ndarray:
    """tau = K_m sigma (N.m), eq. 12: the joint spring torques [tau_1, tau_2]."""
    P = _params(params)
    x = as_state(x)
    return P.K_m * (x[8:10] - x[2:4])

