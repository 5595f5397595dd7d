"""Offline analysis of soft_arm bags (no ROS runtime: rosbags only).

    soft_arm_bag analyze BAG [--out DIR]        metrics JSON, the paper's figures, a summary table
    soft_arm_bag compare BAG_A BAG_B [--out DIR] two runs side by side (e.g. ideal vs allocated)
    soft_arm_bag info BAG                        topics, types, counts, duration
    soft_arm_bag recover BAG [--out NEW_BAG]     rebuild a bag cut short by a hard kill
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

from .. import plots
from .read import l2, node_weights, read_bag


def metrics(d) -> dict:
    w = node_weights(d.s)
    out = {"bag": str(d.path), "counts": d.counts, "steps": len(d.t), "t_final": float(d.t[-1])}
    if d.p_star is not None:
        pe, ve = l2(w, d.p - d.p_star), l2(w, d.v - d.v_star)
        out.update(p_err_0=float(pe[0]), p_err_final=float(pe[-1]), p_err_ratio=float(pe[-1] / pe[0]),
                   v_err_peak=float(ve.max()), v_err_final=float(ve[-1]))
    if d.theta_star is not None:
        n = len(d.theta_star)
        th_err = np.sqrt(np.sum(np.diff(d.s)[None, :] * (d.theta[:n] - d.theta_star) ** 2, axis=1))
        out.update(theta_err_final=float(th_err[-1]), residual_median=float(np.median(d.residual)),
                   residual_p99=float(np.percentile(d.residual, 99)),
                   solve_time_median=float(np.median(d.solve_time)),
                   solve_time_p99=float(np.percentile(d.solve_time, 99)),
                   outer_not_ok=int(np.count_nonzero(d.outer_status)))
    if d.pressures is not None:
        out.update(pressure_min=float(d.pressures.min()), pressure_max=float(d.pressures.max()),
                   pressure_rms=float(np.sqrt(np.mean(d.pressures**2))),
                   saturated_share=float(d.saturated.astype(bool).mean()),
                   alloc_residual_median=float(np.median(d.alloc_residual)))
    out["events"] = [{"t": ts * 1e-9, "level": lvl, "source": src, "code": code, "text": text}
                     for ts, lvl, src, code, text in d.events]
    return out


def series(d):
    w = node_weights(d.s)
    return d.t, l2(w, d.p - d.p_star), l2(w, d.v - d.v_star)


def analyze(bag: Path, out: Path) -> dict:
    d = read_bag(bag)
    if d.t is None:
        raise SystemExit(f"soft_arm_bag: {bag} holds no /soft_arm/state messages")
    out.mkdir(parents=True, exist_ok=True)
    m = metrics(d)
    figs = {}
    if d.p_star is not None:
        figs["tracking"] = str(plots.tracking(out / "fig_tracking.png", d.t, d.p, d.p_star))
        figs["error"] = str(plots.errors(out / "fig_error.png", {"": series(d)}))
    if d.m_c is not None:
        n = len(d.m_c)
        figs["controls"] = str(plots.controls(out / "fig_controls.png", d.t[:n], d.s_m, d.m_c, d.residual[:n],
                                              d.solve_time[:n], d.pressures))
    m["figures"] = figs
    (out / "metrics.json").write_text(json.dumps(m, indent=2) + "\n")
    return m


def summary_table(m: dict) -> str:
    rows = [("steps recorded", m["steps"]), ("sim time [s]", f"{m['t_final']:.3f}")]
    if "p_err_0" in m:
        rows += [("||p~||_L2 at t = 0", f"{m['p_err_0']:.4e}"), ("||p~||_L2 at the end", f"{m['p_err_final']:.4e}"),
                 ("end / start", f"{100 * m['p_err_ratio']:.3g} %"), ("peak ||p~_t||_L2", f"{m['v_err_peak']:.4e}"),
                 ("final ||p~_t||_L2", f"{m['v_err_final']:.4e}")]
    if "residual_median" in m:
        rows += [("outer residual (median)", f"{m['residual_median']:.2e}"),
                 ("outer solve time median / p99 [ms]",
                  f"{1e3 * m['solve_time_median']:.3f} / {1e3 * m['solve_time_p99']:.3f}"),
                 ("final ||theta~||_L2", f"{m['theta_err_final']:.3e}")]
    if "pressure_max" in m:
        rows += [("pressures min / max [kPa]", f"{m['pressure_min'] / 1e3:.1f} / {m['pressure_max'] / 1e3:.1f}"),
                 ("saturated chamber-steps", f"{100 * m['saturated_share']:.1f} %")]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"  {k:<{width}}  {v}" for k, v in rows)


def compare(a: Path, b: Path, out: Path) -> str:
    da, db = read_bag(a), read_bag(b)
    out.mkdir(parents=True, exist_ok=True)
    ma, mb = metrics(da), metrics(db)
    plots.errors(out / "fig_error_compare.png", {a.name: series(da), b.name: series(db)},
                 title=f"Fig. error: {a.name} vs {b.name}")
    keys = [k for k in ("p_err_0", "p_err_final", "v_err_peak", "v_err_final", "residual_median",
                        "solve_time_median", "saturated_share", "alloc_residual_median") if k in ma or k in mb]
    lines = [f"  {'metric':<22} {a.name:>16} {b.name:>16}"]
    for k in keys:
        fa, fb = ma.get(k), mb.get(k)
        lines.append(f"  {k:<22} {'-' if fa is None else f'{fa:.4e}':>16} {'-' if fb is None else f'{fb:.4e}':>16}")
    (out / "compare.json").write_text(json.dumps({"a": ma, "b": mb}, indent=2) + "\n")
    return "\n".join(lines)


def info(bag: Path) -> str:
    d = read_bag(bag)
    lines = [f"bag: {bag}"]
    for topic, n in sorted(d.counts.items()):
        lines.append(f"  {topic:<28} {d.topics[topic]:<40} {n:>7} msgs")
    if d.t is not None:
        lines.append(f"  duration {d.t[-1] - d.t[0]:.3f} s sim, {len(d.t)} states")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="soft_arm_bag", description="soft_arm bag tools (rosbags, no ROS runtime)")
    sub = ap.add_subparsers(dest="cmd", required=True)
    p = sub.add_parser("analyze")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path)
    p = sub.add_parser("compare")
    p.add_argument("bag_a", type=Path)
    p.add_argument("bag_b", type=Path)
    p.add_argument("--out", type=Path, default=Path("runs/compare"))
    p = sub.add_parser("info")
    p.add_argument("bag", type=Path)
    p = sub.add_parser("recover")
    p.add_argument("bag", type=Path)
    p.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "analyze":
        m = analyze(args.bag, args.out or args.bag.parent / "analysis")
        print(summary_table(m))
        print(f"  metrics and figures in {args.out or args.bag.parent / 'analysis'}")
    elif args.cmd == "compare":
        print(compare(args.bag_a, args.bag_b, args.out))
    elif args.cmd == "info":
        print(info(args.bag))
    elif args.cmd == "recover":
        from .recover import recover
        out, counts = recover(args.bag, args.out)
        print(f"recovered {sum(counts.values())} messages into {out}: {counts}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
