"""The headless open-loop runner (run_scenario, open_loop.py) and scenario files (no ROS)."""
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.open_loop import main as run_main
from soft_arm_bringup.scenario import load_scenario
from soft_arm_common.errors import ParameterError

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_sim" / "config"


def test_runner_writes_a_complete_trajectory(tmp_path):
    rc = run_main([str(CONFIG / "sim_open_loop_paper.yaml"), "--out", str(tmp_path), "--set", "sim.duration=0.5"])
    assert rc == 0
    d = np.load(tmp_path / "trajectory.npz")
    assert d["t"].shape == (101,) and d["p"].shape == (101, 11, 2) and d["theta"].shape == (101, 10)
    np.testing.assert_allclose(d["t"], 0.005 * np.arange(101), atol=1e-12)
    assert np.abs(d["p"][-1, :, 0]).max() > 1e-5  # the prescribed m_c moved the rod
    assert np.abs(d["m_c"][50] - 0.2 * np.sin(2 * np.pi * 0.2 * 0.245) * (1 - d["s"][:-1] / 0.5)).max() < 1e-12


@pytest.mark.parametrize("overrides,word", [
    ({"rod.bogus": 1}, "unknown field"), ({"sim.mode": "fast"}, "mode"),
    ({"actuation.type": "function", "actuation.m_c": "os.system('x')"}, "unknown name"),
    ({"sim.substeps": 1, "rod.model": "physical", "rod.n_nodes": 51}, "stability limit"),
    ({"rod.youngs_modulus": -1.0, "rod.model": "physical"}, "youngs_modulus"),
])
def test_bad_scenarios_are_refused_with_the_field_named(overrides, word):
    with pytest.raises(ParameterError, match=word):
        load_scenario(CONFIG / "sim_open_loop_paper.yaml", overrides)


def test_unknown_section_is_refused():
    with pytest.raises(ParameterError, match="unknown section"):
        load_scenario({"rodd": {}})
