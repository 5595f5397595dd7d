"""launch_graph, the main job (README Quick start, command 1): a scenario through the node graph.

    launch_graph [SCENARIO.yaml] [--duration S] [--out DIR] [--set section.key=value ...]
                 [--composed] [--stall-timeout S] [--timeout S] [--live [PORT]]

Starts the simulator, target, outer-loop, inner-loop and recorder nodes as separate processes
over DDS (lockstep, sim time on /clock), on a ROS_DOMAIN_ID of its own with localhost discovery,
records every topic to a rosbag2 MCAP bag, then analyses the bag: metrics JSON, the paper's
figures as PNG, and a summary. Default scenario: paper_damped.yaml (the paper's setup with the
one documented change, Kelvin-Voigt damping; paper.yaml is the undamped model). A run that
makes no progress for --stall-timeout seconds of wall time is stopped, and the node that stopped
named; a slow run that progresses is never stopped, unless --timeout gives a limit in all.
"""
from __future__ import annotations

import argparse
import faulthandler
import json
import math
import os
import signal
import sys
import time
from pathlib import Path

from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_common.report import read_report

from .bag.analyze import analyze, summary_table
from .domain import empty_domain
from .graph import LIVE, LIVE_NODE, NODES, check_scenario, graph_nodes
from .launcher import STALL_TIMEOUT, Launcher, forward_signals
from .preflight import check_margin, designed
from .scenario import load_scenario, parse_overrides

# What launch_graph's exit code says (README; `make run` prints the line, since GNU make itself
# exits with 2 whenever a recipe fails).
EXIT_CODES = {
    0: "finished: every message published was recorded",
    2: "refused before any node started (bad scenario, flag or --out; the line above names it)",
    3: "the run ended early: the rod blew up, a node failed, the run stalled (the node that stopped is named) or "
       "it reached --timeout (the line above says which)",
    4: "finished, but messages were published and not recorded (MISSING in the summary)",
    5: "finished, but not the graph's run alone: input from a publisher outside the graph was refused, or the "
       "safety envelope clipped commands (REFUSED / CLIPPED in the summary)",
    130: "stopped by SIGINT (Ctrl-C); 143: by SIGTERM (128 + the signal)",
}


def positive_seconds(text: str) -> float:
    """argparse's type of --stall-timeout and --timeout: a finite number of seconds > 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: must be a finite number of seconds > 0")
    return value


def scenario_dir() -> Path:
    try:
        from ament_index_python.packages import get_package_share_directory

        d = Path(get_package_share_directory("soft_arm_bringup")) / "config"
        if d.is_dir():
            return d
    except Exception:  # noqa: BLE001 (no ament index: fall back to the source tree)
        pass
    return Path(__file__).resolve().parents[1] / "config"


def resolve(name: str) -> Path:
    p = Path(name)
    if p.exists():
        return p
    cand = scenario_dir() / (name if name.endswith(".yaml") else f"{name}.yaml")
    if cand.exists():
        return cand
    known = sorted(x.stem for x in scenario_dir().glob("*.yaml"))
    raise ParameterError(f"scenario {name!r}: no such file, and not one of {known}")


def published_counts(reports: Path, nodes: tuple = NODES) -> tuple[dict, list[str]]:
    """({topic: messages published}, [nodes that wrote no report]) from the JSON reports of the
    nodes that ran (soft_arm_common/report.py) in the folder `reports`. A topic of a node that
    wrote none (it was killed) is left out: its count is not known."""
    published, silent, unknown = {}, [], set()
    for node in nodes:
        if not node.publishes:
            continue
        counts = (read_report(reports, node.name) or {}).get("published")
        if not counts:
            silent.append(node.name)
            unknown.update(names.resolved(t) for t in node.publishes)
        for topic, n in (counts or {}).items():
            published[topic] = published.get(topic, 0) + n
    for topic, n in ((read_report(reports, names.RECORDER) or {}).get("published") or {}).items():
        published[topic] = published.get(topic, 0) + n   # the recorder's own events, written into the bag
    return {t: n for t, n in published.items() if t not in unknown}, silent


def refused_input(reports: Path, nodes: tuple = NODES) -> list[tuple[str, str, str, int]]:
    """[(node, topic, publisher, messages)] the graph's nodes (those that ran) refused because a
    publisher outside the graph sent them (soft_arm_common/sources.py), from their JSON reports."""
    out = []
    for node in nodes:
        for topic, by in ((read_report(reports, node.name) or {}).get("foreign") or {}).items():
            out += [(node.name, topic, who, n) for who, n in by.items()]
    return out


class Interrupted(Exception):
    """The run was stopped by SIGINT/SIGTERM; the graph is down and the bag closed."""

    def __init__(self, signum: int, bag: Path):
        super().__init__(f"stopped by signal {signum}; the bag up to that point is closed in {bag}")
        self.signum = signum


def check_duration(duration: float) -> None:
    """A run through the graph needs an end: a finite duration > 0 (sim.duration <= 0 runs until
    stopped, which only the simulator node alone offers)."""
    if not (math.isfinite(duration) and duration > 0):
        raise ParameterError(f"sim.duration = {duration!r}: launch_graph needs a finite duration > 0 [s] "
                             "(a run until stopped: start the nodes yourself, or stop this one with Ctrl-C)")


def make_run_dir(out: Path, made: bool = False) -> None:
    """Create the run directory now, before any node starts, so that an unwritable --out is named
    (made: default_out made it already)."""
    for part in out.parts:
        if len(os.fsencode(part)) > 255:
            raise ParameterError(f"--out: the folder name {part[:40]!r}... is {len(os.fsencode(part))} bytes long; "
                                 f"a file system takes at most 255")
    if out.exists() and not made:
        raise ParameterError(f"--out {out}: exists; bags are written to new directories")
    try:
        out.mkdir(parents=True, exist_ok=made)
        probe = out / ".write_check"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ParameterError(f"--out {out}: cannot write there ({e.strerror or e})") from None


def bag_size_estimate(sc) -> int:
    """[bytes] the bag of a run, about: 1 kB per control step plus 130 B per node (measured: the
    paper_damped bag, N = 11, filled 2 MB in 4.2 s, 840 steps), and 1 MB for the figures and logs."""
    steps = round(sc.sim.duration / sc.sim.control_period) + 1
    return int(steps * (1000 + 130 * sc.sim.rod.n_nodes)) + 1_000_000


def check_free_space(out: Path, need: int) -> str | None:
    """A warning when the disk of `out` has less than twice `need` bytes free, else None."""
    import shutil

    free = shutil.disk_usage(out).free
    if free < 2 * need:
        return (f"--out {out}: {free / 1e6:.1f} MB free, and this run writes about {need / 1e6:.1f} MB; "
                f"if the disk fills, the recorder stops and `soft_arm_bag recover` rebuilds what was flushed")
    return None


SLOW_CHECK_NODES = 500   # from this grid size on, the pre-start check says that it runs


def check_live_port(port: int) -> None:
    """--live PORT must be free on the live view's address (else the node fails after the start,
    its reason in its log only, and the run ends with 3). 0 asks for any free port."""
    import socket

    LIVE["port"].check(port, "--live")
    if port == 0:
        return
    host = LIVE["host"].default
    with socket.socket() as s:
        try:
            s.bind((host, port))
        except OSError as e:
            raise ParameterError(f"--live {port}: the port is taken on {host} ({e.strerror}); pick another, "
                                 f"or 0 for any free one") from None


def default_out(sc) -> Path:
    """The run directory when --out is not given: the scenario's output.dir with the start time,
    made now (empty); a run started in the same second as another gets -2, -3, ... (mkdir is
    atomic, so two launchers never share a folder)."""
    base = sc.output_dir.parent / f"{sc.output_dir.name}-{time.strftime('%Y%m%d-%H%M%S')}"
    base.parent.mkdir(parents=True, exist_ok=True)
    for k in range(1, 1000):
        out = base if k == 1 else base.with_name(f"{base.name}-{k}")
        try:
            out.mkdir()
        except FileExistsError:
            continue
        except OSError as e:
            raise ParameterError(f"output.dir {sc.output_dir}: cannot write there ({e.strerror or e})") from None
        return out
    raise ParameterError(f"output.dir {sc.output_dir}: 999 runs started in one second")


def recover_bag(bag: Path, recorder_code) -> tuple[Path | None, str]:
    """The recorder did not close its bag (killed): what it flushed, rebuilt by recover next to
    it (<bag>_recovered), and a line that says so. On a full disk (the recorder's exit code 28,
    or recover's own write failing) nothing is written there: (None, the command to recover
    elsewhere)."""
    import errno

    from .bag.errors import BagError
    from .bag.recover import Damage, recover

    elsewhere = f"`soft_arm_bag recover {bag} --out <a folder on another disk>` rebuilds what it flushed"
    if recorder_code == errno.ENOSPC:
        return None, elsewhere
    print(f"[main] the recorder exited with code {recorder_code} and left {bag} unclosed: recovering what it "
          f"flushed", flush=True)
    damage = Damage()
    try:
        fixed, counts = recover(bag, bag.with_name(bag.name + "_recovered"), damage)
    except (BagError, OSError) as e:
        return None, f"recovering next to it failed ({e}); {elsewhere}"
    text = (f"the recorder was stopped hard (exit code {recorder_code}); {sum(counts.values())} messages flushed "
            f"before were recovered into {fixed}" + (f"; {damage.text()}" if damage else ""))
    return fixed, text


def run(scenario_path: Path, out: Path | None, overrides: dict, timeout: float | None = None,
        live: int | None = None, stall: float | None = STALL_TIMEOUT, composed: bool = False) -> dict:
    """Run the scenario's graph and analyse its bag. timeout: wall time [s] in all (None: no
    limit); stall: wall time [s] without progress before the run is stopped as stalled, naming the
    node that stopped (Launcher.wait; None: never); composed: every node in one process
    (container.py), the same topics, parameters and bag."""
    sc = load_scenario(scenario_path, overrides)
    check_duration(sc.sim.duration)
    if sc.sim.rod.n_nodes >= SLOW_CHECK_NODES:
        print(f"[main] checking {sc.name} before any node starts: at N = {sc.sim.rod.n_nodes} the stability limit "
              f"and the equilibria take a while (about a minute at N = 1001)", flush=True)
    check_scenario(sc)   # what a node would refuse, before any node starts
    sc = designed(sc, say=lambda m: print(m, flush=True))   # preflight.design_k_i: k_i from the model
    check_margin(sc, say=lambda m: print(m, flush=True))   # the physical law's margin on its model
    if live is not None:
        check_live_port(live)
    made = out is None
    out = out or default_out(sc)
    make_run_dir(out, made)
    warning = check_free_space(out, bag_size_estimate(sc))
    if warning:
        print(f"launch_graph: warning: {warning}", file=sys.stderr, flush=True)
    # rcl's own log files go with the run (not ~/.ros/log: a read-only HOME stopped every node at
    # rclpy.init, the launcher first), unless the user points ROS_LOG_DIR elsewhere.
    os.environ.setdefault("ROS_LOG_DIR", str(out / "logs" / "ros"))
    with empty_domain() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        extra = {"nodes": tuple(n.name for n in graph_nodes(sc))}   # the sensor model with mocap.enabled
        if live is not None:
            extra = {"nodes": (*extra["nodes"], LIVE_NODE.name), "extra_params": {LIVE_NODE.name: {"port": live}}}
        launcher = Launcher(sc, out, env=env, composed=composed, **extra)
        print(f"[main] scenario {sc.name} ({scenario_path}), {sc.sim.duration:g} s sim, ROS_DOMAIN_ID={domain}, "
              f"output {out}" + (", composed in one process" if composed else ""), flush=True)
        t0 = time.monotonic()
        with forward_signals(launcher):
            try:
                launcher.start()
                reason = launcher.wait(timeout, stall=stall)
            finally:
                codes = launcher.stop()  # also when start() fails half-way: no orphaned node
        wall = time.monotonic() - t0
    if launcher.stop_signal is not None:
        raise Interrupted(launcher.stop_signal, launcher.bag_path)
    if reason != "finished" and not (reason.startswith(f"{names.SIM} exited") and launcher.bag_path.exists()):
        saved = ""
        if launcher.bag_path.exists() and not (launcher.bag_path / "metadata.yaml").exists():
            saved = f"; {recover_bag(launcher.bag_path, codes.get(names.RECORDER))[1]}"
        raise RuntimeError(f"graph run ended early: {reason} (logs in {out / 'logs'}){saved}")
    bag = launcher.bag_path
    recovered = None
    if not (bag / "metadata.yaml").exists() and bag.exists():
        fixed, recovered = recover_bag(bag, codes.get(names.RECORDER))
        if fixed is None:
            raise RuntimeError(f"the recorder did not close {bag}: {recovered}")
        bag = fixed
    m = analyze(bag, out)  # also after a blow-up: the bag up to that point is complete
    m["run_status"] = reason
    m["recovered"] = recovered
    published, silent = published_counts(out / "logs", graph_nodes(sc))
    sim_run = (read_report(out / "logs", names.SIM) or {}).get("run") or {}
    recorder = read_report(out / "logs", names.RECORDER) or {}
    m.update(published=published, uncounted_nodes=silent, exit_codes=codes, wall_time=wall, out=str(out),
             real_time_factor=sim_run.get("real_time_factor"), scenario=str(scenario_path),
             refused_input=refused_input(out / "logs", graph_nodes(sc)), clipped_steps=sim_run.get("clipped_steps", 0),
             foreign_topics=recorder.get("foreign_topics", {}), set_aside=recorder.get("set_aside", {}))
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="launch_graph", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="paper_damped", help="a YAML file or a bundled scenario name")
    ap.add_argument("--duration", type=float, help="override sim.duration [s]")
    ap.add_argument("--out", type=Path, help="run directory (default: the scenario's output.dir, "
                    "runs/<scenario>, with -<time> appended)")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    ap.add_argument("--live", nargs="?", const=8765, type=int, metavar="PORT",
                    help="serve the run live over the Foxglove WebSocket protocol on PORT (default 8765)")
    ap.add_argument("--composed", action="store_true",
                    help="run every node in one process on one executor (a container), not a process a node")
    ap.add_argument("--stall-timeout", type=positive_seconds, default=STALL_TIMEOUT, metavar="SECONDS",
                    help=f"stop the run when the simulation makes no progress for this wall time, naming the node "
                         f"that stopped (default {STALL_TIMEOUT:g}; a slow run that progresses is never stopped)")
    ap.add_argument("--timeout", type=positive_seconds, metavar="SECONDS",
                    help="stop the run after this wall time in all (default: none)")
    ap.add_argument("--explain-exit", type=int, metavar="CODE", help="say what an exit code of launch_graph means")
    args = ap.parse_args(argv)
    if args.explain_exit is not None:
        code = args.explain_exit
        print(EXIT_CODES.get(code, EXIT_CODES[130] if code > 128 else "not an exit code of launch_graph itself "
                             "(a crash: its traceback is above)"))
        return 0
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 <pid>`: where is it stuck?
    try:
        path = resolve(args.scenario)
        overrides = parse_overrides(args.set)
        if args.duration is not None:
            overrides["sim.duration"] = args.duration
        m = run(path, args.out, overrides, timeout=args.timeout, live=args.live, stall=args.stall_timeout,
                composed=args.composed)
        out = Path(m["out"])
    except ParameterError as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 3
    except Interrupted as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 128 + e.signum
    except KeyboardInterrupt:   # Ctrl-C outside the run itself (the pre-start check, the analysis)
        print("launch_graph: stopped by SIGINT (Ctrl-C)", file=sys.stderr)
        return 130
    except SystemError as e:
        # a Ctrl-C that lands inside a compiled (numba) call, e.g. the pre-start check's statics,
        # comes out as "... returned a result with an exception set", caused by the KeyboardInterrupt
        if not isinstance(e.__cause__ or e.__context__, KeyboardInterrupt):
            raise
        print("launch_graph: stopped by SIGINT (Ctrl-C)", file=sys.stderr)
        return 130
    if m["run_status"] != "finished":
        errors = [e["text"] for e in m["events"] if e["level"] >= 2]
        print(f"launch_graph: the simulator stopped: {m['run_status']}; {'; '.join(errors)}", file=sys.stderr)
    recorded = m["counts"]
    lost = {t: n - recorded.get(t, 0) for t, n in m["published"].items() if n > recorded.get(t, 0)}
    extra = {t: recorded.get(t, 0) - n for t, n in m["published"].items() if n < recorded.get(t, 0)}
    print("[main] summary")
    print(summary_table(m))
    rtf = m["real_time_factor"]
    print(f"  real-time factor (graph)            {'n/a (the simulator logged none)' if rtf is None else rtf}")
    print(f"  wall time [s]                       {m['wall_time']:.1f}")
    counted = {t: recorded.get(t, 0) for t in m["published"]}
    print(f"  messages published / recorded       {sum(m['published'].values())} / {sum(counted.values())}"
          + ("" if not lost else f"  MISSING {lost}"))
    if extra:
        print(f"  recorded beyond what we published   {extra} (another publisher on the domain, or a "
              f"re-offered step)")
    if m["uncounted_nodes"]:
        print(f"  not counted                         the topics of {', '.join(m['uncounted_nodes'])} (no published "
              f"counts in the log: killed?); {sum(recorded.values())} messages recorded in all")
    for node, topic, who, n in m["refused_input"]:
        print(f"  REFUSED input                       {n} messages on {topic} from {who}, refused by {node} "
              f"(not the graph's publisher of it)")
    if m["clipped_steps"]:
        print(f"  CLIPPED                             the safety envelope clipped the commands of "
              f"{m['clipped_steps']} steps (safety_clip events in the bag)")
    for topic, t in m["foreign_topics"].items():
        print(f"  foreign topic                       {topic} [{t['type']}] from {', '.join(t['publishers'])}: "
              f"{t['messages']} messages, {t['bytes']} bytes recorded" + (f"; {t['capped']}" if t["capped"] else ""))
    for topic, why in m["set_aside"].items():
        print(f"  not recorded                        {topic}: {why}")
    if m["recovered"]:
        print(f"  RECOVERED                           {m['recovered']}")
    print(f"  bag                                 {m['bag']}")
    for k, v in m["figures"].items():
        print(f"  figure {k:<28} {v}")
    print(f"  metrics                             {out / 'metrics.json'}")
    if m["run_status"] != "finished":
        return 3
    if lost:
        return 4
    return 5 if m["refused_input"] or m["clipped_steps"] else 0


if __name__ == "__main__":
    sys.exit(main())
