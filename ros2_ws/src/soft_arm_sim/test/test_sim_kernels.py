"""The compiled simulator path (soft_arm_sim/kernels.py) against the numpy reference, bit for bit,
over every branch: Kelvin-Voigt and viscous damping, a separate torque stiffness, m_c, n_c and
external loads (the forcing seam) present or absent, several sub-steps, and a bent, moving start."""
import numpy as np
import pytest
from soft_arm_model.forcing import ExternalLoads
from soft_arm_model.rod_params import Damping, RodParams
from soft_arm_sim.stepper import Simulator

CASES = {
    "paper, Kelvin-Voigt, m_c": (RodParams.paper(gravity=(0.0, 0.1), damping=Damping(kelvin_voigt=0.1)), "m"),
    "paper isotropic K_5 (k1_t != k1), viscous, m_c and n_c":
        (RodParams.paper(k5_reading="isotropic", damping=Damping(viscous_linear=0.3, viscous_angular=0.2)), "mn"),
    "paper undamped, sideways gravity, no input": (RodParams.paper(gravity=(0.3, 0.0)), ""),
    "paper N = 41, Kelvin-Voigt and viscous, n_c only":
        (RodParams.paper(n_nodes=41, damping=Damping(kelvin_voigt=0.05, viscous_linear=0.1)), "n"),
    "silicone (12 sub-steps), gravity, m_c": (RodParams.silicone(n_nodes=11), "m"),
    "paper, Kelvin-Voigt, m_c and external loads": (RodParams.paper(damping=Damping(kelvin_voigt=0.1)), "ml"),
    "silicone, external loads only": (RodParams.silicone(n_nodes=11), "l"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_compiled_stepper_equals_the_numpy_stepper_bit_for_bit(name):
    params, inputs = CASES[name]
    rng = np.random.default_rng(7)
    sims = [Simulator(params, 0.005, compiled=c) for c in (True, False)]
    assert sims[0].substeps == sims[1].substeps
    n_el = params.n_nodes - 1
    v0, w0 = 0.05 * rng.standard_normal((params.n_nodes, 2)), 0.5 * rng.standard_normal(n_el)
    for s in sims:  # a moving start: the rate-dependent terms act from the first step
        s.state.v[1:] += v0[1:]
        s.state.omega += w0
    scale = params.k2 * 2.0
    last = (None, None, None)
    for k in range(60):
        m_c = scale * rng.standard_normal(n_el) if "m" in inputs else None
        n_c = 0.02 * rng.standard_normal((n_el, 2)) if "n" in inputs else None
        loads = ExternalLoads(0.01 * rng.standard_normal((n_el + 1, 2)), 1e-3 * rng.standard_normal(n_el)) \
            if "l" in inputs else None
        if k % 3 == 2:  # inputs held from the previous step reuse the last accelerations (FSAL)
            m_c, n_c, loads = last
        states = [s.step(m_c, n_c, loads) for s in sims]
        last = (m_c, n_c, loads)
        for field in ("p", "v", "theta", "omega"):
            a, b = getattr(states[0], field), getattr(states[1], field)
            assert np.array_equal(a, b), (name, k, field, np.abs(a - b).max())
    moved = np.abs(sims[0].state.p - sims[0].rod.grid.s_nodes[:, None] * np.array([0.0, 1.0])).max()
    print(f"\n{name}: {sims[0].substeps} sub-steps, 60 steps identical; tip moved {moved:.3e} m")
    assert moved > 1e-6  # the comparison covered a moving rod


@pytest.mark.parametrize("tau, dead_time", [(0.03, 0.0), (0.0, 0.012), (0.02, 0.0075), (0.01, 0.005)],
                         ids=["lag", "dead time", "both", "dead time a whole period"])
def test_a_control_period_through_the_actuator_is_one_compiled_call_equal_to_numpy(tau, dead_time):
    """The lagged stepper's sub-steps in one call (kernels.verlet_lagged) against the numpy path
    (one sub-step at a time through FirstOrderLag and DeadTime), bit for bit: silicone's 12
    sub-steps a period, commands that change, stop (None) and come back, external loads."""
    params = RodParams.silicone(n_nodes=11)
    sims = [Simulator(params, 0.005, actuator_tau=tau, actuator_dead_time=dead_time, compiled=c) for c in (True, False)]
    assert sims[0].substeps > 4
    rng = np.random.default_rng(3)
    n_el = params.n_nodes - 1
    for k in range(40):
        m_c = None if k % 7 == 3 else params.k2 * 2.0 * rng.standard_normal(n_el)
        n_c = None if k % 5 == 1 else 0.02 * rng.standard_normal((n_el, 2))
        loads = ExternalLoads(0.01 * rng.standard_normal((n_el + 1, 2)), 1e-3 * rng.standard_normal(n_el)) \
            if k % 4 == 0 else None
        states = [s.step(m_c, n_c, loads) for s in sims]
        for field in ("p", "v", "theta", "omega"):
            a, b = getattr(states[0], field), getattr(states[1], field)
            assert np.array_equal(a, b), (k, field, np.abs(a - b).max())
    for a, b in zip(sims[0].delayed_applied, sims[1].delayed_applied, strict=True):
        assert np.array_equal(a, b)
    if tau:
        assert np.array_equal(sims[0].actuator.m_c, sims[1].actuator.m_c)
        assert np.array_equal(sims[0].actuator.n_c, sims[1].actuator.n_c)
    assert np.abs(sims[0].state.omega).max() > 1e-3   # it moved
