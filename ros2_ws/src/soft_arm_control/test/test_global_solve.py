"""The outer loop's global solve (global_kernel.py): exact on a manufactured problem with a known
solution, bitwise equal to its Python reference, never worse than the sweep it starts from, and in
closed loop it meets the design equation wherever the least-squares baseline does (Step 19 item 5)."""
from pathlib import Path

import numpy as np
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_control import global_kernel as gk
from soft_arm_control.controller import Controller
from soft_arm_control.outer_loop import STATUS_OK, OuterLoop
from soft_arm_control.sweep_kernel import element_force
from soft_arm_control.targets import Target

PAPER_DAMPED = Path(__file__).resolve().parents[2] / "soft_arm_bringup" / "config" / "paper_damped.yaml"


def manufactured(n=11, seed=0):
    rng = np.random.default_rng(seed)
    mass = np.full(n, 0.05)
    mass[0] = mass[-1] = 0.025
    w = mass / mass.sum()
    a = np.stack([0.05 * rng.standard_normal(n - 1), 1 + 0.02 * rng.standard_normal(n - 1)], axis=1)
    theta = 0.1 * rng.standard_normal(n - 1)
    k_v = np.vstack([[4.0, 4.0], rng.uniform(1, 8, (n - 1, 2))])
    pt = rng.standard_normal((n, 2))
    f = np.zeros((n, 2))
    for e in range(n - 1):
        f[e] = element_force(theta[e], a[e, 0], a[e, 1], 1.0, 1.5)[:2]
    b = np.zeros((n, 2))
    for j in range(1, n):
        b[j] = (f[j] - f[j - 1]) / mass[j] + k_v[j] * pt[j]   # so that (theta, k_v) solves it exactly
    start = theta + 0.05 * rng.standard_normal(n - 1)
    return start, a, b, pt, mass, w


def run(fn, start, a, b, pt, mass, w):
    return fn(start, np.full((mass.size, 2), 4.0), a, b, pt, mass, w, 1.0, 1.5, 4.0, 4.0, 1e-3, 1e3, 1e-20, 50, 1e-12)


def test_meets_a_manufactured_problem_to_1e_10():
    for seed in range(3):
        args = manufactured(seed=seed)
        theta, k_v, r, f, it, ok = run(gk.solve, *args)
        scale = np.abs(args[2]).max()
        print(f"\nseed {seed}: {it} iterations, max |r| / max |b| = {np.abs(r).max() / scale:.1e}")
        assert ok and np.abs(r).max() <= 1e-10 * scale
        assert np.all(k_v[1:] >= 1e-3) and np.all(k_v[1:] <= 1e3)


def test_compiled_equals_its_python_reference_bit_for_bit():
    args = manufactured(n=21, seed=5)
    for x, y in zip(run(gk.solve, *args), run(gk.solve.py_func, *args), strict=True):
        assert np.array_equal(np.asarray(x), np.asarray(y))


def test_returns_the_least_squares_point_of_a_problem_made_infeasible():
    """With p~_t = 0 no gain has any grip: N-1 angles for 2(N-1) equations. The solve must land on
    the least-squares point, which scipy's least_squares finds independently."""
    from scipy.optimize import least_squares

    start, a, b, pt, mass, w = manufactured(n=11, seed=2)
    pt[:] = 0.0
    theta, k_v, r, f, it, ok = run(gk.solve, start, a, b, pt, mass, w)
    kv0 = np.full((11, 2), 4.0)

    def weighted(th):
        res = gk.residuals.py_func(th, kv0, a, b, pt, mass, 1.0, 1.5)[0]
        return (np.sqrt(w)[1:, None] * res[1:]).ravel()
    ref = least_squares(weighted, start, xtol=1e-15, ftol=1e-15, gtol=1e-15)
    mine = float(np.sum(weighted(theta) ** 2))
    best = float(np.sum(ref.fun ** 2))
    print(f"\ninfeasible: objective {mine:.12e} (scipy {best:.12e}), {it} iterations")
    assert best > 1e-6                           # it really is infeasible
    assert abs(mine - best) <= 1e-10 * best      # and this is its least-squares point


def test_in_closed_loop_it_meets_the_equation_wherever_the_baseline_does():
    """paper_damped, 4 s (the baseline costs 50 ms a step): the global solve, started from the
    previous step's point (global_start: previous, the default), replayed on the baseline's own
    states meets the equation at every state where the baseline does, with a median residual no
    larger; and its own closed loop meets it on more steps than the baseline's, median no larger.
    Started from the sweep's answer only (global_start: sweep) its own loop drifts into states
    where the equation cannot hold: 44.9 % of steps against the baseline's 56.1 % (10 s: 41.6
    against 54.7 %, and 65.4 % with the continuation; docs/controller.md)."""
    duration = 4.0
    sc = load_scenario(PAPER_DAMPED, {"controller.outer.solver": "least_squares_baseline"})
    base = run_closed_loop(sc, duration=duration)
    base_ok = base.status[:-1] == STATUS_OK
    base_median = float(np.median(base.residual_rel[:-1]))
    solver, target = Controller.from_scenario(sc).outer.solver, Target.from_scenario(sc)
    replay = OuterLoop(solver.params, solver.gains, global_solve=True)
    results = [replay.solve(base.p[k], base.v[k], target(base.t[k]), theta=base.theta[k])
               for k in range(base.t.size - 1)]
    ok = np.array([r.status == STATUS_OK for r in results])
    median = float(np.median([r.residual_rel for r in results]))
    own = {}
    for start in ("previous", "sweep"):
        log = run_closed_loop(load_scenario(PAPER_DAMPED, {"controller.outer.solver": "global",
                                                           "controller.outer.global_start": start}),
                              duration=duration)
        assert log.error is None
        own[start] = (float(np.mean(log.status[:-1] == STATUS_OK)), float(np.median(log.residual_rel[:-1])))
    print(f"\nbaseline: OK {base_ok.mean():.3f}, median {base_median:.2e}; global on its states: OK {ok.mean():.3f}, "
          f"median {median:.2e}, {np.sum(base_ok & ~ok)} states where only the baseline is OK; own loops: "
          + ", ".join(f"{k} OK {v[0]:.3f} median {v[1]:.2e}" for k, v in own.items()))
    assert base_ok.sum() > 100                      # the baseline does meet it on many states
    assert not np.any(base_ok & ~ok)
    assert median <= base_median
    assert own["previous"][0] > base_ok.mean() and own["previous"][1] <= base_median
    assert own["sweep"][0] < base_ok.mean()         # what the continuation mends
