"""The plant against physics: structure of D and h, independent kinetic energy, conservation laws,
the linear modes of docs/paper-corrections.md, and the integrators' accuracy."""

import numpy as np
import pytest
from numpy.polynomial.legendre import leggauss

import flexrobot.plant as plant
from flexrobot.plant import PlantParams

P = plant.DEFAULT_PARAMS
RNG = np.random.default_rng(20200101)


def random_state(rng=RNG, scale=1.0):
    """A state with large angles and realistic deformations and velocities."""
    x = np.zeros(20)
    x[0] = rng.normal(0, 0.02) * scale
    x[1:4] = rng.uniform(-np.pi, np.pi, 3)
    x[4:8] = rng.normal(0, [0.02, 0.005, 0.02, 0.005]) * scale
    x[8:10] = x[2:4] + rng.normal(0, 0.05, 2) * scale
    x[10:] = rng.normal(0, 0.5, 10) * scale
    x[[10, 14, 15, 16, 17]] *= 0.1
    return x


#: free vibration from the paper's pose with an initial deformation and velocity
PERTURBED = plant.INITIAL_STATE.copy()
PERTURBED[[0, 4, 5, 6, 7, 8, 9]] += [0.01, 0.01, 0.002, 0.005, 0.001, 0.05, -0.05]
PERTURBED[10:14] = [0.02, 0.1, -0.2, 0.3]


# ---- independent oracle: eq. 1-5 evaluated by quadrature ---------------------------------------

def _bodies(q, s1, s2, params=P):
    """Base centre r_0 and the link points r_1(s1), r_2(s2) from eqs. 1 and 3 (centre of mass at 0)."""
    th = np.cumsum(q[1:4])
    e = np.array([[np.cos(t), np.sin(t)] for t in th])
    n = np.array([[-np.sin(t), np.cos(t)] for t in th])
    l1, l2 = params.l_1, params.l_2
    v1 = q[4] * np.sin(np.pi * s1 / l1) + q[5] * np.sin(2 * np.pi * s1 / l1)
    v2 = q[6] * np.sin(np.pi * s2 / l2) + q[7] * np.sin(2 * np.pi * s2 / l2)
    base = (params.l_0 + q[0]) * e[0]
    p1 = base + np.outer(s1, e[1]) + np.outer(v1, n[1])
    p2 = base + l1 * e[1] + np.outer(s2, e[2]) + np.outer(v2, n[2])
    return p1, p2


def _quadrature(params=P, n=24):
    nodes, weights = leggauss(n)
    out = []
    for l in (params.l_1, params.l_2):
        out.append((0.5 * l * (nodes + 1), 0.5 * l * weights))
    return out


def oracle_energy_and_momentum(x, params=P):
    """T and L about the centre of mass, by quadrature of eqs. 5 and r x dr (no use of D)."""
    (s1, w1), (s2, w2) = _quadrature(params)
    q, dq = x[:8], x[10:18]
    eps = 1e-6

    def absolute(qq):
        p1, p2 = _bodies(qq, s1, s2, params)
        r0 = -(params.rho_1 * w1 @ p1 + params.rho_2 * w2 @ p2) / params.m
        return r0, r0 + p1, r0 + p2

    plus, minus, here = absolute(q + eps * dq), absolute(q - eps * dq), absolute(q)
    vel = [(a - b) / (2 * eps) for a, b in zip(plus, minus)]
    r0, r1, r2 = here
    v0, v1, v2 = vel
    cross = lambda a, b: a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    T = (0.5 * params.m_0 * v0 @ v0 + 0.5 * params.J_0 * dq[1] ** 2
         + 0.5 * params.rho_1 * w1 @ np.sum(v1**2, axis=1)
         + 0.5 * params.rho_2 * w2 @ np.sum(v2**2, axis=1)
         + 0.5 * params.J_m @ x[18:20] ** 2)
    L = (params.m_0 * cross(r0, v0) + params.J_0 * dq[1]
         + params.rho_1 * w1 @ cross(r1, v1) + params.rho_2 * w2 @ cross(r2, v2))
    return T, L, r0, r2[-1]


def test_kinetic_energy_and_momentum_match_quadrature_of_eq5():
    for _ in range(20):
        x = random_state()
        T, L, r0, _ = oracle_energy_and_momentum(x)
        assert plant.kinetic_energy(x) == pytest.approx(T, rel=1e-8)
        assert plant.angular_momentum(x) == pytest.approx(L, rel=1e-8, abs=1e-10)
        np.testing.assert_allclose(plant.base_position(x), r0, atol=1e-12)


def test_end_effector_is_tip_of_link_2():
    x = random_state()
    p1, p2 = _bodies(x[:8], np.array([P.l_1]), np.array([P.l_2]))
    r0 = plant.base_position(x)
    np.testing.assert_allclose(plant.end_effector_position(x), r0 + p2[0], atol=1e-14)
    np.testing.assert_allclose(plant.joint_positions(x)[1], r0 + p1[0], atol=1e-14)


def test_link_deflection_and_joint_torque():
    x = random_state()
    for link, (d1, d2), l in ((1, x[4:6], P.l_1), (2, x[6:8], P.l_2)):
        np.testing.assert_allclose(plant.link_deflection(x, link, [0.0, l]), 0.0, atol=1e-15)  # pinned ends
        assert plant.link_deflection(x, link, l / 2) == pytest.approx(d1)  # sin(pi/2), sin(pi)
        assert plant.link_deflection(x, link, l / 4) == pytest.approx(d1 * np.sin(np.pi / 4) + d2)
    # the deflected link point of eq. 1 is the chord point plus v e' (independent oracle above)
    s = np.array([0.3])
    p1, _ = _bodies(x[:8], s, s)
    th1 = x[1] + x[2]
    chord = (P.l_0 + x[0]) * np.array([np.cos(x[1]), np.sin(x[1])]) + s[0] * np.array([np.cos(th1), np.sin(th1)])
    np.testing.assert_allclose(p1[0] - chord, plant.link_deflection(x, 1, 0.3) * np.array([-np.sin(th1), np.cos(th1)]), atol=1e-15)
    with pytest.raises(ValueError, match="link must be 1 or 2"):
        plant.link_deflection(x, 3, 0.1)


# ---- structure of eq. 9 -------------------------------------------------------------------------

def test_mass_matrix_symmetric_positive_definite():
    for _ in range(200):
        D = plant.mass_matrix(random_state(scale=3.0))
        np.testing.assert_allclose(D, D.T, rtol=0, atol=1e-13)
        assert np.linalg.eigvalsh(D).min() > 0


def test_mass_matrix_independent_of_base_attitude():
    x = random_state()
    D = plant.mass_matrix(x)
    for q0 in np.linspace(-3, 3, 7):
        y = x.copy()
        y[1] = q0
        np.testing.assert_allclose(plant.mass_matrix(y), D, rtol=1e-13, atol=1e-13)


def _dD_dq(x, eps=1e-6):
    """dD/dq_i by central differences (8, 8, 8), index i first."""
    out = np.empty((8, 8, 8))
    for i in range(8):
        xp, xm = x.copy(), x.copy()
        xp[i] += eps
        xm[i] -= eps
        out[i] = (plant.mass_matrix(xp) - plant.mass_matrix(xm)) / (2 * eps)
    return out


def test_h_equals_lagrangian_expression_from_numerical_dD():
    """h_k = sum_ij (dD_kj/dq_i - 1/2 dD_ij/dq_k) dq_i dq_j (Lagrange's equations, eq. 9)."""
    for _ in range(10):
        x = random_state()
        dq = x[10:18]
        dD = _dD_dq(x)
        h_ref = np.einsum("ikj,i,j->k", dD, dq, dq) - 0.5 * np.einsum("kij,i,j->k", dD, dq, dq)
        h = plant.coriolis_vector(x)
        assert np.linalg.norm(h - h_ref) <= 1e-7 * np.linalg.norm(h_ref)


def test_coriolis_matrix_factorizes_h_and_is_skew_compatible():
    """h = H dq and dD/dt - 2H skew-symmetric (property 3 of section 2.2)."""
    x = random_state()
    dq = x[10:18]
    H = plant.coriolis_matrix(x)
    np.testing.assert_allclose(H @ dq, plant.coriolis_vector(x), rtol=1e-12, atol=1e-12)
    Ddot = np.einsum("ikj,i->kj", _dD_dq(x), dq)
    W = Ddot - 2 * H
    np.testing.assert_allclose(W + W.T, 0, atol=1e-7 * np.abs(W).max())


def test_state_derivative_solves_eq9_and_motor_equations():
    x = random_state()
    u = np.array([3.0, -2.0, 1.5])
    dx = plant.state_derivative(0.0, x, u)
    np.testing.assert_array_equal(dx[:10], x[10:])
    sigma = x[8:10] - x[2:4]
    tau = P.K_m * sigma
    lhs = plant.mass_matrix(x) @ dx[10:18] + plant.coriolis_vector(x)
    rhs = np.concatenate([[-P.k_b * x[0], u[0]], tau, -P.k_delta * x[4:8]])
    np.testing.assert_allclose(lhs, rhs, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(P.J_m * dx[18:20] + tau, u[1:], rtol=1e-12)
    np.testing.assert_allclose(plant.joint_torque(x), tau)


def test_state_derivative_params_argument():
    stiff = PlantParams(k_b=5000.0)
    x = PERTURBED
    assert not np.allclose(plant.state_derivative(0, x, np.zeros(3), stiff),
                           plant.state_derivative(0, x, np.zeros(3)))
    np.testing.assert_array_equal(plant.state_derivative(0, x, np.zeros(3), None),
                                  plant.state_derivative(0, x, np.zeros(3), PlantParams()))


# ---- parameters ---------------------------------------------------------------------------------

def test_modal_stiffness_correct_and_printed():
    np.testing.assert_allclose(P.k_delta, [1443.1, 23089.6, 1443.1, 23089.6], rtol=5e-5)
    np.testing.assert_allclose(PlantParams(printed_modal_stiffness=True).k_delta, 75.0)


@pytest.mark.parametrize("field,value", [("m_0", -40.0), ("l_1", 0.0), ("k_b", float("nan")),
                                         ("EI_2", -1.0), ("J_m1", "heavy")])
def test_invalid_parameter_is_named(field, value):
    with pytest.raises(ValueError, match=rf"{field} = {value!r}"):
        PlantParams(**{field: value})


# ---- linear modes (docs/paper-corrections.md) -------------------------------------------------------------------

def _assert_printed(values, printed, decimals):
    np.testing.assert_array_equal(np.round(values, decimals), np.array(printed))


def test_natural_frequencies_at_initial_pose_match_errata():
    w = plant.natural_frequencies(plant.INITIAL_STATE)
    np.testing.assert_allclose(w[:3], 0, atol=1e-5)
    _assert_printed(w[3:], [11.29, 22.56, 24.07, 35.81, 71.30, 110.05, 225.30], 2)
    w_printed = plant.natural_frequencies(plant.INITIAL_STATE, PlantParams(printed_modal_stiffness=True))
    _assert_printed(w_printed[3:5], [5.390, 7.075], 3)
    _assert_printed(w_printed[5:], [10.27, 13.70, 17.86, 23.15, 29.57], 2)


def test_compensated_joint_modes_match_errata():
    w = plant.natural_frequencies(plant.INITIAL_STATE, K_c=[104.0, 88.0])
    _assert_printed(w[[7, 9]], [209.5, 229.4], 1)


def test_isolated_pinned_pinned_link_frequencies():
    w = [np.sqrt(P.k_delta[2 * i:2 * i + 2] / (rho * l / 2))
         for i, (rho, l) in enumerate(((P.rho_1, P.l_1), (P.rho_2, P.l_2)))]
    _assert_printed(np.concatenate(w), [23.45, 93.79, 41.82, 167.29], 2)


# ---- conservation laws under integration --------------------------------------------------------

TIGHT = dict(method="dopri5", rtol=1e-12, atol=1e-15)
#: the default, rk6 (one step per millisecond: 10 per communication step of 0.01 s below)
RK6 = dict(method="rk6")


@pytest.mark.parametrize("settings,bound", [
    (TIGHT, 1e-9),
    (RK6, 1e-7),  # measured 4.6e-8 over 10 s
])
def test_energy_conserved_without_input(settings, bound):
    X = plant.simulate(PERTURBED, np.zeros(3), 10.0, 0.01, plant.Integrator(**settings))
    E = np.array([plant.total_energy(x) for x in X])
    assert E[0] > 0.1
    assert np.abs(E - E[0]).max() <= bound * E[0]


@pytest.mark.parametrize("settings", [TIGHT, RK6])
def test_angular_momentum_conserved_with_motor_torques(settings):
    u = np.array([0.0, 2.0, -1.0])
    X = plant.simulate(PERTURBED, u, 5.0, 0.01, plant.Integrator(**settings))
    L = np.array([plant.angular_momentum(x) for x in X])
    scale = np.abs(L).max()
    assert scale > 0.1
    assert np.abs(L - L[0]).max() <= 1e-9 * scale
    # while the base torque changes it at the rate tau_0
    Xb = plant.simulate(PERTURBED, np.array([1.5, 0, 0]), 1.0, 0.01, plant.Integrator(**settings))
    assert plant.angular_momentum(Xb[-1]) - plant.angular_momentum(Xb[0]) == pytest.approx(1.5, rel=1e-8)


@pytest.mark.parametrize("settings", [TIGHT, RK6])
def test_energy_changes_by_work_done(settings):
    """E(T) - E(0) = tau_0 (q_0(T) - q_0(0)) + tau_m . (q_m(T) - q_m(0)) for a constant input."""
    u = np.array([1.0, 3.0, -2.0])
    X = plant.simulate(PERTURBED, u, 3.0, 0.01, plant.Integrator(**settings))
    work = u[0] * (X[-1, 1] - X[0, 1]) + u[1:] @ (X[-1, 8:10] - X[0, 8:10])
    dE = plant.total_energy(X[-1]) - plant.total_energy(X[0])
    assert abs(work) > 1.0
    assert dE == pytest.approx(work, rel=1e-9)


# ---- integrators over communication steps -------------------------------------------------------

@pytest.fixture(scope="module")
def reference_5s():
    return plant.simulate(PERTURBED, np.zeros(3), 5.0, 1e-3, plant.Integrator(**TIGHT))


@pytest.mark.parametrize("settings,bound", [
    (dict(method="rk6"), 1e-8),             # the default, one step per 1 ms: measured 1.3e-9
    (dict(method="dopri5"), 1e-8),          # measured 1.1e-9 (docs/plant.md)
    (dict(method="rk4"), 5e-7),             # 0.25 ms substeps, measured 7.0e-8
    (dict(method="rk4", max_substep=1e-3), 1e-4),  # one RK4 step per 1 ms, measured 2.1e-5
])
def test_integrator_error_against_tight_reference(reference_5s, settings, bound):
    X = plant.simulate(PERTURBED, np.zeros(3), 5.0, 1e-3, plant.Integrator(**settings))
    err = np.abs(X[:, :10] - reference_5s[:, :10]).max()
    assert err <= bound
    assert err >= bound / 1000  # the bound is meaningful for this method


def test_one_rk4_step_per_10ms_damps_the_stiff_modes():
    """Why the plant never takes one RK4 step per 10 ms (docs/paper-corrections.md): energy leaks numerically."""
    Xc = plant.simulate(PERTURBED, np.zeros(3), 5.0, 1e-2, plant.Integrator(method="rk4", max_substep=1e-2))
    E0, E = plant.total_energy(Xc[0]), plant.total_energy(Xc[-1])
    assert E < 0.9 * E0


@pytest.mark.parametrize("method", plant.METHODS)
def test_integrator_reports_divergence(method):
    bad = PERTURBED.copy()
    bad[5] = np.nan
    with pytest.raises(plant.IntegrationError, match="non-finite"):
        plant.Integrator(method=method).advance(bad, np.zeros(3), 1e-3)
    with pytest.raises(ValueError, match="method"):
        plant.Integrator(method="euler")
    with pytest.raises(ValueError, match="rk6_max_substep"):
        plant.Integrator(rk6_max_substep=0.0)


@pytest.mark.parametrize("settings,steps", [(dict(method="rk4", max_substep=5e-4), 2),
                                            (dict(method="rk6"), 1)])
def test_fixed_substeps_cover_the_step_exactly(settings, steps):
    """Two communication steps of h equal one of 2h split into the same substeps."""
    integ = plant.Integrator(**settings)
    a = integ.advance(integ.advance(PERTURBED, np.ones(3), 1e-3), np.ones(3), 1e-3)
    b = plant.Integrator(**settings).advance(PERTURBED, np.ones(3), 2e-3)
    np.testing.assert_allclose(a, b, rtol=1e-13, atol=1e-15)
    assert plant.integrate.substeps(1e-3, integ.rk6_max_substep if integ.method == "rk6"
                                     else integ.max_substep) == steps


# ---- the rk6 tableau ---------------------------------------------------------------------------

def test_rk6_tableau_has_order_six():
    """All 37 order conditions up to order 6 hold (the number of rooted trees: 1, 1, 2, 4, 9, 20),
    and not all 48 of order 7: the formula is of order 6 exactly."""
    from flexrobot.plant.integrate import order_condition, rooted_trees

    A, b = plant.integrate._RK6_A, plant.integrate._RK6_B
    assert [len(rooted_trees(p)) for p in range(1, 8)] == [1, 1, 2, 4, 9, 20, 48]
    assert np.allclose(np.triu(A), 0.0)  # explicit
    for p in range(1, 7):
        for tree in rooted_trees(p):
            assert abs(order_condition(A, b, tree)) < 1e-13, (p, tree)
    assert max(abs(order_condition(A, b, t)) for t in rooted_trees(7)) > 1e-3
    # the classical RK4 tableau, as a check of the conditions themselves: order 4 exactly
    A4 = np.array([[0, 0, 0, 0], [0.5, 0, 0, 0], [0, 0.5, 0, 0], [0, 0, 1, 0]])
    b4 = np.array([1, 2, 2, 1]) / 6
    assert all(abs(order_condition(A4, b4, t)) < 1e-15 for p in range(1, 5) for t in rooted_trees(p))
    assert max(abs(order_condition(A4, b4, t)) for t in rooted_trees(5)) > 1e-3


def test_plant_unit_declares_rk6_as_default():
    from flexrobot.plant.plantunit import PlantUnit

    declared = {v.name: v for v in PlantUnit.VARIABLES}
    assert declared["integrator"].start == "rk6" == plant.Integrator().method
    assert all(m in declared["integrator"].description for m in plant.METHODS)
    assert declared["rk6_max_substep"].start == plant.Integrator().rk6_max_substep == 1e-3


def test_eager_derived_outputs_are_those_a_refresh_computes():
    """Unit.eager_outputs: the step's kernel writes sigma, the end effector and E_total at its
    end, and a state set brings them up to date: bitwise what refresh_outputs computes, so an
    engine may read y without refreshing."""
    from flexrobot.plant.plantunit import PlantUnit

    starts = {"q_1_start": 0.7, "q_m1_start": 0.75, "dq_2_start": 0.3, "delta_11_start": 1e-3}
    eager, lazy = PlantUnit(**starts), PlantUnit(**starts)
    assert eager.eager_outputs()
    for unit in (eager, lazy):
        unit.initialize(0.0)
    assert np.array_equal(eager.y, (lazy.refresh_outputs(), lazy.y)[1])
    saved = None
    for k in range(20):
        for unit in (eager, lazy):
            unit.u[:] = [5.0 * np.sin(k), 40.0, -30.0]
            unit.do_step(k * 1e-3, 1e-3)
        saved = lazy.get_state() if k == 5 else saved  # (its derived outputs out of date)
        lazy.refresh_outputs()
        assert np.array_equal(eager.y, lazy.y), k
    eager.set_state(saved)
    lazy.set_state(saved)
    lazy.refresh_outputs()
    assert np.array_equal(eager.y, lazy.y) and not np.array_equal(eager.y[-1], 0.0)


def test_the_kernels_matrix_view_is_reshape_without_a_copy():
    from numba import njit, typeof

    from flexrobot.contract.views import matrix_view

    @njit
    def view(a, rows, cols):
        return matrix_view(a, rows, cols)

    w = np.arange(30.0)
    v = view(w[4:16], 3, 4)
    assert str(typeof(v)) == "array(float64, 2d, C)"
    np.testing.assert_array_equal(v, w[4:16].reshape(3, 4))
    v[2, 1] = -1.0  # the same data
    assert w[4 + 2 * 4 + 1] == -1.0


def _ldl_loops(A, b):
    """ldl_solve_into's arithmetic as the loops of its docstring, in Python floats."""
    n, U, r, z = len(b), [[0.0] * len(b) for _ in b], [0.0] * len(b), [float(v) for v in b]
    for j in range(n):
        for i in range(j, n):
            U[j][i] = float(A[j, i])
        for k in range(j):
            for i in range(j, n):
                U[j][i] -= U[k][i] * U[k][j] * r[k]
        r[j] = 1.0 / U[j][j]
    for k in range(n):
        for i in range(k + 1, n):
            z[i] -= U[k][i] * r[k] * z[k]
    z = [v * d for v, d in zip(z, r)]
    for i in range(n - 1, -1, -1):
        for k in range(i + 1, n):
            z[i] -= U[i][k] * r[i] * z[k]
    return np.array(z)


def test_written_out_ldl_solve_is_the_loops_bit_for_bit_and_nan_when_not_positive_definite():
    from flexrobot.plant.model import ldl_solve_into

    rng = np.random.default_rng(7)
    for x in [plant.rest_state([0.3, 0.4, -0.2])] + [rng.normal(0, 0.3, 20) for _ in range(20)]:
        D, b = plant.mass_matrix(x), rng.normal(0, 1, 8)
        z = b.copy()
        ldl_solve_into(D, z)
        assert np.array_equal(z, _ldl_loops(D, b))
        np.testing.assert_allclose(D @ z, b, rtol=0, atol=1e-10 * np.abs(b).max() * np.linalg.cond(D))
    z = np.ones(8)
    ldl_solve_into(np.diag([1.0, 2.0, 3.0, -1.0, 1.0, 1.0, 1.0, 1.0]), z)
    assert np.isnan(z).all()
