"""The targets made of the arm's own chambers are reachable by construction: a pressure_program
is exactly what the simulator does under the program, and a pressure_pattern is the state the
arm settles to under the pattern's pressures."""
import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_control.allocation import geometry_from_section
from soft_arm_control.targets import (
    PROGRAM_RAMP,
    ResponseTarget,
    Target,
    chamber_fields,
    pressure_pattern,
    pressure_program,
)
from soft_arm_sim.stepper import Simulator

ARM = {"model": "physical", "n_nodes": 13, "length": 0.2, "density": 1100.0, "youngs_modulus": 3.0e5,
       "poisson_ratio": 0.5, "radius": 0.01, "gravity": [0.0, 9.81], "viscous_linear": 2.0, "viscous_angular": 2.0}
CHAMBERS = {"n_segments": 4, "offsets": [0.005, -0.005], "areas": [3.0e-5, 3.0e-5], "p_min": -40000.0,
            "p_max": 80000.0, "n_c_mode": "account"}


def _scenario(target, duration=2.0):
    from soft_arm_bringup.scenario import load_scenario

    return load_scenario({"name": "t", "rod": ARM, "sim": {"control_period": 0.01, "duration": duration,
                                                           "actuator_tau": 0.03},
                          "initial": {"type": "static"}, "target": target, "allocation": CHAMBERS})


def test_a_pressure_program_is_the_simulators_own_response_to_the_program_bitwise():
    tg = {"type": "pressure_program", "fraction": 0.6, "seed": 5, "frequency": 1.0, "duration": 2.0}
    sc = _scenario(tg)
    target = Target.from_scenario(sc)
    geometry = geometry_from_section(CHAMBERS, ARM["length"])
    pressures = pressure_program(geometry, 0.6, 5, 1.0, 2.0, 0.01)
    m_c, n_c = chamber_fields(sc.rod, geometry, pressures)
    sim = Simulator.from_scenario(sc)
    for k in range(len(pressures) - 1):
        sample = target(k * 0.01)
        assert np.array_equal(sample.p, sim.state.p) and np.array_equal(sample.p_t, sim.state.v), k
        sim.step(m_c[k], n_c[k])
    assert np.array_equal(target(2.0).p, sim.state.p)
    assert np.abs(target(1.0).p - target(0.0).p).max() > 1e-3   # it moves (m)
    assert np.array_equal(target(5.0).p, sim.state.p) and not target(5.0).p_t.any()   # after it: at rest


def test_a_pressure_program_is_smooth_band_limited_within_its_bounds_and_starts_vented():
    geometry = geometry_from_section(CHAMBERS, ARM["length"])
    dt, f = 0.005, 0.5
    p = pressure_program(geometry, 0.6, 11, f, 40.0, dt)
    assert p.shape == (8001, 4, 2) and not p[0].any()
    assert p.min() >= 0.6 * CHAMBERS["p_min"] - 1e-6 and p.max() <= 0.6 * CHAMBERS["p_max"] + 1e-6
    assert p.max() > 0.5 * CHAMBERS["p_max"] and p.min() < 0.5 * CHAMBERS["p_min"]   # it spans the range
    # After the fade-in, every chamber's spectrum lies at or below f: the energy above 1.2 f
    # (window leakage allowed for) is below 1e-3 of the total.
    x = p[round(PROGRAM_RAMP / dt):].reshape(-1, 8)
    x = (x - x.mean(axis=0)) * np.hanning(len(x))[:, None]
    spec = np.abs(np.fft.rfft(x, axis=0)) ** 2
    freq = np.fft.rfftfreq(len(x), dt)
    assert spec[freq > 1.2 * f].sum() < 1e-3 * spec.sum()
    with pytest.raises(ParameterError, match=r"target.frequency = 0.0"):
        pressure_program(geometry, 0.6, 11, 0.0, 40.0, dt)


def test_a_response_target_interpolates_between_samples_and_its_acceleration_is_second_order():
    t = 0.01 * np.arange(101)
    a = np.array([0.3, -0.2])
    p = 0.5 * a * (t**2)[:, None, None] * np.ones((1, 3, 1))
    v = a * t[:, None, None] * np.ones((1, 3, 1))
    target = ResponseTarget(0.01, p, v)
    assert np.allclose(target(0.37).p_tt, a, atol=1e-12) and np.allclose(target(0.0).p_tt, a, atol=1e-12)
    mid = target(0.375)
    assert np.allclose(mid.p, 0.5 * (p[37] + p[38])) and np.allclose(mid.p_t, a * 0.375)


def test_the_arm_settles_to_its_pressure_pattern_target():
    """The static target is the equilibrium: the simulator held at the pattern's pressures comes
    to rest on it (damped, 6 s), to within 1e-5 of the arm's length, and the pattern stays within
    60 % of the bounds."""
    sc = _scenario({"type": "pressure_pattern", "fraction": 0.6, "seed": 2})
    target = Target.from_scenario(sc)(0.0)
    geometry = geometry_from_section(CHAMBERS, ARM["length"])
    pattern = pressure_pattern(geometry, 0.6, 2)
    assert pattern.min() >= 0.6 * CHAMBERS["p_min"] and pattern.max() <= 0.6 * CHAMBERS["p_max"]
    m_c, n_c = chamber_fields(sc.rod, geometry, pattern)
    sim = Simulator.from_scenario(sc)
    start = np.abs(sim.state.p - target.p).max()
    for _ in range(1500):
        sim.step(m_c, n_c)
    err = np.abs(sim.state.p - target.p).max()
    assert start > 1e-3 and err < 1e-8, (start, err)

