"""Simulator.fork: a prediction's copy of the simulator steps as a deep copy would, bit for bit,
and leaves the original untouched."""
import copy

import numpy as np
import pytest
from soft_arm_model.rod_params import RodParams
from soft_arm_model.statics import solve_static
from soft_arm_sim.stepper import Simulator


@pytest.mark.parametrize("integrator, tau, dead_time", [("verlet", 0.0, 0.0), ("verlet", 0.03, 0.0075),
                                                        ("sdirk2", 0.02, 0.012)])
def test_a_fork_steps_as_a_deep_copy_and_leaves_the_original(integrator, tau, dead_time):
    params = RodParams.silicone(21, gravity=(0.0, 9.81))
    sim = Simulator(params, 0.005, state=solve_static(params), integrator=integrator, actuator_tau=tau,
                    actuator_dead_time=dead_time)
    rng = np.random.default_rng(1)
    commands = [(1e-3 * rng.standard_normal(20), 1e-2 * rng.standard_normal((20, 2))) for _ in range(20)]
    for m_c, n_c in commands[:10]:
        sim.step(m_c, n_c)
    before = sim.state.copy()
    fork, deep = sim.fork(), copy.deepcopy(sim)
    assert fork.rod is sim.rod and fork.state is not sim.state
    for m_c, n_c in commands[10:]:
        a, b = fork.step(m_c, n_c), deep.step(m_c, n_c)
        for field in ("p", "v", "theta", "omega"):
            assert np.array_equal(getattr(a, field), getattr(b, field)), field
    for field in ("p", "v", "theta", "omega"):
        assert np.array_equal(getattr(sim.state, field), getattr(before, field)), field
    assert sim.step_count == 10 and fork.step_count == 20
