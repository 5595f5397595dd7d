"""The main job end to end at a short duration: the graph runs, the bag holds every expected
topic with nothing lost, the metrics agree with the bag, and no node process is left behind."""
import json
import subprocess
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
EXPECTED = {"/clock", "/soft_arm/state", "/soft_arm/target", "/soft_arm/outer_command", "/soft_arm/actuation",
            "/soft_arm/markers", "/soft_arm/events"}


def _node_processes(out: Path):
    ps = subprocess.run(["ps", "-ww", "-eo", "pid,args"], capture_output=True, text=True).stdout  # -ww: full lines
    return [line for line in ps.splitlines() if str(out) in line and "--params-file" in line]


def test_main_job_short_run(graph_run):
    out, res = graph_run
    assert res.returncode == 0, res.stdout[-3000:] + res.stderr[-3000:]
    assert "messages published / recorded" in res.stdout
    m = json.loads((out / "metrics.json").read_text())
    assert set(m["counts"]) == EXPECTED
    assert m["counts"] == {t: m["published"][t] for t in EXPECTED}  # nothing lost
    # One state per step, plus state 0 once more per start-up retry (the simulator re-offers it
    # until the first actuation is back: lockstep.py).
    retries = sum(1 for e in m["events"] if e["code"] == "start_retry")
    assert m["counts"]["/soft_arm/state"] == 201 + retries and m["steps"] == 201
    # Metrics recomputed from the bag itself, with the trapezoidal weights of its own s grid, agree
    # with the job's.
    from soft_arm_bringup.bag.read import read_bag
    d = read_bag(out / "bag")
    w = np.zeros_like(d.s)
    w[:-1] += 0.5 * np.diff(d.s)
    w[1:] += 0.5 * np.diff(d.s)
    pe = np.sqrt(((d.p - d.p_star) ** 2).sum(axis=2) @ w)
    assert np.isclose(pe[0], m["p_err_0"], rtol=1e-12) and np.isclose(pe[-1], m["p_err_final"], rtol=1e-12)
    assert m["p_err_final"] < m["p_err_0"]  # converging
    for fig in ("tracking", "error", "controls"):
        assert Path(m["figures"][fig]).stat().st_size > 10_000
    assert all(code == 0 for code in m["exit_codes"].values()), m["exit_codes"]
    assert _node_processes(out) == []
