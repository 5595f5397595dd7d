"""The pre-flight margin (preflight.py): the closed loop's spectral radius on the controller's model,
against the growth or decay rate the simulated loop shows, and the launcher's warn / refuse."""
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.preflight import NoFixedPoint, check_margin, loop_margin
from soft_arm_bringup.scenario import ScenarioError, load_scenario
from soft_arm_common.errors import ParameterError

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup/config"
LOW_DAMPING = {"rod.viscous_linear": 0.3, "rod.viscous_angular": 0.3}   # Step 17's unstable row


def simulated_rate(overrides: dict, t0: float, t1: float) -> float:
    """The slope [1/s] of ln ||p~||_L2 over [t0, t1] s of the in-process loop (least squares)."""
    log = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", {"sim.duration": t1, **overrides}))
    assert log.error is None
    m = log.t >= t0
    return float(np.polyfit(log.t[m], np.log(log.p_err[m]), 1)[0])


@pytest.mark.parametrize(("overrides", "window"), [({}, (10.0, 20.0)), (LOW_DAMPING, (10.0, 30.0)),
                                                   ({**LOW_DAMPING, "sim.actuator_dead_time": 0.02}, (10.0, 30.0))],
                         ids=["shipped (decays)", "viscous 0.3 1/s (grows)", "and a 20 ms valve dead time"])
def test_the_margin_predicts_the_simulated_rate(overrides, window):
    """On the exact model the arm is the model, so the slowest mode's rate ln(rho) / dt must be
    the rate at which the simulated error decays or grows once the faster modes have died."""
    m = loop_margin(load_scenario(CONFIG / "silicone_hanging.yaml", overrides))
    measured = simulated_rate(overrides, *window)
    print(f"\n{overrides or 'shipped'}: {m.text()}; simulated ln||p~|| slope over {window} s: {measured:.4f} 1/s")
    assert m.residual < 1e-9
    assert (m.rho < 1) == (measured < 0)
    assert abs(m.growth_rate - measured) <= 0.15 * abs(measured)
    assert 0.5 < m.frequency < 1.5   # the first bending mode, about 0.9 Hz on this arm


def test_the_launcher_refuses_or_warns_on_a_thin_margin():
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {**LOW_DAMPING, "preflight.margin": "refuse"})
    with pytest.raises(ParameterError, match=r"unstable: its slowest mode .* grows at 0\.0\d+ 1/s, below "
                                             r"preflight\.min_decay = 0\.05 1/s"):
        check_margin(sc, say=lambda _: None)
    said, warned = [], []
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.min_decay": 0.3})
    m = check_margin(sc, say=said.append, warn=warned.append)
    assert 0.2 < m.decay < 0.3 and len(warned) == 1 and "thinly stable" in warned[0]
    assert "spectral radius 0.99" in said[0]


def test_preflight_section_is_checked_by_name():
    with pytest.raises(ScenarioError, match="preflight.margin"):
        load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.margin": "sometimes"})
    with pytest.raises(ScenarioError, match="preflight.min_decay"):
        load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.min_decay": -1.0})
    sc = load_scenario(CONFIG / "paper_damped.yaml", {})
    assert check_margin(sc, say=pytest.fail) is None   # the paper's law: no margin, nothing said


def test_a_target_out_of_the_models_reach_has_no_margin():
    """A model three times as stiff needs 150 % of p_max for the target: the chambers saturate,
    the integral winds up, and there is no fixed point to linearise about; said, not guessed."""
    stiff = {"controller.model": {"scale": {"youngs_modulus": 3.0}}}
    with pytest.raises(NoFixedPoint, match="no fixed point near its start"):
        loop_margin(load_scenario(CONFIG / "silicone_hanging.yaml", stiff))
    warned = []
    assert check_margin(load_scenario(CONFIG / "silicone_hanging.yaml", stiff), say=pytest.fail,
                        warn=warned.append) is None
    assert warned and warned[0].startswith("preflight: the loop on the controller's model has no fixed point")
