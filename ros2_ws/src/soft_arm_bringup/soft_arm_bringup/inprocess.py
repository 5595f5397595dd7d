"""Run a closed-loop scenario in process (no ROS): trajectory NPZ, metrics JSON, the paper's figures.

    python -m soft_arm_bringup.inprocess SCENARIO.yaml [--out DIR] [--set section.key=value]
"""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
from soft_arm_common.errors import ParameterError

from . import plots
from .closed_loop import run_closed_loop
from .scenario import load_scenario, parse_overrides


def write_outputs(log, out: Path, name: str) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(out / "closed_loop.npz", **{k: getattr(log, k) for k in (
        "t", "p", "v", "theta", "p_star", "v_star", "theta_star", "k_v", "m_c", "residual_rel", "solve_time",
        "status", "weights", "est_p", "est_theta", "est_tip_std", "mocap_t", "mocap_p") if getattr(log, k) is not None})
    summary = log.summary()
    summary["real_time_factor"] = summary["t_final"] / max(log.wall_time, 1e-12)
    (out / "metrics.json").write_text(json.dumps(summary, indent=2) + "\n")
    plots.tracking(out / "fig_tracking.png", log.t, log.p, log.p_star, title=f"Fig. tracking ({name})")
    plots.errors(out / "fig_error.png", {name: (log.t, log.p_err, log.v_err)}, title=f"Fig. error ({name})")
    s_m = np.linspace(0, 1, log.m_c.shape[1])
    plots.controls(out / "fig_controls.png", log.t, s_m, log.m_c, log.residual_rel, log.solve_time)
    if log.est_p is not None:
        plots.estimation(out / "fig_estimation.png", log.t, log.p, log.est_p, log.mocap_t, log.mocap_p,
                         title=f"Estimation ({name}, {'in the loop' if log.feedback else 'beside the loop'})")
    return summary


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="inprocess")
    ap.add_argument("scenario", type=Path)
    ap.add_argument("--out", type=Path)
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, parse_overrides(args.set))
        log = run_closed_loop(sc, progress=lambda m: print(f"[inprocess] {m}", flush=True))
    except ParameterError as e:
        print(f"inprocess: {e}", file=sys.stderr)
        return 2
    out = args.out or sc.output_dir
    s = write_outputs(log, out, sc.name)
    if log.error:
        print(f"[inprocess] {sc.name}: STOPPED at t = {log.t[-1]:.3f} s: {log.error}", file=sys.stderr)
    print(f"[inprocess] {sc.name}: ||p~||(0) = {s['p_err_0']:.4e}, ||p~||(t = {s['t_final']:g} s) = "
          f"{s['p_err_final']:.4e} "
          f"({100 * s['p_err_ratio']:.3g} %), peak ||p~_t|| = {s['v_err_peak']:.4e}, median residual "
          f"{s['residual_median']:.2e}, real-time factor {s['real_time_factor']:.1f}; wrote {out}")
    return 0 if log.error is None else 3


if __name__ == "__main__":
    sys.exit(main())
