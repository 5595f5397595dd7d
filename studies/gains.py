"""A small gains study on the paper's setup: ||p~||_L2 at 10 s for the damped model
(paper_damped.yaml) and the undamped one (paper.yaml), varying one gain group at a time.
Writes docs/gains_study.md and .json.   python -m studies.gains
"""
from __future__ import annotations

import json
from pathlib import Path

from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"
CASES = [
    ("paper gains", {}, {}),
    ("K_p = 1", {"k_p": 1.0}, {}), ("K_p = 16", {"k_p": 16.0}, {}),
    ("K_q = 0.25", {"k_q": 0.25}, {}), ("K_q = 4", {"k_q": 4.0}, {}),
    ("k_v_ref = 1", {"k_v_ref": 1.0}, {}), ("k_v_ref = 16", {"k_v_ref": 16.0}, {}),
    ("inner x4: k_theta 16, k_w 4, k_u 2", {}, {"k_theta": 16.0, "k_w": 4.0, "k_u": 2.0}),
    ("inner x16: k_theta 64, k_w 8, k_u 8", {}, {"k_theta": 64.0, "k_w": 8.0, "k_u": 8.0}),
]


def main() -> int:
    rows = []
    for label, outer, inner in CASES:
        row = {"case": label}
        for model in ("paper_damped", "paper"):
            sc = load_scenario(CONFIG / f"{model}.yaml")
            sc.sections["controller"]["outer"].update(outer)
            sc.sections["controller"]["inner"].update(inner)
            s = run_closed_loop(sc).summary()
            row[model] = {"p_err_final": s["p_err_final"], "ratio": s["p_err_ratio"], "v_peak": s["v_err_peak"],
                          "error": s["error"]}
        rows.append(row)
        print(f"{label:38s} damped {row['paper_damped']['ratio']:.3e}  undamped {row['paper']['ratio']:.3e}",
              flush=True)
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
