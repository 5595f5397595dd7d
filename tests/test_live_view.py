"""The live view (launch_graph --live, live_view_node.py) with a real Foxglove WebSocket client:
Node's @foxglove/ws-protocol subscribes during a run, receives the rod and the target as
SceneUpdate entities (protobuf, decoded with the schema the server advertises) and the metrics as
JSON. The client's packages install with npm into tests/live/node_modules (package-lock.json)."""
import json
import os
import shutil
import socket
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "tests/live"
LAUNCH = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.fixture(scope="module")
def client():
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.fail("node and npm are needed for the live view test (apt-get install nodejs npm)")
    if not (CLIENT / "node_modules/@foxglove/ws-protocol").exists():
        subprocess.run(["npm", "ci", "--no-audit", "--no-fund", "--silent"], cwd=CLIENT, check=True, timeout=600)
    return CLIENT / "client.mjs"


@pytest.mark.ros
def test_foxglove_client_receives_and_decodes_the_live_run(client, tmp_path):
    port = _free_port()
    run = subprocess.Popen([str(LAUNCH), "paper_damped", "--duration", "4", "--live", str(port), "--out",
                            str(tmp_path / "run")], stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        res = subprocess.run(["node", str(client), f"ws://127.0.0.1:{port}", "90"], capture_output=True, text=True,
                             timeout=120)
        out, _ = run.communicate(timeout=300)
    finally:
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, out[-3000:]
    assert res.returncode == 0, res.stderr
    got = json.loads(res.stdout.strip().splitlines()[-1])
    print("\n" + json.dumps(got))
    assert got["connected"] and not got["errors"], got
    assert got["channels"]["/live/scene"]["schemaName"] == "foxglove.SceneUpdate"
    assert got["channels"]["/live/scene"]["encoding"] == "protobuf"
    assert got["channels"]["/live/metrics"]["encoding"] == "json"
    # live messages during the run: the 4 s run has 801 steps; the client joins while it runs
    assert got["scene"] >= 100 and got["metrics"] >= 100, got
    n_rod, first, last = got["rod_points"]
    assert n_rod >= 100 and set(first + last) == {11}          # the rod: 11 nodes
    assert set(got["target_points"][1] + got["target_points"][2]) == {11}
    assert set(got["m_c_len"][1] + got["m_c_len"][2]) == {10}   # m_c on the 10 hinges
    p_err = got["p_err"][1] + got["p_err"][2]
    assert all(0.0 < e < 0.1 for e in p_err)                   # ||p~|| of the paper run (0.0766 at t = 0)
    # What the client decoded, drawn: the last rod and target it received
    # ($SOFT_ARM_LIVE_FIGURE=docs/figures/live_view.png keeps the picture).
    png = Path(os.environ.get("SOFT_ARM_LIVE_FIGURE", tmp_path / "live_view.png"))
    render(got, png)
    assert png.stat().st_size > 1000


def render(got: dict, png: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(3.6, 4.2))
    for key, style in (("target", "k--"), ("rod", "b-")):
        yz = got["last"][key]["yz"]
        ax.plot([q[0] for q in yz], [q[1] for q in yz], style, marker="o", ms=3, label=key)
    ax.set_aspect("equal")
    ax.invert_yaxis()
    ax.set_xlabel("y [m]")
    ax.set_ylabel("z [m] (down)")
    ax.set_title(f"decoded by the Node client at t = {got['last']['rod']['t']:.2f} s\n"
                 f"{got['scene']} SceneUpdate, {got['metrics']} metrics messages", fontsize=8)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(png, dpi=110)
    plt.close(fig)


def test_the_layout_shows_what_the_live_view_serves_and_the_bag_holds():
    layout = json.loads((ROOT / "docs/foxglove_layout.json").read_text())
    text = json.dumps(layout)
    for topic in ("/live/scene", "/live/metrics.p_err", "/live/metrics.pressures", "/live/metrics.m_c",
                  "/soft_arm/markers", "/soft_arm/actuation.pressures", "/soft_arm/actuation.m_c"):
        assert topic in text, topic
    kinds = {key.split("!")[0] for key in layout["configById"]}
    assert {"3D", "Plot"} <= kinds


def test_the_simulator_waits_for_the_live_view_and_the_recorder_both(tmp_path):
    """With --live the live view subscribes to state, target and actuation too: the sim's start
    condition counts it (LIVE_NODE.subscribes, from which the node makes its subscriptions), so
    that it cannot make up a count the recorder has not joined yet (a run lost 54 target messages
    that way, exit code 4)."""
    import yaml
    from soft_arm_bringup.graph import LIVE_NODE, NODES, wait_for
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_bringup.scenario import load_scenario
    from soft_arm_common import names

    sc = load_scenario(ROOT / "ros2_ws/src/soft_arm_bringup/config/paper_damped.yaml", {})
    counts = {}
    for nodes in (tuple(n.name for n in NODES), (*(n.name for n in NODES), LIVE_NODE.name)):
        launcher = Launcher(sc, tmp_path / str(len(nodes)), nodes=nodes)
        params = yaml.safe_load(launcher.params_file().read_text())
        sim = params[f"{names.NAMESPACE}/{names.SIM}"]["ros__parameters"]
        counts[len(nodes)] = {w.split(":")[0]: int(w.split(":")[1]) for w in sim["wait_for"]}
    plain, live = counts[len(NODES)], counts[len(NODES) + 1]
    assert plain == {w.split(":")[0]: int(w.split(":")[1]) for w in wait_for(True)}
    for topic in plain:
        assert live[topic] == plain[topic] + (topic in LIVE_NODE.subscribes), topic
