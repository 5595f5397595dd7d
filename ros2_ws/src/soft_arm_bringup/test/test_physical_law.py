"""The controller for physical arms (physical.py) on silicone through the simulator's actuator
lag and the chamber allocation, and the paper's law failing on the same arm with a clear exit."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_control.physical import tangent_rotation, target_rotation
from soft_arm_control.targets import TargetSample

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup/config"


@pytest.mark.parametrize("period", [0.005, 0.02], ids=["200 Hz", "50 Hz"])
def test_silicone_arm_converges_through_the_lag_and_the_chambers(period):
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"sim.duration": 10.0, "sim.control_period": period})
    assert sc.sim.actuator_tau == 0.03 and sc.sections["controller"]["law"] == "physical"
    log = run_closed_loop(sc)
    assert log.error is None
    ratio = log.p_err[-1] / log.p_err[0]
    print(f"\nsilicone_hanging at {1 / period:.0f} Hz: ||p~||(10 s) / ||p~||(0) = {100 * ratio:.3f} %, "
          f"pressures {log.pressures.min() / 1e3:.1f} to {log.pressures.max() / 1e3:.1f} kPa")
    assert ratio <= 0.01
    assert log.pressures.min() >= 0.0 and log.pressures.max() <= 100e3
    assert log.p_err[0] > 5e-3  # a real bend to reach: the target is 6.7e-3 m^1.5 away


def test_model_mismatch_is_corrected_by_the_integral():
    """The controller's rod: E 20 % low, density 10 % high. The feedforward alone misses."""
    mismatch = {"sim.duration": 10.0, "controller.model": {"youngs_modulus": 0.8e6, "density": 1.1 * 1070.0}}
    with_i = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", mismatch))
    without = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml",
                                            {**mismatch, "controller.physical.k_i": 0.0}))
    r_i, r_0 = (log.p_err[-1] / log.p_err[0] for log in (with_i, without))
    print(f"\nmismatch: {100 * r_i:.3f} % with the integral, {100 * r_0:.2f} % feedforward alone")
    assert r_i <= 0.02 and r_0 > 2 * r_i


def test_the_papers_law_blows_up_on_silicone_with_a_clear_exit(tmp_path):
    """As published: ideal m_c (no chambers, no lag) on the silicone arm with viscous damping only
    (with the Kelvin-Voigt term or through the lagging chambers it does not blow up, but its m_c,
    scaled by rho_J, hardly moves the arm: docs/physical_control.md)."""
    out = subprocess.run([sys.executable, "-m", "soft_arm_bringup.inprocess", str(CONFIG / "silicone_hanging.yaml"),
                          "--set", "controller.law=paper", "--set", "sim.duration=2.0", "--set", "rod.kelvin_voigt=0.0",
                          "--set", "allocation.enabled=false", "--set", "sim.actuator_tau=0.0", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    print("\n" + out.stderr.strip())
    assert out.returncode == 3, out.stdout[-2000:] + out.stderr[-2000:]
    assert "STOPPED at t = " in out.stderr and "numerical blow-up" in out.stderr


def test_target_rotation_derivatives_match_finite_differences():
    s = np.linspace(0, 0.5, 21)

    def sample(t):
        u = 2.0 + np.sin(3.0 * t)
        ph = u * s
        return np.stack([(np.cos(ph) - 1) / u, np.sin(ph) / u], axis=1)
    h = 1e-5
    p = sample(0.3)
    p_t = (sample(0.3 + h) - sample(0.3 - h)) / (2 * h)
    p_tt = (sample(0.3 + h) - 2 * p + sample(0.3 - h)) / h**2
    th, th_t, th_tt = target_rotation(TargetSample(p, p_t, p_tt), s[1] - s[0])
    th_p = tangent_rotation(sample(0.3 + h), np.zeros_like(p), None, s[1] - s[0])[0]
    th_m = tangent_rotation(sample(0.3 - h), np.zeros_like(p), None, s[1] - s[0])[0]
    assert np.allclose(th_t, (th_p - th_m) / (2 * h), rtol=1e-5, atol=1e-7)
    assert np.allclose(th_tt, (th_p - 2 * th + th_m) / h**2, rtol=1e-3, atol=1e-3)
