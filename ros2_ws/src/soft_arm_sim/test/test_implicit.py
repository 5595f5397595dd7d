"""The stiff stepper (sim.integrator: sdirk2, implicit.py): its Jacobian and banded solve, its order
in time, its energy behaviour undamped, and its distance from the explicit Verlet stepper on the
shipped arms and the population. `pytest -s` prints the figures docs/model.md quotes."""
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_model import kernels as model_kernels
from soft_arm_model.forcing import ExternalLoads
from soft_arm_model.grid import Grid
from soft_arm_model.linearise import acceleration_jacobian
from soft_arm_model.rod import Rod
from soft_arm_model.rod_params import RodParams
from soft_arm_model.stability import _by_block, substeps_for
from soft_arm_model.statics import solve_static
from soft_arm_sim import implicit
from soft_arm_sim.comparison import convergence_cases, convergence_run, rms_shape, shapes
from soft_arm_sim.config import sim_config_from_dicts
from soft_arm_sim.stepper import Simulator

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup" / "config"
NO_LOADS = (np.zeros((1, 2)), np.zeros(1), False)


def _dense(lo, dg, up):
    nb = dg.shape[0]
    out = np.zeros((3 * nb, 3 * nb))
    for r in range(nb):
        out[3 * r:3 * r + 3, 3 * r:3 * r + 3] = dg[r]
        if r > 0:
            out[3 * r:3 * r + 3, 3 * r - 3:3 * r] = lo[r]
        if r < nb - 1:
            out[3 * r:3 * r + 3, 3 * r + 3:3 * r + 6] = up[r]
    return out


def test_the_jacobian_is_the_linearisations_and_the_block_solve_is_exact():
    params = RodParams.paper()
    rod = Rod(params)
    st = solve_static(params)
    rng = np.random.default_rng(0)
    st.v[1:] = 0.01 * rng.standard_normal(st.v[1:].shape)
    st.omega[:] = 0.1 * rng.standard_normal(st.omega.shape)
    nb, g = params.n_nodes - 1, 1e-3
    m_c, n_c = np.full(nb, 0.01), np.full((nb, 2), 0.1)
    perm = _by_block(params.n_nodes)
    k_q = acceleration_jacobian(rod, st, m_c, n_c, of="position").toarray()
    k_v = acceleration_jacobian(rod, st, m_c, n_c, of="velocity").toarray()
    expected = (np.eye(3 * nb) - g * (k_v + g * k_q))[perm][:, perm]
    lo, dg, up, dinv, lf = (np.zeros((nb, 3, 3)) for _ in range(5))
    implicit.jacobian(st.p, st.v, st.theta, st.omega, g, m_c, n_c, *NO_LOADS, *model_kernels.constants(rod),
                      params.length, lo, dg, up)
    got = _dense(lo, dg, up)
    err = np.abs(got - expected).max() / np.abs(expected).max()
    implicit.factor(lo, dg, up, dinv, lf)
    b = rng.standard_normal((nb, 3))
    x = b.copy()
    implicit.solve(up, dinv, lf, x)
    residual = np.abs(got @ x.ravel() - b.ravel()).max()
    print(f"\nJ = I - g (da/dv + g da/dq): max difference {err:.1e} of max |J|; block solve residual {residual:.1e}")
    assert err < 1e-8 and residual < 1e-12


CASES = convergence_cases()


@pytest.mark.parametrize("case", list(CASES))
def test_second_order_in_time(case):
    """Self-convergence over 1 s of the drive (comparison.drive) at a 20 ms control period, against
    128 sub-steps: the error falls 4x per halving of the sub-step once it resolves the motion."""
    ref = convergence_run(case, 128)
    length = CASES[case][0].length
    errors = [rms_shape(convergence_run(case, n), ref, length) for n in (2, 4, 8, 16)]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    print(f"\n{case}: RMS shape error / L at h = 10, 5, 2.5, 1.25 ms: {[f'{e:.2e}' for e in errors]}, "
          f"orders {orders.round(2)}")
    assert 1.85 < orders[-1] < 2.2 and orders[-2] > 1.6


@pytest.mark.parametrize("case", ["paper", "silicone"])
def test_undamped_energy_is_never_gained_and_its_loss_falls_with_the_step(case):
    """L-stable: the undamped rod's energy never rises; what it loses (the modes the step does not
    resolve, and the resolved ones at O(h^3)) falls as the step does. The setting of
    test_sim_verification's energy test."""
    if case == "paper":
        p = RodParams.paper(gravity=(0.0, -0.5))
    else:
        p = RodParams.silicone(51, youngs_modulus=1e5, gravity=(0.0, 9.81))
    st = solve_static(p, loads=ExternalLoads.tip(Grid(p.length, p.n_nodes), force=(0.05 * p.rho_sigma, 0.0)),
                      load_steps=2)
    losses = []
    for n in (1, 2, 4):
        sim = Simulator(p, 0.005, substeps=n, state=st, integrator="sdirk2")
        e0 = sim.energy()
        scale = e0["elastic"] + abs(e0["kinetic"])
        e = [e0["total"]]
        for _ in range(2000):
            sim.step()
            e.append(sim.energy()["total"])
        rise = float(np.diff(e).max()) / scale
        losses.append((e[0] - e[-1]) / scale)
        assert rise < 1e-12, rise
    print(f"\n{case}: energy lost over 10 s at h = 5, 2.5, 1.25 ms: {[f'{x:.2e}' for x in losses]} of the initial "
          "elastic energy; it never rises")
    assert 0 < losses[2] < losses[1] < losses[0] < 1e-3
    assert losses[0] / losses[2] > (8.0 if case == "paper" else 4.0)


@pytest.mark.parametrize("name", ["paper_damped", "silicone_hanging", "thick_arm"])
def test_within_a_thousandth_of_the_length_of_the_explicit_stepper_over_10s(name):
    """The scenario's arm, actuator and control period under the drive for 10 s: sdirk2 at its
    auto sub-steps against Verlet. On the paper rod Verlet's own auto step (1 sub-step) is 0.24 % of
    L from its converged answer (velocity Verlet is first order in a velocity-dependent force: the
    damping), so it is compared with Verlet at 32 sub-steps; the others at Verlet's auto count."""
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario(CONFIG / f"{name}.yaml")
    implicit_sim = Simulator.from_config(replace(sc.sim, integrator="sdirk2"), sc.initial)
    explicit_sim = Simulator.from_config(replace(sc.sim, substeps=32 if name == "paper_damped" else "auto"),
                                         sc.initial)
    steps = round(10.0 / sc.sim.control_period)
    diff = rms_shape(shapes(implicit_sim, steps, frequency=0.5), shapes(explicit_sim, steps, frequency=0.5),
                     sc.sim.rod.length)
    per_stage = implicit_sim.newton_iterations / (2 * steps * implicit_sim.substeps)
    print(f"\n{name}: sdirk2 x{implicit_sim.substeps} against Verlet x{explicit_sim.substeps}: RMS shape difference "
          f"{100 * diff:.4f} % of L over 10 s ({per_stage:.2f} Newton iterations a stage,"
          f" {implicit_sim.jacobians} Jacobians, {implicit_sim.splits} split sub-steps)")
    assert implicit_sim.substeps <= 4 < explicit_sim.substeps or name == "paper_damped"
    assert diff < 1e-3


def test_the_population_takes_at_most_4_sub_steps():
    from soft_arm_study.population import population

    counts = {}
    for arm in population(16, 40):
        cfg = sim_config_from_dicts(arm.scenario()["rod"], {**arm.scenario()["sim"], "integrator": "sdirk2"})
        counts[arm.index] = (substeps_for(cfg.rod, cfg.control_period, "auto", cfg.cfl, "sdirk2"),
                             substeps_for(cfg.rod, cfg.control_period, "auto", cfg.cfl))
    print(f"\nseed 16, 40 arms: sdirk2 sub-steps {sorted({c for c, _ in counts.values()})}, Verlet's "
          f"median {int(np.median([v for _, v in counts.values()]))}, max {max(v for _, v in counts.values())}")
    assert max(c for c, _ in counts.values()) <= 4


def test_a_large_sudden_load_on_a_long_step_is_split_not_lost():
    """A quarter-circle moment switched on at once, one 20 ms step: Newton does not converge from
    the rest state, so the step is taken as shorter ones; the result is the finer run's."""
    params = CASES["silicone, KV and viscous damping"][0]
    runs = {}
    for n in (1, 16):
        sim = Simulator(params, 0.02, substeps=n, state=solve_static(params), integrator="sdirk2")
        runs[n] = (shapes(sim, 50), sim.splits)
    print(f"\nsplit sub-steps at 1 sub-step of 20 ms: {runs[1][1]}; RMS difference from 16 sub-steps "
          f"{100 * rms_shape(runs[1][0], runs[16][0], params.length):.3f} % of L")
    assert runs[1][1] > 0 and runs[16][1] == 0
    assert rms_shape(runs[1][0], runs[16][0], params.length) < 0.02


def test_an_unknown_integrator_is_named():
    with pytest.raises(ParameterError, match="integrator.*rk4"):
        sim_config_from_dicts({"model": "paper"}, {"integrator": "rk4"})
    with pytest.raises(ParameterError, match="integrator"):
        Simulator(RodParams.paper(), 0.005, integrator="euler")


@pytest.mark.parametrize("case", ["isotropic K_5 (k1_t != k1)", "external tip loads"])
def test_the_other_branches_of_the_model_converge_to_verlet(case):
    """The torque stiffness apart from K_1 and external loads enter sdirk2's accelerations (and its
    Jacobian) as Verlet's: over 2 s of the drive with them (undamped, where Verlet is second
    order too), sdirk2 at 16 sub-steps is within 1e-6 of L of Verlet at 64, and 4x closer than at
    4 sub-steps."""
    if case.startswith("isotropic"):
        params, loads = RodParams.paper(k5_reading="isotropic"), None
    else:
        params = RodParams.paper()
        loads = ExternalLoads.tip(Grid(params.length, params.n_nodes), force=(0.2 * params.rho_sigma, 0.0),
                                  moment=0.05 * params.k2)
    from soft_arm_sim.comparison import drive

    def run(n, integrator):
        sim = Simulator(params, 0.005, substeps=n, state=solve_static(params), integrator=integrator)
        return np.array([sim.step(*drive(k, 0.005, params), loads).p.copy() for k in range(400)])

    ref = run(64, "verlet")
    coarse, fine = (rms_shape(run(n, "sdirk2"), ref, params.length) for n in (4, 16))
    print(f"\n{case}: sdirk2 at 4 and 16 sub-steps against Verlet at 64: {coarse:.2e}, {fine:.2e} of L")
    assert fine < 1e-6 and fine < coarse / 4
