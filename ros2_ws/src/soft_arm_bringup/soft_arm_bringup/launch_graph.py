"""launch_graph, the main job (README Quick start, command 1): a scenario through the node graph.

    launch_graph [SCENARIO.yaml] [--duration S] [--out DIR] [--set section.key=value ...]

Starts the simulator, target, outer-loop, inner-loop and recorder nodes as separate processes
over DDS (lockstep, sim time on /clock), on a ROS_DOMAIN_ID of its own with localhost discovery,
records every topic to a rosbag2 MCAP bag, then analyses the bag: metrics JSON, the paper's
figures as PNG, and a summary. Default scenario: paper_damped.yaml (the paper's setup with the
one documented change, Kelvin-Voigt damping; paper.yaml is the undamped model).
"""
from __future__ import annotations

import argparse
import faulthandler
import json
import math
import os
import re
import signal
import sys
import time
from pathlib import Path

from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_sim.runner import parse_overrides
from soft_arm_sim.scenario import load_scenario

from .bag.analyze import analyze, summary_table
from .graph import NODES
from .launcher import Launcher, forward_signals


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


def log_counts(log: Path, key: str) -> dict:
    text = log.read_text() if log.exists() else ""
    found = re.findall(rf"{key}: (\{{.*\}})", text)
    return json.loads(found[-1]) if found else {}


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


def make_run_dir(out: Path) -> None:
    """Create the run directory now, before any node starts, so that an unwritable --out is named."""
    if out.exists():
        raise ParameterError(f"--out {out}: exists; bags are written to new directories")
    try:
        out.mkdir(parents=True)
        probe = out / ".write_check"
        probe.write_text("")
        probe.unlink()
    except OSError as e:
        raise ParameterError(f"--out {out}: cannot write there ({e.strerror or e})") from None


def run(scenario_path: Path, out: Path, overrides: dict, timeout: float | None = None) -> dict:
    sc = load_scenario(scenario_path, overrides)
    check_duration(sc.sim.duration)
    make_run_dir(out)
    import domain_coordinator

    with domain_coordinator.domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
        launcher = Launcher(sc, out, env=env)
        print(f"[main] scenario {sc.name} ({scenario_path}), {sc.sim.duration:g} s sim, ROS_DOMAIN_ID={domain}, "
              f"output {out}", flush=True)
        t0 = time.monotonic()
        with forward_signals(launcher):
            try:
                launcher.start()
                reason = launcher.wait(timeout or 120.0 + 10.0 * sc.sim.duration)
            finally:
                codes = launcher.stop()  # also when start() fails half-way: no orphaned node
        wall = time.monotonic() - t0
    if launcher.stop_signal is not None:
        raise Interrupted(launcher.stop_signal, launcher.bag_path)
    if reason != "finished" and not (reason.startswith(f"{names.SIM} exited") and launcher.bag_path.exists()):
        raise RuntimeError(f"graph run ended early: {reason} (logs in {out / 'logs'})")
    m = analyze(launcher.bag_path, out)  # also after a blow-up: the bag up to that point is complete
    m["run_status"] = reason
    published = {}
    for name in (n.name for n in NODES if n.name != names.RECORDER):
        for topic, n in log_counts(out / "logs" / f"{name}.log", "published counts").items():
            published[topic] = published.get(topic, 0) + n
    rtf = re.findall(r"real-time factor ([0-9.]+)", (out / "logs" / f"{names.SIM}.log").read_text())
    m.update(published=published, exit_codes=codes, wall_time=wall,
             real_time_factor=float(rtf[-1]) if rtf else None, scenario=str(scenario_path))
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    return m


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="launch_graph", description=__doc__.split("\n\n")[0])
    ap.add_argument("scenario", nargs="?", default="paper_damped", help="a YAML file or a bundled scenario name")
    ap.add_argument("--duration", type=float, help="override sim.duration [s]")
    ap.add_argument("--out", type=Path, help="run directory (default runs/<scenario>-<time>)")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    args = ap.parse_args(argv)
    faulthandler.register(signal.SIGUSR1, all_threads=True)  # `kill -USR1 <pid>`: where is it stuck?
    try:
        path = resolve(args.scenario)
        overrides = parse_overrides(args.set)
        if args.duration is not None:
            overrides["sim.duration"] = args.duration
        out = args.out or Path("runs") / f"{path.stem}-{time.strftime('%Y%m%d-%H%M%S')}"
        m = run(path, out, overrides)
    except ParameterError as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 2
    except RuntimeError as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 3
    except Interrupted as e:
        print(f"launch_graph: {e}", file=sys.stderr)
        return 128 + e.signum
    if m["run_status"] != "finished":
        errors = [e["text"] for e in m["events"] if e["level"] >= 2]
        print(f"launch_graph: the simulator stopped: {m['run_status']}; {'; '.join(errors)}", file=sys.stderr)
    recorded = m["counts"]
    lost = {t: n - recorded.get(t, 0) for t, n in m["published"].items() if n != recorded.get(t, 0)}
    print("[main] summary")
    print(summary_table(m))
    rtf = m["real_time_factor"]
    print(f"  real-time factor (graph)            {'n/a (the simulator logged none)' if rtf is None else rtf}")
    print(f"  wall time [s]                       {m['wall_time']:.1f}")
    print(f"  messages published / recorded       {sum(m['published'].values())} / {sum(recorded.values())}"
          + ("" if not lost else f"  MISSING {lost}"))
    print(f"  bag                                 {out / 'bag'}")
    for k, v in m["figures"].items():
        print(f"  figure {k:<28} {v}")
    print(f"  metrics                             {out / 'metrics.json'}")
    if m["run_status"] != "finished":
        return 3
    return 0 if not lost else 4


if __name__ == "__main__":
    sys.exit(main())
