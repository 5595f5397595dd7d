"""launch_graph refuses what it cannot run before any node starts: one line naming the field and
the value, exit code 2, no traceback, and nothing started or written."""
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


def test_an_output_folder_name_too_long_for_the_file_system_is_named(tmp_path):
    res = launch("--out", str(tmp_path / ("x" * 300)))
    assert res.returncode == 2 and "is 300 bytes long; a file system takes at most 255" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_an_unwritable_output_folder_is_named(tmp_path):
    blocker = tmp_path / "a_file"
    blocker.write_text("not a folder")
    res = launch("--duration", "1", "--out", str(blocker / "run"))
    assert res.returncode == 2, res.stderr[-2000:]
    assert f"--out {blocker / 'run'}: cannot write there (Not a directory)" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and "generator didn't stop" not in res.stderr


BAD_SCENARIOS = [  # (scenario text or bytes, --set items, the one line expected on stderr)
    ("controller: 5\n", [], "section 'controller' must be a mapping, got 5"),
    ("target: [1, 2]\n", [], "section 'target' must be a mapping, got [1, 2]"),
    ("controller: {outer: {k_p: fast}}\n", [], "controller.outer.k_p = 'fast': must be a number"),
    ("controller: {outer: {k_p: .nan}}\n", [], "controller.outer.k_p[0] = nan: must be > 0"),
    ("controller: {outer: {k_p: -4.0}}\n", [], "controller.outer.k_p[0] = -4.0: must be > 0"),
    ("target: {type: static_shape, curvature: .nan}\n", [], "target.curvature = nan: must be finite"),
    ("target: {type: static_shape, curvature: 1e6}\n", [], "target.curvature = 1000000.0: must be finite with"),
    ("rod: {n_nodes: 5000}\n", [], "rod.n_nodes = 5000: must be an integer in [3, 2001]"),
    (b"\xd4\x00\xff binary", [], "not a text file (byte 0 is not UTF-8)"),
    ("rod: {n_nodes: 11}\n", ["rod.k3=[1,2"], "--set rod.k3=[1,2: not a YAML value"),
    ("rod: {n_nodes: 11}\n", ["name.x=5"], "--set name.x: name is not a section"),
    ("rod: {n_nodes: 41}\nallocation: {n_segments: 8}\n", ["controller.outer.solver=axial"],
     "controller.outer.solver = 'axial' designs an axial force n_c: with chambers, set allocation.n_c_mode: design"),
    ("allocation: {n_c_mode: both}\n", [],
     "allocation.n_c_mode = 'both': must be one of 'cancel', 'account', 'design'"),
    # Each of these three ran to the end with exit 0 and no word (a straight start, m_c = 0, a
    # section nothing reads):
    ("initial: {tpye: static}\n", [], "initial: unknown field(s) ['tpye']; known: ['type']"),
    ("actuation: {type: constant, m_cc: 5}\n", [], "actuation: unknown field(s) ['m_cc']; known: ['m_c', 'type']"),
    ("graph: {anything: 1}\n", [], "unknown section(s) ['graph']"),
    ("output: {dri: x}\n", [], "output: unknown field(s) ['dri']; known: ['dir', 'trajectory']"),
    ("controller: {model: {youngs_modulus: -1.0}}\n", [], "controller.model.youngs_modulus = -1.0: must be > 0"),
    ("controller: {model: {lenght: 0.4}}\n", [], "controller.model: unknown field(s) ['lenght']"),
    ("controller: {model: {scale: {youngs_modulus: -0.8}}}\n", [],
     "controller.model.scale.youngs_modulus = -0.8: must be a finite number > 0"),
    ("controller: {model: {scale: {lenght: 0.8}}}\n", [], "controller.model.scale: unknown field(s) ['lenght']"),
    ("controller: {model: {density: 1000.0, scale: {density: 1.1}}}\n", [],
     "controller.model.scale.density: controller.model.density is given too"),
    ("target: {type: pressure_shape}\n", [], "target.type = pressure_*: needs the chambers (an allocation: section)"),
    # the chambers' rules live in the schema (soft_arm_model/chambers.py): a negative weight made NaN pressures
    ("rod: {n_nodes: 41}\nallocation: {cancel_weight: -1.0}\n", [], "allocation.cancel_weight = -1.0: must be >= 0"),
    ("rod: {n_nodes: 41}\nallocation: {p_min: -2.0e+5}\n", [], "allocation.p_min = -200000.0: must be >= -101325"),
    # read strictly: a second section must not drop the first silently, and an alias bomb (a small
    # file that expands to gigabytes) is refused before it expands
    ("rod: {n_nodes: 11, kelvin_voigt: 0.1}\nsim: {duration: 1.0}\nrod: {n_nodes: 11}\n", [],
     "line 4: duplicate key 'rod'; each key may appear once"),
    # the name names the run's folder: neither outside runs/ nor longer than a file system takes
    ("name: ../../escaped\n", [], "name = '../../escaped': must be 1 to 120 characters without '/'"),
    ("name: " + "n" * 300 + "\n", [], "name = 'nnnnnnnnnn"),
    ("description: [&a [x, x, x, x, x, x, x, x, x], &b [*a, *a, *a, *a, *a, *a, *a, *a, *a],\n"
     "              &c [*b, *b, *b, *b, *b, *b, *b, *b, *b], [*c, *c, *c, *c, *c, *c, *c, *c, *c]]\n", [],
     "line 2: YAML aliases (*a) are not accepted in a scenario; write the value out"),
]


@pytest.mark.parametrize("text, sets, shown", BAD_SCENARIOS, ids=[b[2][:40] for b in BAD_SCENARIOS])
def test_a_bad_scenario_is_named_before_any_node_starts(tmp_path, text, sets, shown):
    path = tmp_path / "bad.yaml"
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text if text.startswith("name:") else "name: bad\n" + text)
    cmd = [str(LAUNCH), str(path), "--duration", "0.1", "--out", str(tmp_path / "run")]
    for item in sets:
        cmd += ["--set", item]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert shown in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "run").exists()   # nothing started, nothing written


@pytest.mark.parametrize("cmd", [["soft_arm_bag", "info"], ["soft_arm_bag", "recover"], ["replay"],
                                 ["replay", "--regression"]])
def test_a_missing_bag_is_named_in_one_line(tmp_path, cmd):
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup" / cmd[0]
    res = subprocess.run([str(exe), *cmd[1:], str(tmp_path / "nothing")], capture_output=True, text=True,
                         timeout=60)
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert str(tmp_path / "nothing") in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_a_live_port_in_use_is_named_before_any_node_starts(tmp_path):
    """--live on a taken port ended the run with 3, the reason only in the live view's log."""
    import socket

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        res = launch("--duration", "0.1", "--live", str(port), "--out", str(tmp_path / "run"))
    assert res.returncode == 2 and f"--live {port}: the port is taken on 127.0.0.1" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr and not (tmp_path / "run").exists()


def test_ctrl_c_during_the_pre_start_check_is_one_line_and_130(tmp_path):
    """A large grid's pre-start check takes a while, says so, and Ctrl-C during it gives one line and
    128 + SIGINT, not a KeyboardInterrupt traceback."""
    import signal
    import time


    # SIGINT as a terminal gives it (a suite started in the background, `make test &`, runs with
    # SIGINT ignored, and Python then never raises KeyboardInterrupt)
    proc = subprocess.Popen([str(LAUNCH), "silicone_hanging", "--set", "rod.n_nodes=1001", "--out",
                             str(tmp_path / "run")], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    try:
        line = proc.stdout.readline()   # the check says that it runs (the process is past its imports)
        assert "checking silicone_hanging before any node starts: at N = 1001" in line, line
        time.sleep(0.5)
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, (proc.returncode, err)
    assert err.strip() == "launch_graph: stopped by SIGINT (Ctrl-C)", err


@pytest.mark.ros
@pytest.mark.parametrize("verb", ["analyze", "compare"])
def test_an_analysis_folder_that_cannot_be_made_is_named_in_one_line(graph_run, tmp_path, verb):
    """analyze and compare gave tracebacks where they could not write. A folder under a file cannot
    be made, not even by root (CI runs as root, to whom a read-only folder is writable)."""
    (tmp_path / "file").write_text("")
    bag = graph_run[0] / "bag"
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/soft_arm_bag"
    res = subprocess.run([str(exe), verb, str(bag), *([str(bag)] if verb == "compare" else []), "--out",
                          str(tmp_path / "file" / "x")], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, (res.returncode, res.stderr)
    assert f"soft_arm_bag {verb}: cannot write" in res.stderr and "Traceback" not in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


@pytest.mark.parametrize("rate", ["1e-300", "0", "nan", "-2"])
def test_a_replay_rate_out_of_range_is_named(tmp_path, rate):
    """--rate 1e-300 raised OverflowError in a sleep; every rate below 0.001 is refused by name."""
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/replay"
    res = subprocess.run([str(exe), str(tmp_path), "--rate", rate], capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and f"--rate {float(rate)}: must be a finite number >= 0.001" in res.stderr, res.stderr
    assert "Traceback" not in res.stderr


@pytest.mark.parametrize("cause", ["KeyboardInterrupt", "ValueError"])
def test_a_ctrl_c_inside_a_compiled_call_is_still_one_line_and_130(cause, monkeypatch, capfd):
    """numba turns a KeyboardInterrupt raised during a compiled call into a SystemError caused by it
    (ci22: the pre-start check's statics at N = 1001): that is a Ctrl-C too; any other SystemError
    is not."""
    from soft_arm_bringup import launch_graph

    def run(*_a, **_k):
        try:
            raise {"KeyboardInterrupt": KeyboardInterrupt, "ValueError": ValueError}[cause]()
        except BaseException as e:
            raise SystemError("CPUDispatcher(<function accelerations>) returned a result with an exception set") from e

    monkeypatch.setattr(launch_graph, "run", run)
    if cause == "ValueError":
        with pytest.raises(SystemError):
            launch_graph.main(["paper_damped"])
        return
    assert launch_graph.main(["paper_damped"]) == 130
    assert capfd.readouterr().err.strip() == "launch_graph: stopped by SIGINT (Ctrl-C)"


def test_without_out_a_run_goes_to_the_scenarios_output_dir_and_never_shares_it(tmp_path):
    """A scenario's output.dir is honoured (with the start time appended); two runs started in the
    same second used to collide (1 s resolution): the second gets a folder of its own."""
    from soft_arm_bringup.launch_graph import default_out
    from soft_arm_bringup.scenario import load_scenario

    sc = load_scenario({"name": "x", "output": {"dir": str(tmp_path / "somewhere/else/x_runs")}})
    outs = [default_out(sc) for _ in range(3)]
    assert all(o.parent == tmp_path / "somewhere/else" and o.name.startswith("x_runs-20") for o in outs), outs
    assert len(set(outs)) == 3 and all(o.is_dir() for o in outs), outs


@pytest.mark.ros
def test_replay_names_a_topic_the_bag_does_not_hold(graph_run):
    """replay --topics names a topic the bag does not have (it used to replay only /clock, silently)."""
    out, _ = graph_run
    exe = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/replay"
    res = subprocess.run([str(exe), str(out / "bag"), "--topics", "/nonexistent", "/soft_arm/state"],
                         capture_output=True, text=True, timeout=60)
    assert res.returncode == 2 and "--topics /nonexistent: not in" in res.stderr, res.stderr
    assert "/soft_arm/state" in res.stderr.split("it holds", 1)[1] and "Traceback" not in res.stderr


def test_make_run_names_launch_graphs_own_exit_code():
    """GNU make exits with 2 whatever failed; the line before names launch_graph's own code."""
    res = subprocess.run(["make", "-s", "run", "ARGS=paper_damped --duration nan"], cwd=ROOT, capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 2
    assert "make run: launch_graph exited with code 2: refused before any node started" in res.stderr, res.stderr
    res = subprocess.run([str(LAUNCH), "--explain-exit", "3"], capture_output=True, text=True, timeout=60)
    assert res.returncode == 0 and res.stdout.startswith("the run ended early")


SILENT_BEFORE = [b for b in BAD_SCENARIOS
                 if isinstance(b[0], str) and b[0].split(":")[0] in ("initial", "actuation", "graph")]


@pytest.mark.parametrize("text, sets, shown", SILENT_BEFORE, ids=[b[2][:30] for b in SILENT_BEFORE])
@pytest.mark.parametrize("tool", ["inprocess", "run_scenario"])
def test_the_in_process_tools_refuse_what_the_graph_refuses(tmp_path, tool, text, sets, shown):
    """One scenario layer: the in-process closed loop and the open-loop runner refuse a scenario in
    the same line as the launcher's pre-flight check (inprocess skipped half of the checks)."""
    path = tmp_path / "bad.yaml"
    path.write_text("name: bad\n" + text)
    res = subprocess.run([str(ROOT / "scripts/with_env.sh"), tool, str(path), "--out", str(tmp_path / "run")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert shown in res.stderr and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert not (tmp_path / "run").exists()
