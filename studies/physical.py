"""Step 10's study: the physical law on three silicone arms at 200 and 50 Hz, with the chambers and
the 30 ms actuator lag, for static targets (with and without model mismatch) and 0.2 Hz sweeps,
against two baselines (the paper's law as it is; feedforward plus a PD on segment curvature): the
study file studies/physical.yaml on the study runner (soft_arm_study; its table and rows in
runs/studies/physical).

    python -m studies.physical [--out runs/studies/physical]

Writes docs/physical_study.json, docs/physical_study.md (the table of docs/physical_control.md)
and docs/figures/physical_<arm>_{tracking,error,controls}.png (those two cases run again here, in
process, for their time series: the same scenario gives the same run). The graph runs the same
code (make run ARGS=silicone_hanging).
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
from soft_arm_bringup import plots
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_study.cases import expand
from soft_arm_study.cli import run_study
from soft_arm_study.run_case import scenario_of
from soft_arm_study.study_file import load_study

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
STUDY = ROOT / "studies/physical.yaml"
FIGURES = ("silicone_hanging", "thick_arm")   # the arms whose 200 Hz static case is plotted


def _number(v):
    """A table value (NaN: a metric the case did not make) as the row's number, or None."""
    return None if v is None or v != v else float(v)


def study_row(r: dict) -> dict:
    """A row of the table from the study's row (results.parquet)."""
    blew_up = r["status"] != "ok"
    row = {"arm": r["base"], "rate_hz": int(r["variant"].split()[0]), "case": r["variant_2"],
           "p_err_0": r["p_err_0"], "t_end": r["t_final"], "wall_s": r["wall_time"],
           "blew_up_at_s": r["t_final"] if blew_up else None, "error": r["error"] or None}
    if not blew_up:
        row.update(ratio_10s=_number(r["p_err_ratio_10s"]), max_ratio_last_10s=_number(r["p_err_ratio_max_last_10s"]))
    row.update(rms_after_10s=r["p_err_rms_after_10s"], max_after_10s=r["p_err_max_after_10s"])
    if _number(r["pressure_min"]) is not None:
        row.update(p_min_kpa=r["pressure_min"] / 1e3, p_max_kpa=r["pressure_max"] / 1e3)
    return row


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
    ap.add_argument("--out", type=Path, default=ROOT / "runs/studies/physical", help="the study's folder")
    args = ap.parse_args(argv)
    study = load_study(STUDY)
    run_study(study, args.out)
    import pyarrow.parquet as pq

    rows = [study_row(r) for r in pq.read_table(args.out / "results.parquet").to_pylist()]
    figs = {}
    for case in expand(study):
        arm, rate, name = case.labels["base"], case.labels["variant"], case.labels["variant_2"]
        if arm in FIGURES and rate == "200 Hz" and name == "static":
            figs[arm] = figures(arm, run_closed_loop(scenario_of(study, case)))
    duration = study.set["sim.duration"]
    (DOCS / "physical_study.json").write_text(json.dumps({"rows": rows, "figures": figs}, indent=2) + "\n")
    (DOCS / "physical_study.md").write_text(
        f"# Physical arms: the study table\n\nMade by `python -m studies.physical` (studies/physical.yaml on the "
        f"study runner, {duration:g} s a case, in process; docs/physical_control.md explains the rows and the "
        "criteria).\n\n" + table(rows) + "\n")
    print(table(rows))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
