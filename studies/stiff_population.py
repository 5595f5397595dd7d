"""Step 19 item 1 on the population: the same law stepped by Verlet and by the stiff stepper
(studies/population_step19_stiff.yaml), arm by arm: the verdicts (population_report.criteria_of),
the metrics' differences and the wall time a case, into stepper.md of the study's folder.

    scripts/with_env.sh python -m studies.stiff_population [--study DIR]
"""
from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
from soft_arm_study.population_report import criteria_of

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/results/population_step19_stiff"
METRICS = ("p_err_ratio_10s", "p_err_ratio_max_last_10s", "p_err_rms_rel")


def pairs(rows: list[dict]) -> dict:
    """{(arm, task): {variant: row}} of the cases done by both variants."""
    out: dict = {}
    for r in rows:
        out.setdefault((r["arm"], r["task"]), {})[r["variant"]] = r
    return {k: v for k, v in out.items() if {"verlet", "sdirk2"} <= set(v)}


def report(rows: list[dict]) -> str:
    both = pairs(rows)
    lines = [f"# Verlet against sdirk2 on the population ({len({a for a, _ in both})} arms of seed 16)", "",
             "| task | cases | same verdicts | wall a case, Verlet [s] median | sdirk2 [s] median | "
             "speed-up median (min-max) | largest relative difference of " + ", ".join(METRICS) + " |",
             "|---|---|---|---|---|---|---|"]
    for task in sorted({t for _, t in both}):
        cases = [v for (_, t), v in sorted(both.items()) if t == task]
        same = sum(criteria_of(c["verlet"]) == criteria_of(c["sdirk2"]) for c in cases)
        wall_v = [c["verlet"]["wall_time"] for c in cases]
        wall_i = [c["sdirk2"]["wall_time"] for c in cases]
        ratio = [a / b for a, b in zip(wall_v, wall_i, strict=True)]
        diffs = []
        for m in METRICS:
            d = [abs(c["sdirk2"][m] - c["verlet"][m]) / abs(c["verlet"][m]) for c in cases
                 if isinstance(c["verlet"].get(m), float) and math.isfinite(c["verlet"][m]) and c["verlet"][m] != 0
                 and isinstance(c["sdirk2"].get(m), float) and math.isfinite(c["sdirk2"][m])]
            diffs.append(f"{max(d):.2e}" if d else "-")
        lines.append(f"| {task} | {len(cases)} | {same} | {np.median(wall_v):.1f} | {np.median(wall_i):.1f} | "
                     f"{np.median(ratio):.2f} ({min(ratio):.2f}-{max(ratio):.2f}) | {', '.join(diffs)} |")
    lines += ["", "Per case: arm, task, the verdicts (Verlet / sdirk2), the wall times [s].", "",
              "| arm | task | Verlet | sdirk2 | wall Verlet | wall sdirk2 |", "|---|---|---|---|---|---|"]
    for (arm, task), v in sorted(both.items()):
        verdict = {k: ", ".join(n for n, ok in criteria_of(r).items() if ok) or "none" for k, r in v.items()}
        lines.append(f"| {arm} | {task} | {verdict['verlet']} | {verdict['sdirk2']} | "
                     f"{v['verlet']['wall_time']:.1f} | {v['sdirk2']['wall_time']:.1f} |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="stiff_population", description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", type=Path, default=STUDY, help="the study's folder (results.parquet)")
    args = ap.parse_args(argv)
    text = report(pq.read_table(args.study / "results.parquet").to_pylist())
    (args.study / "stepper.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
