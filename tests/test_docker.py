"""make docker-test's own pieces that run without an engine: the one-line message when none is
there, and the split of compose's merged log into the launcher's per-node logs (CI runs the whole
check with an engine right after make test: scripts/docker_test.sh)."""
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _engine_answers() -> bool:
    for cli in ("/usr/bin/docker", "docker"):
        try:
            if subprocess.run([cli, "info"], capture_output=True, timeout=20).returncode == 0:
                return True
        except (OSError, subprocess.TimeoutExpired):
            pass
    return False


def test_without_an_engine_it_says_in_one_line_what_is_missing():
    if _engine_answers():
        pytest.skip("an engine runs here: make docker-test does the whole check")
    env = {k: v for k, v in os.environ.items() if k != "CI"}
    res = subprocess.run(["bash", str(ROOT / "scripts/docker_test.sh")], capture_output=True, text=True, env=env,
                         timeout=120)
    assert res.returncode == 1
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and ("no docker CLI" in lines[0] or "no Docker engine answers" in lines[0]), res.stderr


def test_the_compose_log_splits_into_the_launchers_node_logs(tmp_path):
    """compose v1 ('outer_loop_1  | ...') and v2 ('project-outer_loop-1  | ...') names."""
    from soft_arm_bringup.docker_check import split_compose_log
    from soft_arm_bringup.launch_graph import published_counts

    text = "\n".join([
        'sim_1         | [INFO] [1.0] [soft_arm.soft_arm_sim]: published counts: {"/soft_arm/state": 5, "/clock": 5}',
        'soft_arm_docker_test-outer_loop-1  | [INFO] [1.0] [x]: published counts: {"/soft_arm/outer_command": 5}',
        'inner_loop_1  | [INFO] [1.0] [x]: published counts: {"/soft_arm/actuation": 5}',
        'target_1      | [INFO] [1.0] [x]: published counts: {"/soft_arm/target": 6, "/soft_arm/markers": 1}',
        'recorder_1    | [INFO] [1.0] [x]: bag closed',
        'Creating soft_arm_docker_test_sim_1 ... done',
    ])
    split_compose_log(text, tmp_path / "logs")
    assert sorted(p.name for p in (tmp_path / "logs").glob("*.log")) == [
        "soft_arm_inner_loop.log", "soft_arm_outer_loop.log", "soft_arm_recorder.log", "soft_arm_sim.log",
        "soft_arm_target.log"]
    # each container's report, from the line it logged (no report folder is shared with it)
    assert sorted(p.name for p in (tmp_path / "logs").glob("*.json")) == [
        "soft_arm_inner_loop.json", "soft_arm_outer_loop.json", "soft_arm_sim.json", "soft_arm_target.json"]
    published, silent = published_counts(tmp_path / "logs")
    assert silent == [] and published["/soft_arm/outer_command"] == 5 and published["/soft_arm/state"] == 5
