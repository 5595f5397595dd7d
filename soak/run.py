"""Soak: a long lockstep run of the full graph (recorder included), checked for messages lost on
any topic (published vs recorded), memory (RSS of every node over the run) and a stable real-time
factor. Writes soak/results.json and soak/results.md.

    scripts/with_env.sh python -m soak.run --duration 1800
"""
from __future__ import annotations

import argparse
import json
import re
import time
from pathlib import Path

import domain_coordinator
from soft_arm_bringup.bag.read import read_bag
from soft_arm_bringup.launch_graph import log_counts
from soft_arm_bringup.launcher import Launcher
from soft_arm_bringup.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024.0
    return float("nan")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="soak")
    ap.add_argument("--duration", type=float, default=1800.0, help="sim seconds")
    ap.add_argument("--out", type=Path, default=Path("runs/soak"))
    args = ap.parse_args(argv)
    sc = load_scenario(ROOT / "ros2_ws/src/soft_arm_bringup/config/paper_damped.yaml",
                       {"sim.duration": args.duration, "sim.command_timeout": 30.0})
    out = args.out / time.strftime("%Y%m%d-%H%M%S")
    import os
    with domain_coordinator.domain_id() as domain:
        env = dict(os.environ, ROS_DOMAIN_ID=str(domain))
        launcher = Launcher(sc, out, env=env, echo=False)
        launcher.start()
        samples = []
        t0 = time.monotonic()
        reason = None
        while reason is None:
            r = launcher.wait(timeout=10.0)
            if r != "timeout":
                reason = r
            row = {"wall": time.monotonic() - t0}
            for p in launcher.procs:
                if p.popen.poll() is None:
                    row[p.name] = rss_mb(p.popen.pid)
            samples.append(row)
            log = (out / "logs" / "soft_arm_sim.log").read_text()
            prog = re.findall(r"t = ([0-9.]+) s sim, real-time factor ([0-9.]+)", log)
            if prog:
                print(f"[soak] {prog[-1][0]} s sim, real-time factor {prog[-1][1]}, "
                      f"RSS {', '.join(f'{k}={v:.0f}' for k, v in row.items() if k != 'wall')} MB", flush=True)
        codes = launcher.stop()
    log = (out / "logs" / "soft_arm_sim.log").read_text()
    rtf = [(float(a), float(b)) for a, b in re.findall(r"t = ([0-9.]+) s sim, real-time factor ([0-9.]+)", log)]
    published = {}
    for name in ("soft_arm_sim", "soft_arm_target", "soft_arm_outer_loop", "soft_arm_inner_loop"):
        for topic, n in log_counts(out / "logs" / f"{name}.log", "published counts").items():
            published[topic] = published.get(topic, 0) + n
    d = read_bag(launcher.bag_path)
    recorded = d.counts
    nodes = [p.name for p in launcher.procs]
    first = next(s for s in samples if s["wall"] > 0.1 * samples[-1]["wall"])
    last = [s for s in samples if all(n in s for n in nodes)][-1]
    result = {
        "duration_sim": args.duration, "reason": reason, "exit_codes": codes,
        "published": published, "recorded": recorded,
        "lost": {t: published[t] - recorded.get(t, 0) for t in published},
        "steps_recorded": int(len(d.t)),
        "rss_mb_at_10pct": {n: first.get(n) for n in nodes}, "rss_mb_at_end": {n: last.get(n) for n in nodes},
        "rtf_cumulative": rtf[-1][1] if rtf else None,
        "rtf_min_max_after_10pct": [min(b for a, b in rtf if a > 0.1 * args.duration),
                                    max(b for a, b in rtf if a > 0.1 * args.duration)] if rtf else None,
        "wall_time": samples[-1]["wall"], "bag_mb": sum(f.stat().st_size for f in launcher.bag_path.iterdir()) / 1e6,
    }
    (ROOT / "soak").mkdir(exist_ok=True)
    (ROOT / "soak/results.json").write_text(json.dumps(result, indent=2) + "\n")
    lines = [f"Soak: {args.duration:g} s sim of paper_damped in lockstep, full graph with recorder, "
             f"{result['wall_time']:.0f} s wall. Ended: {reason}.", "",
             "| node | RSS at 10 % of the run [MB] | RSS at the end [MB] |", "|---|---|---|"]
    for n in nodes:
        lines.append(f"| {n} | {result['rss_mb_at_10pct'][n]:.1f} | {result['rss_mb_at_end'][n]:.1f} |")
    lines += ["", "| topic | published | recorded | lost |", "|---|---|---|---|"]
    for t in sorted(published):
        lines.append(f"| {t} | {published[t]} | {recorded.get(t, 0)} | {result['lost'][t]} |")
    lines += ["", f"Real-time factor (cumulative) {result['rtf_cumulative']}, range after the first 10 %: "
              f"{result['rtf_min_max_after_10pct']}. Bag: {result['bag_mb']:.1f} MB."]
    (ROOT / "soak/results.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0 if all(v == 0 for v in result["lost"].values()) and reason == "finished" else 1


if __name__ == "__main__":
    raise SystemExit(main())
