"""The closed loop through the node graph (separate processes over DDS, lockstep): real-time
factor, DDS latency per hop, and the recorder's throughput and CPU share.

A probe process-local subscriber stamps the wall-clock arrival of every state, outer command and
actuation; per step k the hops are state(k) -> command(k) -> actuation(k) -> state(k+1). The probe
itself is one more subscriber on each topic.
"""
from __future__ import annotations

import os
import statistics
import time
from pathlib import Path

import domain_coordinator
import numpy as np
from soft_arm_bringup.scenario import load_scenario

from .common import CONFIG, save


def cpu_seconds(pid: int) -> float:
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def graph_run(scenario: Path, overrides: dict, out: Path, probe: bool = True, record: bool = True,
              executor: str = "events", node_params: dict | None = None):
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from soft_arm_bringup.graph import wait_for
    from soft_arm_bringup.launcher import Launcher
    from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState

    sc = load_scenario(scenario, overrides)
    n_steps = round(sc.sim.duration / sc.sim.control_period)
    arrivals = {"state": {}, "cmd": {}, "act": {}}
    with domain_coordinator.domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain), SOFT_ARM_EXECUTOR=executor)
        links = wait_for(record, 1 if probe else 0)
        if probe:
            links = [w.replace("outer_command:2:", "outer_command:3:").replace("actuation:2:", "actuation:3:")
                     for w in links]
        nodes = Launcher.nodes if record else tuple(n for n in Launcher.nodes if n != "soft_arm_recorder")
        extra = {"soft_arm_sim": {"wait_for": links}}
        for name, values in (node_params or {}).items():   # merged per node (the sim keeps its wait_for)
            extra[name] = {**extra.get(name, {}), **values}
        launcher = Launcher(sc, out, nodes=nodes, env=env, echo=False, extra_params=extra)
        launcher.start()
        t0 = time.monotonic()
        ctx = rclpy.context.Context()
        rclpy.init(context=ctx, domain_id=domain)
        if probe:  # join once the nodes are up, so that every writer matches it (see test_graph_lockstep.py)
            watcher = rclpy.create_node("graph_watcher", context=ctx)
            while not (watcher.count_publishers("/soft_arm/actuation") and watcher.count_publishers("/soft_arm/state")):
                if time.monotonic() - t0 > 60:
                    launcher.stop()
                    raise RuntimeError("the graph's nodes did not come up within 60 s")
                time.sleep(0.05)
            watcher.destroy_node()
            ctx.try_shutdown()
            ctx = rclpy.context.Context()
            rclpy.init(context=ctx, domain_id=domain)
        node = rclpy.create_node("latency_probe", context=ctx)
        if probe:
            for key, typ, topic in (("state", RodState, "/soft_arm/state"), ("cmd", OuterLoopCommand,
                                    "/soft_arm/outer_command"), ("act", Actuation, "/soft_arm/actuation")):
                node.create_subscription(typ, topic, lambda m, k=key: arrivals[k].setdefault(m.step,
                                                                                          time.perf_counter()), 1000)
        ex = SingleThreadedExecutor(context=ctx)
        ex.add_node(node)
        rec = next((p for p in launcher.procs if p.name == "soft_arm_recorder"), None)
        rec_cpu = []  # (wall, recorder CPU seconds): the share is taken over the run, not start-up
        while time.monotonic() - t0 < 1200:
            ex.spin_once(timeout_sec=0.01)
            if any(p.popen.poll() is not None for p in launcher.procs):
                break
            try:
                rec_cpu.append((time.monotonic(), cpu_seconds(rec.popen.pid) if rec else 0.0))
            except (OSError, IndexError):
                pass
        launcher.stop()
        ex.shutdown()
        node.destroy_node()
        ctx.try_shutdown()
    import re
    log = (out / "logs" / "soft_arm_sim.log").read_text()
    rtf = float(re.findall(r"real-time factor ([0-9.]+)", log)[-1])
    slowest, retries = re.findall(r"slowest step ([0-9.]+) ms wall, [0-9]+ over 50 ms, ([0-9]+) start retries", log)[-1]
    wall = n_steps * sc.sim.control_period / rtf
    # Recorder CPU over the middle 80 % of the run (the sim's first state to its exit).
    share = 0.0
    if rec_cpu:
        t_end = rec_cpu[-1][0]
        a = min(rec_cpu, key=lambda x: abs(x[0] - (t_end - 0.9 * wall)))
        b = min(rec_cpu, key=lambda x: abs(x[0] - (t_end - 0.1 * wall)))
        share = (b[1] - a[1]) / (b[0] - a[0]) if b[0] > a[0] else 0.0
    hops = {}
    if probe:
        ks = [k for k in range(n_steps) if all(k in arrivals[x] for x in ("state", "cmd", "act"))
              and (k + 1) in arrivals["state"]]
        hops = {"state -> outer command": np.array([arrivals["cmd"][k] - arrivals["state"][k] for k in ks]),
                "outer command -> actuation": np.array([arrivals["act"][k] - arrivals["cmd"][k] for k in ks]),
                "actuation -> next state": np.array([arrivals["state"][k + 1] - arrivals["act"][k] for k in ks])}
    bag = out / "bag"
    size = sum(f.stat().st_size for f in bag.iterdir()) if record else 0
    from soft_arm_bringup.bag.read import read_bag
    msgs = sum(read_bag(bag).counts.values()) if record else 0
    return {"rtf": rtf, "slowest_ms": float(slowest), "start_retries": int(retries), "hops": hops,
            "bag_bytes": size, "messages": msgs, "wall": wall, "recorder_cpu_share": share,
            "sim_seconds": sc.sim.duration}


def run(repeats: int = 3) -> None:
    import tempfile
    rows, hop_rows, bag_rows = [], [], []
    # The silicone set is not here: its closed loop blows up within 0.07 s at 200 Hz (README), so a
    # graph real-time factor would measure nothing; its simulator core figures are in the sim section.
    batched = {"soft_arm_recorder": {"take_period": 0.05}}
    cases = (("paper setup (N = 11), recorder taking every 50 ms (take_period 0.05)", True, "events", batched),
             ("paper setup (N = 11), recorder, EventsExecutor (default)", True, "events", None),
             ("paper setup (N = 11), recorder, SingleThreadedExecutor", True, "single", None),
             ("paper setup (N = 11), no recorder, EventsExecutor", False, "events", None))
    runs = {label: [] for label, *_ in cases}
    for _ in range(repeats):  # interleaved, so that a drift in the machine's speed hits every case alike
        for label, record, executor, params in cases:
            with tempfile.TemporaryDirectory() as d:
                runs[label].append(graph_run(CONFIG / "paper_damped.yaml", {"sim.duration": 10.0}, Path(d) / "run",
                                             probe=False, record=record, executor=executor, node_params=params))
    for label, record, executor, _ in cases:
        results = sorted(runs[label], key=lambda r: r["rtf"])
        rtfs = [r["rtf"] for r in results]
        rows.append({"case": label, "rtf": {"median": rtfs[len(rtfs) // 2], "min": rtfs[0], "max": rtfs[-1],
                                            "n": repeats},
                     "slowest_ms": statistics.median(r["slowest_ms"] for r in results),
                     "retried": sum(r["start_retries"] > 0 for r in results)})
        print(f"  graph {label}: real-time factor {rtfs}", flush=True)
        if not (record and executor == "events"):
            continue  # the bag rows: the default recorder and the per-message one
        r = results[len(results) // 2]
        bag_rows.append({"case": label, "bag_mb_per_sim_s": r["bag_bytes"] / 1e6 / r["sim_seconds"],
                         "msgs_per_s": r["messages"] / r["wall"], "mb_per_s": r["bag_bytes"] / 1e6 / r["wall"],
                         "recorder_cpu_share": r["recorder_cpu_share"]})
    with tempfile.TemporaryDirectory() as d:
        r = graph_run(CONFIG / "paper_damped.yaml", {"sim.duration": 10.0}, Path(d) / "run", probe=True)
    for hop, x in r["hops"].items():
        hop_rows.append({"hop": hop, "median_ms": 1e3 * float(np.median(x)),
                         "p99_ms": 1e3 * float(np.percentile(x, 99)), "samples": int(x.size)})
        print(f"  hop {hop}: median {1e3 * np.median(x):.3f} ms, p99 {1e3 * np.percentile(x, 99):.3f} ms")
    save("Closed loop through the node graph (lockstep, separate processes)", rows,
         [("case", "case"), ("rtf", "real-time factor, median (min-max)"),
          ("slowest_ms", "slowest round trip [ms], median"), ("retried", "runs with a start-up retry")],
         notes=f"{repeats} runs of 10 s of sim time each, the cases interleaved; 5 processes with the recorder, "
               "4 without. The factor counts from the first state: discovery before it is not in it, a "
               "start-up retry after it is (such a run shows as the minimum).",
         replaces=("Closed loop through the node graph (lockstep, 5 processes incl. recorder)",))
    save("DDS latency per hop (paper setup, 2000 steps)", hop_rows,
         [("hop", "hop"), ("median_ms", "median [ms]"), ("p99_ms", "p99 [ms]"), ("samples", "steps")],
         notes="Wall-clock arrival at a probe subscriber; each hop includes the receiving node's compute.")
    save("Bags: size and recorder throughput", bag_rows,
         [("case", "case"), ("bag_mb_per_sim_s", "bag MB per sim second"), ("msgs_per_s", "messages/s"),
          ("mb_per_s", "MB/s"), ("recorder_cpu_share", "recorder CPU share (of one core)")],
         notes="Throughput is what the recorder sustained in the lockstep run (the graph sets the pace); "
               "its CPU share is over the middle 80 % of the run (start-up imports excluded).")


def run_sources(repeats: int = 3) -> None:
    """What checking the sender of every lockstep input costs (soft_arm_common/sources.py: a twin
    subscription per input, paired by bytes): the graph with the checks (the default) against the
    same graph with accept_foreign on every node and the recorder's graph_sources off."""
    import tempfile

    off = {n: {"accept_foreign": True} for n in ("soft_arm_sim", "soft_arm_target", "soft_arm_outer_loop",
                                                   "soft_arm_inner_loop")}
    off["soft_arm_recorder"] = {"graph_sources": False}
    cases = (("paper setup (N = 11), recorder: senders checked (default)", None),
             ("paper setup (N = 11), recorder: senders not checked (accept_foreign, graph_sources false)", off))
    runs = {label: [] for label, _ in cases}
    for _ in range(repeats):   # interleaved
        for label, params in cases:
            with tempfile.TemporaryDirectory() as d:
                runs[label].append(graph_run(CONFIG / "paper_damped.yaml", {"sim.duration": 10.0}, Path(d) / "run",
                                             probe=False, node_params=params)["rtf"])
    rows = []
    for label, _ in cases:
        r = sorted(runs[label])
        rows.append({"case": label, "rtf": {"median": r[len(r) // 2], "min": r[0], "max": r[-1], "n": repeats}})
        print(f"  sources {label}: real-time factor {r}", flush=True)
    rows[0]["ratio"] = rows[0]["rtf"]["median"] / rows[1]["rtf"]["median"]
    save("Sender checks of the lockstep inputs (sources.py)", rows,
         [("case", "graph, 10 s of paper_damped"), ("rtf", "real-time factor"), ("ratio", "checked / unchecked")],
         notes="Medians of interleaved runs in one session: the price of refusing a stranger's input.")
