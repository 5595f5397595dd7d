"""Solver "axial" (outer_axial.py): the design equation with n_c as the second unknown per element,
solved in closed form; its inner loop balances the couple of n_c; the closed loop on paper_damped."""
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_common.errors import ParameterError
from soft_arm_control.controller import Controller, ControllerSettings
from soft_arm_control.inner_loop import InnerLoop
from soft_arm_control.outer_axial import rotation_and_axial_force, tip_forces
from soft_arm_control.sweep_kernel import element_force
from soft_arm_model.rod import Rod, RodKinematics
from soft_arm_model.rod_params import RodParams

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup" / "config"


def _problem(n=11, seed=3):
    rng = np.random.default_rng(seed)
    th = 0.3 * rng.standard_normal(n - 1)
    a = np.stack([-np.sin(th), np.cos(th)], axis=1) * (1 + 0.05 * rng.standard_normal((n - 1, 1)))
    a += 0.02 * rng.standard_normal((n - 1, 2))          # sheared and stretched
    b, pt = rng.standard_normal((n, 2)), rng.standard_normal((n, 2))
    mass, k_v = 0.1 + rng.random(n), 0.5 + rng.random((n, 2))
    return a, b, pt, mass, k_v, th


def test_the_closed_form_meets_the_equation_at_every_node_to_rounding():
    a, b, pt, mass, k_v, th = _problem()
    ks, ka = 1.0, 1.5
    forces = tip_forces(b, pt, mass, k_v)
    assert np.all(forces[-1] == 0.0)
    theta, n_c, degenerate = rotation_and_axial_force(a, forces[:-1], ks, ka, th)
    assert not degenerate.any()
    # Rebuilt from the sweep's elastic element force minus n_c along b_3 (an independent formula):
    rebuilt = np.zeros_like(forces)
    for e in range(theta.size):
        f0, f1, _, _ = element_force(theta[e], a[e, 0], a[e, 1], ks, ka)
        rebuilt[e] = (f0 + n_c[e] * np.sin(theta[e]), f1 - n_c[e] * np.cos(theta[e]))
    r = (rebuilt[1:] - rebuilt[:-1]) / mass[1:, None] - b[1:] + k_v[1:] * pt[1:]
    scale = np.abs(b[1:]).max() + np.abs(k_v[1:] * pt[1:]).max()
    print(f"\nmax |r| / scale = {np.abs(r).max() / scale:.1e}")
    assert np.abs(r).max() <= 1e-12 * scale
    # The branch: b_3 along the element (b_3 . a > 0), within pi of the reference rotation.
    b3 = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
    assert np.all(np.einsum("ec,ec->e", b3, a) > 0)
    assert np.all(np.abs(theta - th) < np.pi)
    theta_2pi, n_c_2pi, _ = rotation_and_axial_force(a, forces[:-1], ks, ka, th + 2 * np.pi)
    assert np.allclose(theta_2pi, theta + 2 * np.pi, rtol=0, atol=1e-12) and np.allclose(n_c_2pi, n_c, atol=1e-12)


def test_the_inner_loop_balances_the_couple_of_n_c():
    """With n_c applied, eq. (m_c) gives the desired theta_tt exactly only when it counts n_c."""
    params = RodParams.paper(n_nodes=11)
    rng = np.random.default_rng(5)
    a, *_ = _problem(11, 5)
    p = np.vstack([np.zeros(2), np.cumsum(a * params.length / 10, axis=0)])
    theta = np.arctan2(-a[:, 0], a[:, 1]) + 0.01 * rng.standard_normal(10)
    state = RodKinematics(p, np.zeros_like(p), theta, np.zeros(10))
    il = InnerLoop(params, dt=0.0)   # no midpoint shift: the instant itself
    th_star = theta + 0.05 * rng.standard_normal(10)
    n_c = 0.3 * rng.standard_normal(10)
    want = il.desired_acceleration(theta, state.omega, th_star, np.zeros(10), np.zeros(10))
    local = np.zeros((10, 2))
    local[:, 1] = n_c
    rod = Rod(params)
    for counted, ok in ((n_c, True), (None, False)):
        m_c = il.m_c(p, theta, state.omega, th_star, np.zeros(10), np.zeros(10), v=state.v, n_c=counted)
        _, theta_tt = rod.accelerations(state, m_c=m_c, n_c=local)
        err = np.abs(theta_tt - want).max() / np.abs(want).max()
        print(f"n_c counted: {counted is not None}: max |theta_tt - desired| / max |desired| = {err:.1e}")
        assert (err < 1e-10) == ok


def test_paper_damped_with_the_axial_force_meets_the_equation_every_step_and_converges():
    sc = load_scenario(CONFIG / "paper_damped.yaml", {"controller.outer.solver": "axial"})
    log = run_closed_loop(sc)
    s = log.summary()
    e = log.p_err
    print(f"\n||p~||: {e[0]:.3e} -> {e[-1]:.3e} at 10 s; median relative residual {s['residual_median']:.1e}; "
          f"not OK {s['outer_not_ok']}; median solve {1e3 * s['solve_time_median']:.3f} ms")
    assert log.error is None and s["outer_not_ok"] == 0 and s["residual_p99"] < 1e-12
    assert e[-1] < 1e-6 and e[-1] < 1e-5 * e[0]   # global / baseline: 2.6e-5 / 4.8e-6 (docs/controller.md)
    assert np.all(np.isfinite(log.m_c))


def test_the_axial_solver_needs_chambers_that_realise_n_c():
    """Chambers in n_c_mode cancel are refused by name; in design mode paper_chambers converges."""
    from soft_arm_control.allocation import ChamberGeometry

    params = RodParams.paper(n_nodes=11)
    geometry = ChamberGeometry(params.length, 2, (0.01, -0.01), (1e-4, 1e-4))
    with pytest.raises(ParameterError, match="solver = 'axial'.*n_c_mode: design"):
        Controller(params, 0.005, ControllerSettings(solver="axial"), geometry)
    sc = load_scenario(CONFIG / "paper_chambers.yaml", {"controller.outer.solver": "axial",
                                                        "allocation.n_c_mode": "design"})
    log = run_closed_loop(sc)
    s = log.summary()
    print(f"\npaper_chambers, n_c_mode design: ||p~||(10 s) = {log.p_err[-1]:.3e}, not OK {s['outer_not_ok']}")
    assert log.error is None and s["outer_not_ok"] == 0 and log.p_err[-1] < 1e-6   # global: 1.7e-5


def test_a_force_equal_to_k_s_p_s_prefers_no_rotation_and_is_named():
    """d = K_s a - F = 0: every rotation meets the shear equation; the measured theta is kept and
    flagged (the solve then reports NOT_CONVERGED naming the elements)."""
    a, *_, th = _problem()
    forces = 1.0 * a.copy()
    forces[3] += 0.1                                   # one element is not degenerate
    theta, n_c, degenerate = rotation_and_axial_force(a, forces, 1.0, 1.5, th)
    assert degenerate.tolist() == [e != 3 for e in range(a.shape[0])]
    assert np.array_equal(theta[degenerate], th[degenerate]) and np.all(np.isfinite(n_c))
