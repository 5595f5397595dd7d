"""Step 18's acceptance table, in process on the study runner: the loop on the true state, on the
shape fit's estimate and on the Cosserat EKF's (studies/estimation.yaml; with the model 20 % soft
and 10 % heavy: studies/estimation_mismatch.yaml), and the figure of the estimate on paper_damped
(true, estimated and measured shapes at four times, the error over time). Writes
docs/estimation_study.md and .json, docs/figures/estimation_paper_damped.png; the tables stay in
studies/results/estimation*/ (resumable).

    python -m studies.estimation [--workers 2]
"""
from __future__ import annotations

import argparse
import json
from pathlib import Path

import pyarrow.parquet as pq
from soft_arm_bringup import plots
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_study.cli import run_study
from soft_arm_study.study_file import load_study

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ("estimation", "estimation_mismatch")
SENSITIVITY = "estimation_sensitivity"
FIGURE = ROOT / "docs/figures/estimation_paper_damped.png"
SENSITIVITY_FIGURE = ROOT / "docs/figures/estimation_sensitivity.png"
SWEEPS = (("noise [mm]", {"noise 0.1 mm": 0.1, "default": 0.5, "noise 1 mm": 1.0, "noise 2 mm": 2.0}),
          ("latency [ms]", {"latency 0 ms": 0, "default": 10, "latency 20 ms": 20, "latency 30 ms": 30}),
          ("markers", {"2 markers": 2, "3 markers": 3, "default": 5, "8 markers": 8}),
          ("tip marker", {"default": "seen", "tip hidden 1.0-1.5 s": "hidden 0.5 s"}))
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config/paper_damped.yaml"
ESTIMATORS = ("true state", "shape fit", "Cosserat EKF")


def _rows(name: str, workers: int | None) -> list[dict]:
    out = ROOT / "studies/results" / name
    run_study(load_study(ROOT / f"studies/{name}.yaml"), out, workers=workers)
    return pq.read_table(out / "results.parquet").to_pylist()


def _fmt(x, spec: str) -> str:
    return "-" if x is None or x != x else format(x, spec)


def table(rows: list[dict]) -> tuple[list[dict], str]:
    """The rows by arm and estimator, with the error at 10 s against the true state's."""
    by = {}
    for r in rows:
        by[(r["base"], r["variant"])] = r
    out, lines = [], ["| arm | state read | ||p~||(10 s) / ||p~||(0) | x true state's | estimate: RMS of p [mm] | "
                      "RMS of theta [mrad] | tip median / p95 [mm] |", "|---|---|---|---|---|---|---|"]
    for arm in dict.fromkeys(r["base"] for r in rows):
        ref = by.get((arm, "true state"), {}).get("p_err_ratio_10s")
        for est in ESTIMATORS:
            r = by.get((arm, est))
            if r is None:
                continue
            ratio = r["p_err_ratio_10s"]
            row = {"arm": arm, "state": est, "status": r["status"], "p_err_ratio_10s": ratio,
                   "times_true": None if not ref or ratio is None else ratio / ref,
                   **{k: r.get(k) for k in ("estimation_p_rms_mm", "estimation_theta_rms_mrad",
                                             "estimation_tip_median_mm", "estimation_tip_p95_mm")}}
            out.append(row)
            err = f"{100 * ratio:.3g} %" if r["status"] == "ok" else f"{r['status']} ({r['error'][:60]})"
            p, th = _fmt(row["estimation_p_rms_mm"], ".3f"), _fmt(row["estimation_theta_rms_mrad"], ".2f")
            tip = f"{_fmt(row['estimation_tip_median_mm'], '.3f')} / {_fmt(row['estimation_tip_p95_mm'], '.3f')}"
            lines.append(f"| {arm} | {est} | {err} | {_fmt(row['times_true'], '.2f')} | {p} | {th} | {tip} |")
    return out, "\n".join(lines)


def sensitivity(rows: list[dict]) -> tuple[dict, str]:
    """The sensitivity table {arm: {estimator: {variant: p_err_ratio_10s}}} and its figure."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    table = {}
    for r in rows:
        value = r["p_err_ratio_10s"] if r["status"] == "ok" else float("nan")
        table.setdefault(r["base"], {}).setdefault(r["variant_2"], {})[r["variant"]] = value
    fig, axes = plt.subplots(1, len(SWEEPS), figsize=(4 * len(SWEEPS), 3.6), sharey=True)
    lines = ["| arm | estimator | " + " | ".join(v for _, sweep in SWEEPS for v in sweep if v != "default")
             + " | default |", "|---|---|" + "---|" * (sum(len(s) - 1 for _, s in SWEEPS) + 1)]
    for i, (arm, by_est) in enumerate(table.items()):
        for j, (est, values) in enumerate(by_est.items()):
            for ax, (label, sweep) in zip(axes, SWEEPS, strict=True):
                xs = list(sweep.values())
                ax.semilogy(range(len(xs)) if isinstance(xs[0], str) else xs,
                            [100 * values.get(v, float("nan")) for v in sweep], "o-" if j else "s--",
                            color=f"C{2 * i + j}", label=f"{arm}, {est}")
                ax.set_xlabel(label)
                if isinstance(xs[0], str):
                    ax.set_xticks(range(len(xs)), xs)
                ax.grid(alpha=0.3, which="both")
            cells = [values.get(v) for _, sweep in SWEEPS for v in sweep if v != "default"] + [values.get("default")]
            lines.append(f"| {arm} | {est} | " + " | ".join(_fmt(None if c is None else 100 * c, ".3g") + " %"
                                                            for c in cells) + " |")
    axes[0].set_ylabel("||p~||(10 s) / ||p~||(0) [%]")
    axes[-1].legend(fontsize=7)
    fig.suptitle("The loop on the estimate against the sensor (one setting at a time from 5 markers, 0.5 mm, "
                 "10 ms)", fontsize=10)
    fig.tight_layout()
    fig.savefig(SENSITIVITY_FIGURE, dpi=110)
    plt.close(fig)
    return table, "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="studies.estimation", description=__doc__.split("\n\n")[0])
    ap.add_argument("--workers", type=int, default=None)
    args = ap.parse_args(argv)
    results, text = {}, ["# Step 18: the loop on an estimate (generated by `python -m studies.estimation`)", "",
                         "In process, 10 s a case, the default sensor (5 markers at 0.5 mm, 100 Hz, 10 ms latency). "
                         "||p~|| is the true state's; 'x true state's' is its ratio to the loop on the true state. "
                         "The estimate's errors are against the true state over the whole run (its start "
                         "included).", ""]
    for name in STUDIES:
        rows, md = table(_rows(name, args.workers))
        results[name] = rows
        text += [f"## {name} (studies/{name}.yaml)", "", md, ""]
    sens, md = sensitivity(_rows(SENSITIVITY, args.workers))
    results[SENSITIVITY] = sens
    text += [f"## {SENSITIVITY} (studies/{SENSITIVITY}.yaml): ||p~||(10 s) / ||p~||(0)", "", md, "",
             f"![sensitivity]({SENSITIVITY_FIGURE.relative_to(ROOT / 'docs')})", ""]
    log = run_closed_loop(load_scenario(CONFIG, {"estimation.enabled": True, "estimation.method": "cosserat_ekf"}))
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    plots.estimation(FIGURE, log.t, log.p, log.est_p, log.mocap_t, log.mocap_p, times=(0.0, 0.05, 1.0, 10.0),
                     title="paper_damped, the loop on the Cosserat EKF's estimate (5 markers, 0.5 mm, 10 ms)")
    text += [f"![the estimate on paper_damped]({FIGURE.relative_to(ROOT / 'docs')})", ""]
    (ROOT / "docs/estimation_study.json").write_text(json.dumps(results, indent=2) + "\n")
    (ROOT / "docs/estimation_study.md").write_text("\n".join(text))
    print("\n".join(text))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
