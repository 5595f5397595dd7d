"""Step 17 item 2's figure: the pre-flight margin (soft_arm_bringup.preflight) of today's physical
law on each arm of the population, computed on the arm's controller model (its E and rho errors
included), against the growth that the population study measured on the true arm
(studies/results/population_baseline: the static task, variant physical).

    python -m studies.population_margin [--arms 200] [--first 0] [--out studies/results/population_margin]

The measured rate is ln(growth) / 15 s, growth being the study's max ||p~|| over 20-30 s over its
value at 10 s (the maximum falls 10 to 20 s after 10 s): a rough figure, so the comparison is
also given as a table of verdicts, predicted unstable (rho >= 1) against grew (growth > 1.1).
Resumes: arms already in margins.json are not computed again.
"""
from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import pyarrow.parquet as pq
from soft_arm_bringup.preflight import loop_margin
from soft_arm_bringup.scenario import load_scenario
from soft_arm_common.errors import ParameterError
from soft_arm_study.population import draw_arm

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/results/population_baseline"
SEED = 16
GREW = 1.1   # population_report's no_growth criterion
SPAN = 15.0  # [s] from 10 s to the middle of 20-30 s


def measured_rows() -> dict:
    t = pq.read_table(STUDY / "results.parquet").to_pylist()
    return {r["arm"]: r for r in t if r["task"] == "static" and r["variant"] == "physical"}


def margin_of(arm: int) -> dict:
    sc = load_scenario(draw_arm(SEED, arm).scenario("static"), {"controller.law": "physical"})
    m = loop_margin(sc)
    return {"arm": arm, "rho": m.rho, "growth_rate": m.growth_rate, "frequency": m.frequency,
            "n_states": m.n_states, "residual": m.residual, "wall_time": m.wall_time}


def report(margins: list[dict], rows: dict) -> str:
    both = [(m, rows[m["arm"]]) for m in margins if m["arm"] in rows and "rho" in m]
    table = {(p, g): 0 for p in (True, False) for g in (True, False)}
    for m, r in both:
        table[(m["rho"] >= 1, r["growth"] > GREW)] += 1
    none = {True: 0, False: 0}
    for m in margins:
        if "NoFixedPoint" in m.get("error", "") and m["arm"] in rows:
            none[rows[m["arm"]]["growth"] > GREW] += 1
    lines = [f"# Pre-flight margin against measured growth ({len(both)} arms of seed {SEED}, physical law, static)",
             "", "| | grew (growth > 1.1) | held (<= 1.1) |", "|---|---|---|",
             f"| predicted unstable (rho >= 1) | {table[(True, True)]} | {table[(True, False)]} |",
             f"| predicted stable (rho < 1) | {table[(False, True)]} | {table[(False, False)]} |",
             f"| no fixed point on the model (NoFixedPoint) | {none[True]} | {none[False]} |", "",
             "| arm | predicted rate [1/s] | mode [Hz] | measured ln(growth)/15 s [1/s] | growth | ratio at 10 s |",
             "|---|---|---|---|---|---|"]
    for m, r in both:
        lines.append(f"| {m['arm']} | {m['growth_rate']:+.4f} | {m['frequency']:.3g} | "
                     f"{math.log(r['growth']) / SPAN:+.4f} | {r['growth']:.3g} | {r['p_err_ratio_10s']:.3g} |")
    failed = [m for m in margins if "error" in m and "NoFixedPoint" not in m["error"]]
    if failed:
        lines += ["", "Not computed: " + "; ".join(f"arm {m['arm']}: {m['error']}" for m in failed)]
    return "\n".join(lines) + "\n"


def figure(path: Path, margins: list[dict], rows: dict) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    both = [(m, rows[m["arm"]]) for m in margins if m["arm"] in rows and "rho" in m]
    fig, ax = plt.subplots(figsize=(6, 5))
    x = [m["growth_rate"] for m, _ in both]
    y = [math.log(r["growth"]) / SPAN for _, r in both]
    ax.scatter(x, y, s=12)
    lim = max(1e-3, max(map(abs, x + y), default=1.0))
    ax.plot([-lim, lim], [-lim, lim], "k:", lw=0.8, label="measured = predicted")
    ax.axvline(0.0, color="r", lw=0.8)
    ax.axhline(math.log(GREW) / SPAN, color="g", lw=0.8, label="growth 1.1")
    ax.set_xlabel("pre-flight growth rate ln(rho)/dt on the model [1/s]")
    ax.set_ylabel("measured ln(growth)/15 s on the arm [1/s]")
    ax.set_title(f"Pre-flight margin vs measured growth, {len(both)} arms (seed {SEED})")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="population_margin")
    ap.add_argument("--arms", type=int, default=200, help="arms 0 to ARMS - 1 (of those from --first on)")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--out", type=Path, default=ROOT / "studies/results/population_margin")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / ("margins.json" if args.first == 0 else f"margins_from_{args.first}.json")
    margins = json.loads(path.read_text()) if path.exists() else []
    if args.first == 0:   # a second worker's arms (--first) are taken in
        for part in sorted(args.out.glob("margins_from_*.json")):
            margins += [m for m in json.loads(part.read_text()) if m["arm"] not in {n["arm"] for n in margins}]
    done = {m["arm"] for m in margins}
    rows = measured_rows()
    for arm in range(args.first, args.arms):
        if arm in done:
            continue
        try:
            margins.append(margin_of(arm))
        except (ParameterError, ArithmeticError, ValueError, RuntimeError) as e:
            margins.append({"arm": arm, "error": f"{type(e).__name__}: {e}"})
        path.write_text(json.dumps(margins, indent=1) + "\n")
        m = margins[-1]
        print(f"[population_margin] arm {arm}: " + (f"rate {m['growth_rate']:+.4f} 1/s, {m['wall_time']:.1f} s"
              if "rho" in m else m["error"]), flush=True)
    (args.out / "summary.md").write_text(report(margins, rows))
    figure(args.out / "margin_vs_growth.png", margins, rows)
    print(f"[population_margin] wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
