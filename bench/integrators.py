"""The study behind the plant's default integrator (docs/plant.md): candidates at equal error.

    python bench/integrators.py [--quick] [--closed-loop]

Over one 1 ms communication step with the input held, the plant is not stiff (its fastest mode,
near 225 rad/s, gives omega h = 0.23), so explicit formulas are not held back by stability and
the step is set by accuracy: a high order buys it with few right-hand sides. This script runs
fixed-step explicit Runge-Kutta tableaus of order 4 to 8, each with 1 to 8 equal substeps per
macro step, through one generic compiled kernel (so that their costs compare), and the package's
adaptive dopri5, on the 5 s free vibration of bench/bench_plant.py. For each: right-hand-side
evaluations per macro step, microseconds per macro step inside compiled code (best of repeats),
the max coordinate error over 5 s against dopri5 at rtol 1e-12 (rad and m) and the relative
energy drift. It also checks each tableau's order conditions (rooted trees up to order 8) and
gives its stability on the imaginary axis (where the plant's lightly damped modes lie): the largest
omega h with |R(i omega h)| <= 1, and |R| - 1 per substep for the fastest mode (225.3 rad/s).

``--closed-loop`` also runs scenarios/paper-ilrci.toml in the direct engine with ``rk6`` and
``dopri5`` (final errors, checks, wall time), and measures every candidate's local error per
macro step along the closed loop: from the recorded state and held input of every tenth step,
one macro step against a tight dopri5 step.

Candidates (the tableau sources):

- rk4: the classical fourth-order formula, 4 stages;
- dp5: the fifth-order formula of Dormand-Prince 5(4) (the package's dopri5 tableau), 6 stages;
- rk6: the sixth-order formula of Tsitouras & Papakostas' NEW6(4), 7 stages (the package's);
- vern7: the seventh-order formula of J. H. Verner's "most efficient" 7(6) pair (RKV76.IIa,
  https://www.sfu.ca/~jverner/), 9 stages (the pair's 10th is for its error estimate only);
- dop853: the eighth-order formula of Hairer's DOP853 (coefficients from scipy's
  ``scipy.integrate._ivp.dop853_coefficients``), 12 stages.
"""

import argparse
import timeit

import numpy as np
from numba import njit
from scipy.integrate._ivp import dop853_coefficients

import flexrobot.plant as plant
from flexrobot.plant import integrate, model
from flexrobot.plant.integrate import order_condition, rooted_trees

X0 = plant.INITIAL_STATE.copy()
X0[[0, 4, 5, 6, 7, 8, 9]] += [0.01, 0.01, 0.002, 0.005, 0.001, 0.05, -0.05]
X0[10:14] = [0.02, 0.1, -0.2, 0.3]
U = np.zeros(3)
H = 1e-3
P = plant.DEFAULT_PARAMS
TIGHT = dict(method="dopri5", rtol=1e-12, atol=1e-15)


def _vern7():
    """Verner's efficient 7(6) pair, the 9 stages of its seventh-order formula."""
    A = np.zeros((9, 9))
    A[1, 0] = 0.005
    A[2, :2] = [-1.076790123456790123456790123456790123457, 1.185679012345679012345679012345679012346]
    A[3, [0, 2]] = [0.04083333333333333333333333333333333333333, 0.1225]
    A[4, [0, 2, 3]] = [0.6389139236255726780508121615993336109954,
                       -2.455672638223656809662640566430653894211,
                       2.272258714598084131611828404831320283215]
    A[5, [0, 2, 3, 4]] = [-2.661577375018757131119259297861818119279,
                          10.80451388645613769565396655365532838482,
                          -8.353914657396199411968048547819291691541,
                          0.8204875949566569791420417341743839209619]
    A[6, [0, 2, 3, 4, 5]] = [6.067741434696770992718360183877276714679,
                             -24.71127363591108579734203485290746001803,
                             20.42751793078889394045773111748346612697,
                             -1.906157978816647150624096784352757010879,
                             1.006172249242068014790040335899474187268]
    A[7, [0, 2, 3, 4, 5, 6]] = [12.05467007625320299509109452892778311648,
                                -49.75478495046898932807257615331444758322,
                                41.14288863860467663259698416710157354209,
                                -4.461760149974004185641911603484815375051,
                                2.042334822239174959821717077708608543738,
                                -0.09834843665406107379530801693870224403537]
    A[8, [0, 2, 3, 4, 5, 6, 7]] = [10.13814652288180787641845141981689030769,
                                   -42.64113603171750214622846006736635730625,
                                   35.76384003992257007135021178023160054034,
                                   -4.348022840392907653340370296908245943710,
                                   2.009862268377035895441943593011827554771,
                                   0.3487490460338272405953822853053145879140,
                                   -0.2714390051048312842371587140910297407572]
    b = np.zeros(9)
    b[[0, 3, 4, 5, 6, 7, 8]] = [0.04715561848627222170431765108838175679569,
                                0.2575056429843415189596436101037687580986,
                                0.2621665397741262047713863095764527711129,
                                0.1521609265673855740323133199165117535523,
                                0.4939969170032484246907175893227876844296,
                                -0.2943031171403250441557244744092703429139,
                                0.08131747232495109999734599440136761892478]
    return A, b


def _rk4():
    A = np.zeros((4, 4))
    A[1, 0], A[2, 1], A[3, 2] = 0.5, 0.5, 1.0
    return A, np.array([1, 2, 2, 1]) / 6


#: name -> (A, b, substep counts to try)
TABLEAUS = {
    "rk4": (*_rk4(), (4, 6, 8)),
    "dp5": (integrate._A[:6, :6].copy(), integrate._B[:6].copy(), (1, 2, 3)),
    "rk6": (integrate._RK6_A, integrate._RK6_B, (1, 2)),
    "vern7": (*_vern7(), (1, 2)),
    "dop853": (dop853_coefficients.A[:12, :12].copy(), dop853_coefficients.B.copy(), (1,)),
}


# ---- order conditions ------------------------------------------------------------------------

def order_of(A, b, max_order=8):
    """The highest order p such that every order condition up to p holds (to 1e-12)."""
    for p in range(1, max_order + 1):
        if any(abs(order_condition(A, b, tree)) > 1e-12 for tree in rooted_trees(p)):
            return p - 1
    return max_order


def stability(A, b, omega_h):
    """(largest y with |R(iy)| <= 1 on the imaginary axis, |R(i omega_h)| - 1), where
    R(z) = 1 + sum_k b^T A^(k-1) 1 z^k (explicit: A is nilpotent) is the stability function."""
    coef, v = [1.0], np.ones(len(b))
    for _ in range(len(b)):
        coef.append(b @ v)
        v = A @ v
    gain = lambda y: np.abs(np.polynomial.polynomial.polyval(1j * y, coef))
    ys = np.arange(1e-4, 6.0, 1e-4)
    unstable = np.flatnonzero(gain(ys) > 1 + 1e-15)  # beyond rounding
    limit = ys[unstable[0] - 1] if unstable.size else ys[-1]
    return limit, gain(omega_h) - 1


OMEGA_MAX = 225.3  # rad/s, the plant's fastest mode at the paper's pose (docs/plant.md)


# ---- the generic fixed-step kernel -------------------------------------------------------------

@njit(cache=True)
def _erk(x, u, p, G, h, n, A, b):
    """n steps of the explicit Runge-Kutta tableau (A, b) of size h/n from x with u held."""
    s = b.shape[0]
    dt = h / n
    K = np.empty((s, model.N_X))
    y = x.copy()
    tmp = np.empty(model.N_X)
    ws = model.workspace()
    for _ in range(n):
        for st in range(s):
            for i in range(model.N_X):
                acc = 0.0
                for j in range(st):
                    acc += A[st, j] * K[j, i]
                tmp[i] = y[i] + dt * acc
            model.derivative_into(tmp, u, p, G, K[st], ws)
        for i in range(model.N_X):
            acc = 0.0
            for j in range(s):
                acc += b[j] * K[j, i]
            y[i] += dt * acc
    return y


@njit(cache=True)
def _erk_run(x0, u, p, G, h, steps, n, A, b):
    """The states at 0, h, ..., steps h."""
    out = np.empty((steps + 1, model.N_X))
    out[0] = x0
    for k in range(steps):
        out[k + 1] = _erk(out[k], u, p, G, h, n, A, b)
    return out


@njit(cache=True)
def _dopri5_run(x0, u, h, steps, work):
    """The states at 0, h, ..., steps h with the adaptive dopri5 (work: its integrator's work
    array), and its RHS evaluations."""
    out = np.empty((steps + 1, model.N_X))
    out[0] = x0
    evaluations = 0.0
    for k in range(steps):
        out[k + 1] = out[k]
        integrate._dopri5(out[k + 1], u, h, work)
        evaluations += work[integrate.W_SET + integrate.S_EVALUATIONS]
    return out, evaluations


def best_of(n_repeat, fn):
    return min(timeit.repeat(fn, number=1, repeat=n_repeat))


def error_and_drift(X, ref):
    E0 = plant.total_energy(X[0])
    err = np.abs(X[:, :10] - ref[:, :10]).max()
    dE = max(abs(plant.total_energy(x) - E0) for x in X) / E0
    return err, dE


def open_loop(t_end, cost_steps, repeat):
    p, G = P.packed, P.gram
    steps = int(round(t_end / H))
    ref = plant.simulate(X0, U, t_end, H, plant.Integrator(**TIGHT))
    print(f"free vibration, {t_end:g} s at 1 ms; cost over {cost_steps} macro steps, best of "
          f"{repeat}; stable to: omega h on the imaginary axis; |R|-1: per substep at "
          f"{OMEGA_MAX} rad/s")
    print(f"   {'candidate':22s} {'order':>5s} {'stable to':>9s} {'|R|-1':>9s} {'RHS/step':>8s} "
          f"{'us/step':>8s} {'max |dq|':>9s} {'|dE|/E':>9s}")
    for name, (A, b, substeps) in TABLEAUS.items():
        order = order_of(A, b)
        for n in substeps:
            limit, growth = stability(A, b, OMEGA_MAX * H / n)
            X = _erk_run(X0, U, p, G, H, steps, n, A, b)
            wall = best_of(repeat, lambda: _erk_run(X0, U, p, G, H, cost_steps, n, A, b))
            err, dE = error_and_drift(X, ref)
            label = f"{name}, {n} per 1 ms"
            print(f"   {label:22s} {order:5d} {limit:9.3f} {growth:9.1e} {n * len(b):8d} "
                  f"{wall / cost_steps * 1e6:8.2f} {err:9.1e} {dE:9.1e}")
    for rtol, atol in ((1e-9, 1e-12), (1e-7, 1e-10)):
        def work():
            return plant.Integrator(method="dopri5", rtol=rtol, atol=atol).work

        X, evaluations = _dopri5_run(X0, U, H, steps, work())
        wall = best_of(repeat, lambda: _dopri5_run(X0, U, H, cost_steps, work()))
        err, dE = error_and_drift(X, ref)
        label = f"dopri5, rtol {rtol:g}"
        print(f"   {label:22s} {5:5d} {'':9s} {'':9s} {evaluations / steps:8.1f} "
              f"{wall / cost_steps * 1e6:8.2f} {err:9.1e} {dE:9.1e}")


def closed_loop_study(t_end):
    from flexrobot.robot.paper import closed_loop
    from flexrobot.robot.run import run_scenario
    from flexrobot.robot import load_scenario

    scenario = "scenarios/paper-ilrci.toml"
    print(f"\n{scenario}, direct engine, {t_end:g} s")
    runs = {}
    for method in ("dopri5", "rk6"):
        runs[method] = s = run_scenario(scenario, {"plant.integrator": method,
                                                   "experiment.stop_time": t_end},
                                        engine="direct", plots=False)
        passed = sum(c["passed"] is True for c in s["checks"])  # None: skipped (window not run)
        errors = ", ".join(f"{e:.12g}" for e in s["metrics"]["final_error"])
        print(f"   {method:7s} final error [{errors}] rad, {passed}/{len(s['checks'])} checks "
              f"passed, wall {s['wall_time_s']:.2f} s")
    a, b = runs["rk6"], runs["dopri5"]
    d_final = np.abs(np.subtract(a["metrics"]["final_error"], b["metrics"]["final_error"])).max()
    d_checks = max((abs(x["value"] - y["value"]) / abs(y["value"])
                    for x, y in zip(a["checks"], b["checks"])
                    if y.get("value") is not None and np.isfinite(y["value"])),
                   default=0.0)
    print(f"   rk6 - dopri5: final error by at most {d_final:.1e} rad, check values by at most "
          f"{d_checks:.1e} relative")

    # the closed loop's states and held inputs, every step (rk6: stateless, so each step can be
    # taken again from its recorded state and input, which checks the pairing below)
    spec = load_scenario(scenario).components
    record = [f"plant.{n}" for n in plant.STATE_NAMES] + [f"plant.{n}" for n in plant.INPUT_NAMES]
    r = closed_loop(t_end, H, plant={"integrator": "rk6"}, slow=spec["slow"].parameters,
                    fast=spec["fast"].parameters, record=record)
    rows = r.array()
    X, Uh = rows[:, :model.N_X], rows[:, model.N_X:]  # Uh[k + 1] is held over [t_k, t_k+1)
    integ = plant.Integrator(method="rk6")
    assert np.array_equal(integ.advance(X[100], Uh[101], H), X[101])
    ks = range(0, len(X) - 1, 10)
    tight = plant.Integrator(method="dopri5", rtol=1e-13, atol=1e-16)
    ref = np.array([tight.advance(X[k], Uh[k + 1], H) for k in ks])
    p, G = P.packed, P.gram
    print(f"   local error of one 1 ms macro step along the closed loop ({len(ks)} steps, "
          f"max |u| = {np.abs(Uh).max(axis=0).round(0)} N.m), against dopri5 rtol 1e-13:")
    print(f"   {'candidate':22s} {'max |dq|':>9s} {'max |d dq/dt|':>14s}")
    for name, (A, b, substeps) in TABLEAUS.items():
        for n in substeps[:1]:
            Y = np.array([_erk(X[k], Uh[k + 1], p, G, H, n, A, b) for k in ks])
            label = f"{name}, {n} per 1 ms"
            print(f"   {label:22s} {np.abs(Y[:, :10] - ref[:, :10]).max():9.1e} "
                  f"{np.abs(Y[:, 10:] - ref[:, 10:]).max():14.1e}")
    integ = plant.Integrator(method="dopri5")
    Y = np.array([integ.advance(X[k], Uh[k + 1], H) for k in ks])
    print(f"   {'dopri5, rtol 1e-9':22s} {np.abs(Y[:, :10] - ref[:, :10]).max():9.1e} "
          f"{np.abs(Y[:, 10:] - ref[:, 10:]).max():14.1e}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="short horizons, one repeat")
    ap.add_argument("--closed-loop", action="store_true", help="also the paper's closed loop")
    args = ap.parse_args(argv)
    if args.quick:
        open_loop(0.05, 50, 1)
    else:
        open_loop(5.0, 2000, 5)
    if args.closed_loop:
        closed_loop_study(0.2 if args.quick else 20.0)


if __name__ == "__main__":
    main()
