"""Step 17 item 2's figure: the pre-flight margin (soft_arm_bringup.preflight) of today's physical
law on each arm of the population, computed on the arm's controller model (its E and rho errors
included), against the growth that the population study measured on the true arm
(studies/results/population_baseline: the static task, variant physical).

    python -m studies.population_margin [--arms 200] [--first 0] [--design] [--set KEY=VALUE] [--out DIR]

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
from soft_arm_bringup.preflight import NoFixedPoint, design_k_i, loop_margin
from soft_arm_bringup.scenario import load_scenario, parse_overrides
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


def scenario_of(arm: int, overrides: dict):
    """The arm's static scenario under the physical law as the population study ran it (Step 10's,
    controller.physical.design: step10), with the run's --set overrides."""
    law = {"controller.law": "physical", "controller.physical.design": "step10"}
    return load_scenario(draw_arm(SEED, arm).scenario("static"), {**law, **overrides})


def margin_of(arm: int, overrides: dict) -> dict:
    sc = scenario_of(arm, overrides)
    m = loop_margin(sc)
    return {"arm": arm, "rho": m.rho, "growth_rate": m.growth_rate, "frequency": m.frequency, "offset": m.offset,
            "bounds": m.bounds, "n_states": m.n_states, "residual": m.residual, "wall_time": m.wall_time}


def design_of(arm: int, overrides: dict) -> dict:
    """k_i from the arm's model (preflight.design_k_i) and the loop's predicted rate at it."""
    sc = scenario_of(arm, overrides)
    try:
        d = design_k_i(sc)
    except NoFixedPoint as e:
        return {"design_error": str(e)}
    out = {"open_decay": d.open_loop.decay, "k_i_design": d.k_i}
    if d.closed_loop is not None:
        out.update(designed_growth_rate=d.closed_loop.growth_rate, designed_offset=d.closed_loop.offset)
    return out


def designed(margins: list[dict]) -> list[str]:
    """What k_i from the model predicts, against today's k_i = 0.5, on the arms with both."""
    both = [m for m in margins if "rho" in m and "designed_growth_rate" in m]
    if not both:
        return []
    stable_now = sum(m["rho"] < 1 for m in both)
    stable = sum(m["designed_growth_rate"] < 0 for m in both)
    thin = sum(m["designed_growth_rate"] > -0.05 for m in both)
    k = sorted(m["k_i_design"] for m in both)
    passive = sum(1 for m in margins if "k_i_design" in m and m["k_i_design"] == 0.0)
    failed = sum(1 for m in margins if "design_error" in m)
    return ["", f"k_i from the model (preflight.design_k_i, 2/3 of the open loop's slowest decay), on the {len(both)} "
            f"arms with a margin both ways: predicted stable {stable} (today's k_i = 0.5: {stable_now}), decay below "
            f"0.05 1/s on {thin}; k_i quartiles {k[len(k) // 4]:.3g} / {k[len(k) // 2]:.3g} / {k[3 * len(k) // 4]:.3g} "
            f"1/s. Passive arm not decaying on its model: {passive}; no fixed point at k_i = 0 or the designed "
            f"k_i: {failed}. Predicted, not run."]


def report(margins: list[dict], rows: dict, overrides: dict | None = None) -> str:
    both = [(m, rows[m["arm"]]) for m in margins if m["arm"] in rows and "rho" in m]
    table = {(p, g): 0 for p in (True, False) for g in (True, False)}
    for m, r in both:
        table[(m["rho"] >= 1, r["growth"] > GREW)] += 1
    none = {True: 0, False: 0}
    for m in margins:
        if "NoFixedPoint" in m.get("error", "") and m["arm"] in rows:
            none[rows[m["arm"]]["growth"] > GREW] += 1
    lines = [f"# Pre-flight margin against measured growth ({len(both)} arms of seed {SEED}, physical law, static)",
             "", f"Settings on every arm: {overrides}; measured: today's law (population_baseline)." if overrides
             else "Today's physical law, as the population study ran it.", "",
             "| | grew (growth > 1.1) | held (<= 1.1) |", "|---|---|---|",
             f"| predicted unstable (rho >= 1) | {table[(True, True)]} | {table[(True, False)]} |",
             f"| predicted stable (rho < 1) | {table[(False, True)]} | {table[(False, False)]} |",
             f"| no fixed point on the model (NoFixedPoint) | {none[True]} | {none[False]} |", "",
             *floors(both), *designed(margins), "",
             "| arm | predicted rate [1/s] | mode [Hz] | measured ln(growth)/15 s [1/s] | growth | predicted floor | "
             "ratio at 10 s | max over 20-30 s | chambers at a bound on the model |",
             "|---|---|---|---|---|---|---|---|---|"]
    for m, r in both:
        lines.append(f"| {m['arm']} | {m['growth_rate']:+.4f} | {m['frequency']:.3g} | "
                     f"{math.log(r['growth']) / SPAN:+.4f} | {r['growth']:.3g} | {m['offset']:.3g} | "
                     f"{r['p_err_ratio_10s']:.3g} | {r['p_err_ratio_max_last_10s']:.3g} | {m['bounds'] or '-'} |")
    failed = [m for m in margins if "error" in m and "NoFixedPoint" not in m["error"]]
    if failed:
        lines += ["", "Not computed: " + "; ".join(f"arm {m['arm']}: {m['error']}" for m in failed)]
    return "\n".join(lines) + "\n"


def floors(both: list) -> list[str]:
    """The predicted static floor (the fixed point's miss on the model) against the measured ratio
    on the arms predicted stable: how many floors above 1 % it foresees."""
    stable = [(m, r) for m, r in both if m["rho"] < 1]
    if not stable:
        return []
    pred = [m["offset"] > 0.01 for m, _ in stable]
    meas = [r["p_err_ratio_max_last_10s"] > 0.01 for _, r in stable]
    hit = sum(p and q for p, q in zip(pred, meas, strict=True))
    return ["", f"Arms predicted stable ({len(stable)}): floor > 1 % predicted on {sum(pred)}, measured (max over "
            f"20-30 s > 1 %) on {sum(meas)}, both on {hit}; median predicted floor "
            f"{100 * sorted(m['offset'] for m, _ in stable)[len(stable) // 2]:.3g} %, median measured "
            f"{100 * sorted(r['p_err_ratio_max_last_10s'] for _, r in stable)[len(stable) // 2]:.3g} %."]


def figure(path: Path, margins: list[dict], rows: dict) -> None:
    """Left: predicted growth rate against the measured one; right: on the arms predicted stable,
    the predicted floor against the measured ratio over 20-30 s."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    both = [(m, rows[m["arm"]]) for m in margins if m["arm"] in rows and "rho" in m]
    fig, (ax, bx) = plt.subplots(1, 2, figsize=(11, 5))
    x = [m["growth_rate"] for m, _ in both]
    y = [math.log(r["growth"]) / SPAN for _, r in both]
    ax.scatter(x, y, s=12)
    lim = max(1e-3, max(map(abs, x + y), default=1.0))
    ax.plot([-lim, lim], [-lim, lim], "k:", lw=0.8, label="measured = predicted")
    ax.axvline(0.0, color="r", lw=0.8)
    ax.axhline(math.log(GREW) / SPAN, color="g", lw=0.8, label="growth 1.1")
    ax.set_xlabel("pre-flight growth rate ln(rho)/dt on the model [1/s]")
    ax.set_ylabel("measured ln(growth)/15 s on the arm [1/s]")
    ax.set_title(f"margin vs growth, {len(both)} arms (seed {SEED})")
    ax.legend(fontsize=8)
    stable = [(m, r) for m, r in both if m["rho"] < 1]
    fx = [max(m["offset"], 1e-6) for m, _ in stable]
    fy = [max(r["p_err_ratio_max_last_10s"], 1e-6) for _, r in stable]
    bx.loglog(fx, fy, "o", ms=3)
    bx.loglog([1e-6, 10], [1e-6, 10], "k:", lw=0.8, label="measured = predicted")
    bx.axvline(0.01, color="r", lw=0.8)
    bx.axhline(0.01, color="g", lw=0.8, label="1 %")
    bx.set_xlabel("pre-flight floor ||p(x*) - p*|| / ||p~(0)|| on the model")
    bx.set_ylabel("measured max ||p~|| / ||p~(0)|| over 20-30 s")
    bx.set_title(f"floor, {len(stable)} arms predicted stable")
    bx.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="population_margin")
    ap.add_argument("--arms", type=int, default=200, help="arms 0 to ARMS - 1 (of those from --first on)")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--design", action="store_true", help="also k_i from each arm's model (design_of)")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE", help="a candidate law's settings, "
                    "on every arm (e.g. controller.physical.axial=true); the measured rows stay today's law's")
    ap.add_argument("--out", type=Path, default=ROOT / "studies/results/population_margin")
    args = ap.parse_args(argv)
    overrides = parse_overrides(args.set)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / ("margins.json" if args.first == 0 else f"margins_from_{args.first}.json")
    margins = json.loads(path.read_text()) if path.exists() else []
    if args.first == 0:   # a second worker's arms (--first) are taken in, the fuller record of an arm kept
        merged = {m["arm"]: m for m in margins}
        for part in sorted(args.out.glob("margins_from_*.json")):
            for m in json.loads(part.read_text()):
                if len(m) > len(merged.get(m["arm"], {})):
                    merged[m["arm"]] = m
        margins = sorted(merged.values(), key=lambda m: m["arm"])
        path.write_text(json.dumps(margins, indent=1) + "\n")
    done = {m["arm"] for m in margins}
    rows = measured_rows()
    by_arm = {m["arm"]: m for m in margins}
    for arm in range(args.first, args.arms):
        if arm not in done:
            try:
                by_arm[arm] = margin_of(arm, overrides)
            except (ParameterError, ArithmeticError, ValueError, RuntimeError) as e:
                by_arm[arm] = {"arm": arm, "error": f"{type(e).__name__}: {e}"}
        m = by_arm[arm]
        if args.design and "rho" in m and "k_i_design" not in m and "design_error" not in m:
            m.update(design_of(arm, overrides))
        elif arm in done:
            continue
        margins = sorted(by_arm.values(), key=lambda m: m["arm"])
        path.write_text(json.dumps(margins, indent=1) + "\n")
        print(f"[population_margin] arm {arm}: " + (f"rate {m['growth_rate']:+.4f} 1/s, {m['wall_time']:.1f} s"
              if "rho" in m else m["error"]) + (f"; k_i from the model {m['k_i_design']:.3g} 1/s"
                                                if "k_i_design" in m else ""), flush=True)
    margins = sorted(by_arm.values(), key=lambda m: m["arm"])
    (args.out / "summary.md").write_text(report(margins, rows, overrides))
    figure(args.out / "margin_vs_growth.png", margins, rows)
    print(f"[population_margin] wrote {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
