"""Verification of the simulator core against analytic and independent references.

Each test prints its figure (norm and unit) so `pytest -s` shows the numbers quoted in the README.
"""
import math

import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_model.forcing import ExternalLoads
from soft_arm_model.grid import Grid
from soft_arm_model.references import arc_tip, euler_bernoulli_f1, hanging_length, static_cantilever_bvp
from soft_arm_model.rod import RodKinematics
from soft_arm_model.rod_params import Damping, RodParams
from soft_arm_model.statics import solve_static
from soft_arm_sim.stepper import Simulator


def test_pure_tip_moment_gives_circular_arc_with_second_order_convergence():
    base = RodParams.silicone(11, gravity=(0.0, 0.0))
    u = 4.0  # [1/m] curvature: the tip turns through 2 rad
    errors = []
    ns = [11, 21, 41, 81]
    for n in ns:
        p = base.with_nodes(n)
        st = solve_static(p, loads=ExternalLoads.tip(Grid(p.length, n), moment=p.k2 * u), load_steps=1)
        errors.append(np.linalg.norm(st.p[-1] - arc_tip(p.length, u)))
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\narc tip error |p_tip - p_arc|_2 [m] at N={ns}: {[f'{e:.3e}' for e in errors]}, orders {orders.round(3)}")
    assert errors[-1] < 2e-5
    assert np.all(np.abs(orders - 2.0) < 0.05)


def test_arc_from_uniform_m_c_matches_the_tip_moment():
    """m_c is an internal moment: uniform m_c with the free tip gives the same arc, u = m_c / K_2."""
    p = RodParams.paper(n_nodes=41)
    u = 2.0
    st = solve_static(p, m_c=np.full(p.n_nodes - 1, p.k2 * u), load_steps=1)
    err = np.linalg.norm(st.p[-1] - arc_tip(p.length, u))
    print(f"\nuniform m_c arc tip error: {err:.3e} m (N=41)")
    assert err < 1e-4
    assert st.p[-1, 0] < 0  # m_c > 0 bends towards -y (theta > 0 turns b_3 = (-sin, cos))


def test_hanging_rod_static_stretch_is_analytic():
    p = RodParams.silicone(51, gravity=(0.0, 9.81), youngs_modulus=1e5)
    st = solve_static(p)
    err = abs(st.p[-1, 1] - hanging_length(p))
    stretch = hanging_length(p) - p.length
    print(f"\nhanging stretch {stretch * 1e3:.4f} mm, |error| {err:.2e} m")
    assert err < 1e-9 * p.length
    assert np.max(np.abs(st.p[:, 0])) < 1e-12


@pytest.mark.parametrize("integrator", ["verlet", "sdirk2"])
def test_damped_dynamics_settle_on_the_static_solution(integrator):
    p = RodParams.paper(n_nodes=21, gravity=(-0.3, 0.0), damping=Damping(viscous_linear=2.0, viscous_angular=2.0))
    sim = Simulator(p, 0.005, integrator=integrator)
    for _ in range(6000):
        sim.step()
    ref = solve_static(p)
    err = np.linalg.norm(sim.state.p - ref.p, axis=1).max()
    print(f"\n{integrator}: damped dynamics vs static after 30 s: max node error {err:.2e} m")
    assert err < 1e-6


@pytest.mark.parametrize("integrator", ["verlet", "sdirk2"])
def test_first_natural_frequency_matches_euler_bernoulli(integrator):
    p = RodParams.silicone(51, gravity=(0.0, 0.0))
    grid = Grid(p.length, p.n_nodes)
    st0 = solve_static(p, loads=ExternalLoads.tip(grid, force=(1e-4, 0.0)), load_steps=1)  # tip 0.5 mm
    sim = Simulator(p, 0.005, state=st0, integrator=integrator)
    f_eb = euler_bernoulli_f1(p)
    n = int(3.5 / f_eb / 0.005)
    y = np.array([sim.step().p[-1, 0] for _ in range(n)])
    t = 0.005 * np.arange(1, n + 1)
    i = np.where(np.sign(y[:-1]) * np.sign(y[1:]) < 0)[0]
    crossings = t[i] - y[i] * (t[i + 1] - t[i]) / (y[i + 1] - y[i])
    f = 1.0 / (2.0 * np.mean(np.diff(crossings)))
    rel = f / f_eb - 1.0
    print(f"\n{integrator} ({sim.substeps} sub-steps): f1 = {f:.5f} Hz, Euler-Bernoulli {f_eb:.5f} Hz, relative "
          f"error {100 * rel:+.3f} % (L/r = 50)")
    assert abs(rel) < 0.02


@pytest.mark.parametrize("case", ["paper", "silicone"])
def test_undamped_energy_drift_over_10s(case):
    if case == "paper":
        p = RodParams.paper(gravity=(0.0, -0.5))
    else:
        p = RodParams.silicone(51, youngs_modulus=1e5, gravity=(0.0, 9.81))
    grid = Grid(p.length, p.n_nodes)
    st = solve_static(p.with_nodes(p.n_nodes), loads=ExternalLoads.tip(grid, force=(0.05 * p.rho_sigma, 0.0)),
                      load_steps=2)
    sim = Simulator(p, 0.005, state=st)
    e0 = sim.energy()
    scale = e0["elastic"] + abs(e0["kinetic"]) + 1e-300
    drift = 0.0
    for _ in range(2000):
        sim.step()
        drift = max(drift, abs(sim.energy()["total"] - e0["total"]))
    print(f"\n{case}: max |E(t) - E(0)| over 10 s = {drift:.3e} J, {drift / scale:.2e} of the initial elastic energy")
    assert drift / scale < 1e-3


def test_large_deflection_cantilever_matches_bvp_reference():
    p = RodParams.physical(51, length=0.3, density=1070.0, youngs_modulus=1e6, radius=0.01, gravity=(-9.81, 0.0))
    _, p_ref, _ = static_cantilever_bvp(p)
    assert abs(p_ref[-1, 0]) > 0.5 * p.length  # really a large deflection
    for n in (51, 101):
        st = solve_static(p.with_nodes(n))
        err = np.linalg.norm(st.p[-1] - p_ref[-1]) / p.length
        print(f"\nN={n}: tip {st.p[-1]} vs BVP {p_ref[-1]}, |error|/L = {100 * err:.4f} %")
        assert err < 0.005


def test_stability_limit_is_real_and_unstable_settings_are_refused():
    p = RodParams.silicone(51)
    sim = Simulator(p, 0.005)
    dt_max = sim.dt_limit
    assert sim.dt <= 0.8 * dt_max
    with pytest.raises(ParameterError, match="stability limit"):
        Simulator(p, 0.005, substeps=math.floor(0.005 / dt_max))
    # Just below the limit the undamped rod stays bounded; 5 % above it, it blows up.
    for factor, stable in ((0.95, True), (1.05, False)):
        st = RodKinematics.straight(Grid(p.length, p.n_nodes))
        st.p[-1, 0] += 1e-6
        s = Simulator(p, factor * dt_max, substeps=1, state=st) if stable else None
        if not stable:
            s = Simulator(p, 0.95 * dt_max, substeps=1, state=st)
            s.control_dt = s.dt = factor * dt_max  # bypass the guard to show what it protects against
        grew = False
        for _ in range(3000):
            try:
                s.step()
            except RuntimeError:
                grew = True
                break
            if np.abs(s.state.p[:, 0]).max() > 1.0:
                grew = True
                break
        assert grew is (not stable), f"factor {factor}"


@pytest.mark.parametrize("kwargs,field", [
    ({"n_nodes": 2}, "n_nodes"), ({"length": -1.0}, "length"), ({"k2": 0.0}, "k2"),
    ({"k1": (1.0, float("nan"))}, "k1[1]"), ({"rho_j": "x"}, "rho_j"),
])
def test_invalid_parameters_name_field_and_value(kwargs, field):
    base = {"length": 0.5, "n_nodes": 11, "rho_sigma": 1.0, "rho_j": 1.0, "k1": (1.0, 1.5), "k2": 1.0}
    base.update(kwargs)
    with pytest.raises(ParameterError) as err:
        RodParams(**base)
    assert str(err.value).startswith(field)


def test_paper_k5_readings():
    prop = RodParams.paper()
    iso = RodParams.paper(k5_reading="isotropic")
    assert prop.k1_torque is None and prop.rho_j == 1.0 and prop.k1 == (1.0, 1.5)
    assert iso.k1_torque == (1.5, 1.5)
