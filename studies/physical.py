"""Step 10's study: the physical law on three silicone arms at 200 and 50 Hz, with the chambers and
the 30 ms actuator lag, for static targets (with and without model mismatch) and 0.2 Hz sweeps,
against two baselines (the paper's law as it is; feedforward plus a PD on segment curvature).

    python -m studies.physical [--duration 60] [--arms silicone_hanging,thick_arm]

Writes docs/physical_study.json, docs/physical_study.md (the table of docs/physical_control.md)
and docs/figures/physical_<arm>_{tracking,error,controls}.png. In process (no ROS): the graph runs
the same code (make run ARGS=silicone_hanging).
"""
from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from soft_arm_bringup import plots
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"
DOCS = ROOT / "docs"
ARMS = ("silicone_hanging", "silicone_soft", "thick_arm")
RATES = {200: 0.005, 50: 0.02}


def cases(arm: str) -> dict:
    """Scenario overrides of each row, by name."""
    rod = load_scenario(CONFIG / f"{arm}.yaml").sections["rod"]
    mismatch = {"controller.model": {"youngs_modulus": 0.8 * float(rod["youngs_modulus"]),
                                     "density": 1.1 * float(rod["density"])}}
    return {
        "static": {},
        "static, model E -20 %, rho +10 %": mismatch,
        "sweep 0.2 Hz": {"target": {"type": "pressure_sweep", "fraction": 0.5, "chamber": 0, "chamber_b": 1,
                                    "frequency": 0.2}},
        "baseline: paper's law, chambers and lag": {"controller.law": "paper"},
        "baseline: paper's law, ideal m_c, viscous damping only": {
            "controller.law": "paper", "allocation.enabled": False, "sim.actuator_tau": 0.0, "rod.kelvin_voigt": 0.0},
        "baseline: K_2 u* feedforward + PD on segment curvature": {
            "controller.law": "pcc", "controller.physical": {"k_p": 1.0, "k_d": 0.02}},
    }


def run_case(arm: str, rate: int, name: str, over: dict, duration: float):
    flat = {k: v for k, v in over.items() if k != "target"}
    sc = load_scenario(CONFIG / f"{arm}.yaml", {"sim.duration": duration, "sim.control_period": RATES[rate], **flat})
    if "target" in over:
        sc.sections["target"] = over["target"]
    t0 = time.perf_counter()
    log = run_closed_loop(sc)
    wall = time.perf_counter() - t0
    s = log.summary()
    pe = log.p_err
    row = {"arm": arm, "rate_hz": rate, "case": name, "p_err_0": s["p_err_0"], "t_end": float(log.t[-1]),
           "wall_s": wall, "blew_up_at_s": None if log.error is None else float(log.t[-1]), "error": log.error}
    if log.error is None:
        row.update(ratio_10s=s.get("p_err_ratio_10s"), max_ratio_last_10s=s.get("p_err_ratio_max_last_10s"))
    late = pe[log.t >= min(10.0, log.t[-1])]
    row.update(rms_after_10s=float(np.sqrt(np.mean(late**2))), max_after_10s=float(late.max()))
    if log.pressures is not None:
        row.update(p_min_kpa=float(log.pressures.min() / 1e3), p_max_kpa=float(log.pressures.max() / 1e3))
    return row, log, sc


def verdict(row: dict) -> str:
    """The acceptance criterion each row is held to (docs/physical_control.md)."""
    if row["case"].startswith("baseline"):
        return "-"
    if row["blew_up_at_s"] is not None:
        return "FAIL (blew up)"
    if row["case"].startswith("sweep"):
        return "bounded" if row["max_after_10s"] < 2 * row["p_err_0"] else "FAIL (grew)"
    limit = 0.02 if "model" in row["case"] else 0.01
    ok = row["ratio_10s"] <= limit and (row["max_ratio_last_10s"] <= 0.01 or "model" in row["case"])
    return "pass" if ok else "FAIL"


def table(rows: list[dict]) -> str:
    head = ("| arm | rate | case | ‖p~‖(0) [m^1.5] | ‖p~‖(10 s)/‖p~‖(0) | max over the last 10 s / ‖p~‖(0) | "
            "RMS / max ‖p~‖ after 10 s [m^1.5] | pressures [kPa] | outcome |")
    out = [head, "|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        if r["blew_up_at_s"] is not None:
            ratio = f"blew up at t = {r['blew_up_at_s']:.3g} s"
            last = "-"
        else:
            ratio = f"{100 * r['ratio_10s']:.3g} %" if r.get("ratio_10s") is not None else "-"
            last = f"{100 * r['max_ratio_last_10s']:.3g} %" if r.get("max_ratio_last_10s") is not None else "-"
        press = f"{r['p_min_kpa']:.1f} to {r['p_max_kpa']:.1f}" if "p_max_kpa" in r else "ideal m_c"
        out.append(f"| {r['arm']} | {r['rate_hz']} Hz | {r['case']} | {r['p_err_0']:.3e} | {ratio} | {last} | "
                   f"{r['rms_after_10s']:.2e} / {r['max_after_10s']:.2e} | {press} | {verdict(r)} |")
    return "\n".join(out)


def figures(arm: str, log) -> dict:
    out = {}
    base = DOCS / "figures" / f"physical_{arm}"
    out["tracking"] = str(plots.tracking(base.with_name(base.name + "_tracking.png"), log.t, log.p, log.p_star,
                                         times=(0.0, 1.0, 2.0, 10.0), title=f"{arm}: tracking (200 Hz, static)"))
    out["error"] = str(plots.errors(base.with_name(base.name + "_error.png"), {arm: (log.t, log.p_err, log.v_err)},
                                    title=f"{arm}: ||p~|| and ||p~_t|| (200 Hz, static)"))
    s_m = np.linspace(0, 1, log.m_c.shape[1])
    out["controls"] = str(plots.controls(base.with_name(base.name + "_controls.png"), log.t, s_m, log.m_c,
                                         log.residual_rel, log.solve_time,
                                         log.pressures.reshape(len(log.t), -1) if log.pressures is not None else None))
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="studies.physical", description=__doc__.split("\n\n")[0])
    ap.add_argument("--duration", type=float, default=60.0)
    ap.add_argument("--arms", default=",".join(ARMS))
    args = ap.parse_args(argv)
    rows, figs = [], {}
    for arm in args.arms.split(","):
        for rate in RATES:
            for name, over in cases(arm).items():
                row, log, _ = run_case(arm, rate, name, over, args.duration)
                rows.append(row)
                print(f"[physical] {arm} {rate} Hz {name}: {verdict(row)} "
                      f"({row.get('ratio_10s') or row['blew_up_at_s']}), {row['wall_s']:.1f} s wall", flush=True)
                if rate == 200 and name == "static" and arm in ("silicone_hanging", "thick_arm"):
                    figs[arm] = figures(arm, log)
    (DOCS / "physical_study.json").write_text(json.dumps({"rows": rows, "figures": figs}, indent=2) + "\n")
    (DOCS / "physical_study.md").write_text(
        f"# Physical arms: the study table\n\nMade by `python -m studies.physical --duration {args.duration:g}` "
        "(in process; docs/physical_control.md explains the rows and the criteria).\n\n" + table(rows) + "\n")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
