"""The composed graph (launch_graph --composed, container.py): every node in one process on one
executor gives the multi-process graph's bag message for message (soft_arm_bag diff), with the
same nodes' reports and counts; with the sensor model and the estimator too."""
import json
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.ros
ROOT = Path(__file__).resolve().parents[1]
WITH_ENV = ROOT / "scripts/with_env.sh"


def _run(out: Path, *args) -> dict:
    res = subprocess.run([str(WITH_ENV), "launch_graph", "paper_damped", "--duration", "1", "--out", str(out), *args],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode in (0, 5), res.stdout[-2000:] + res.stderr[-2000:]
    return json.loads((out / "metrics.json").read_text())


@pytest.mark.parametrize("extra", [(), ("--set", "estimation.enabled=true")], ids=["loop", "estimator"])
def test_a_composed_run_gives_the_multi_process_runs_bag(tmp_path, extra):
    from soft_arm_bringup.bag.analyze import diff

    composed = _run(tmp_path / "composed", "--composed", *extra)
    procs = _run(tmp_path / "processes", *extra)
    r = diff(tmp_path / "composed" / "bag", tmp_path / "processes" / "bag")
    counts = {t: (x["a"], x["differing"]) for t, x in r["topics"].items()}
    print(f"\ncomposed vs processes: {counts}; real-time factor {composed['real_time_factor']:.2f} "
          f"against {procs['real_time_factor']:.2f}")
    assert r["equal"], r
    assert counts["/soft_arm/state"][0] >= 201 and counts["/soft_arm/actuation"][0] >= 201
    # each run recorded all it published (the counts themselves may differ: a loaded machine makes
    # the simulator offer state 0 again, by design, which the diff counts apart as a repeat)
    for m in (composed, procs):
        assert m["counts"] == {t: m["published"][t] for t in m["counts"]} and not m["uncounted_nodes"]
    assert set(composed["published"]) == set(procs["published"])
    assert (tmp_path / "composed" / "logs" / "soft_arm_graph.log").exists()
    assert not (tmp_path / "composed" / "logs" / "soft_arm_sim.log").exists()   # one process, one log
