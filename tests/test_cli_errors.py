"""launch_graph refuses what it cannot run before any node starts: one line naming the field and
the value, exit code 2, no traceback (Step 12 items 5 and 14)."""
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
LAUNCH = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"


def launch(*args):
    return subprocess.run([str(LAUNCH), "paper_damped", *args], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("value, shown", [("nan", "nan"), ("-1000", "-1000.0"), ("0", "0.0")])
def test_a_duration_without_an_end_is_refused(tmp_path, value, shown):
    res = launch("--duration", value, "--out", str(tmp_path / "run"))
    assert res.returncode == 2, res.stderr[-2000:]
    assert f"sim.duration = {shown}: launch_graph needs a finite duration > 0" in res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "run").exists()


def test_an_unwritable_output_folder_is_named(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    res = launch("--duration", "1", "--out", str(blocker / "run"))
    assert res.returncode == 2, res.stderr[-2000:]
    assert f"--out {blocker / 'run'}: cannot write there (Not a directory)" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and "generator didn't stop" not in res.stderr
