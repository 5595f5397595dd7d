"""A small gains study on the paper's setup: ||p~||_L2 at 10 s for the damped model
(paper_damped.yaml) and the undamped one (paper.yaml), varying one gain group at a time: the
study file studies/gains.yaml on the study runner (soft_arm_study; its table and rows in
runs/studies/gains). Writes docs/gains_study.md and .json.   python -m studies.gains
"""
from __future__ import annotations

import json
from pathlib import Path

from soft_arm_study.cli import run_study
from soft_arm_study.study_file import load_study

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/gains.yaml"
MODELS = {0.1: "paper_damped", 0.0: "paper"}   # rod.kelvin_voigt -> the model's name in the table


def main(out: Path = ROOT / "runs/studies/gains") -> int:
    study = load_study(STUDY)
    run_study(study, out)
    import pyarrow.parquet as pq

    rows = []
    for r in pq.read_table(out / "results.parquet").to_pylist():
        if not rows or rows[-1]["case"] != r["variant"]:
            rows.append({"case": r["variant"]})
        rows[-1][MODELS[r["rod.kelvin_voigt"]]] = {
            "p_err_final": r["p_err_final"], "ratio": r["p_err_ratio"], "v_peak": r["v_err_peak"],
            "error": None if r["status"] == "ok" else r["error"]}
    (ROOT / "docs/gains_study.json").write_text(json.dumps(rows, indent=2) + "\n")
    lines = ["| gains (others as the paper) | damped: ‖p~‖(10 s)/‖p~‖(0) | damped: peak ‖p~_t‖ "
             "| undamped: ‖p~‖(10 s)/‖p~‖(0) |", "|---|---|---|---|"]
    for r in rows:
        d, u = r["paper_damped"], r["paper"]
        und = "blew up" if u["error"] else f"{100 * u['ratio']:.3g} %"
        lines.append(f"| {r['case']} | {100 * d['ratio']:.3g} % | {d['v_peak']:.3g} | {und} |")
    (ROOT / "docs/gains_study.md").write_text("\n".join(lines) + "\n")
    print("wrote docs/gains_study.md")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
