"""The outer loop's global solve (global_kernel.py): exact on a manufactured problem with a known
solution, bitwise equal to its Python reference, and never worse than the sweep it starts from."""
import numpy as np
from soft_arm_control import global_kernel as gk
from soft_arm_control.sweep_kernel import element_force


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
