"""Tracking error at 10 s against the number of chamber segments and against the pressure bound,
for the paper's target and for the time-varying one: the study file studies/allocation.yaml on
the study runner (soft_arm_study; its table and rows in runs/studies/allocation). Writes
docs/allocation_study.md, .json and docs/figures/allocation_study.png.   python -m studies.allocation
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from soft_arm_study.cli import run_study  # noqa: E402
from soft_arm_study.study_file import load_study  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STUDY = ROOT / "studies/allocation.yaml"
TARGETS = ("paper target", "0.2 Hz sweep")


def _err(r: dict) -> str:
    if r["error"]:
        return f"blew up at t = {r['t_end']:.2f} s ({r['p_err_10s']:.2e} then)"
    return f"{r['p_err_10s']:.3e}"


def _row(r: dict) -> dict:
    ideal = r["variant_2"] == "segments continuous"   # no chambers: no allocation figures
    return {"p_err_10s": r["p_err_final"], "ratio": r["p_err_ratio"], "error": None if r["status"] == "ok" else
            r["error"], "t_end": r["t_final"], "alloc_residual_median": 0.0 if ideal else r["alloc_residual_median"],
            "saturated_share": 0.0 if ideal else r["saturated_share"]}


def main(out: Path = ROOT / "runs/studies/allocation") -> int:
    run_study(load_study(STUDY), out)
    import pyarrow.parquet as pq

    results = {"segments": {}, "bounds": {}}
    for r in pq.read_table(out / "results.parquet").to_pylist():
        kind, _, value = r["variant_2"].partition(" ")
        group = "segments" if kind == "segments" else "bounds"
        results[group].setdefault(r["variant"], {})[value] = _row(r)
    (ROOT / "docs").mkdir(exist_ok=True)
    (ROOT / "docs/allocation_study.json").write_text(json.dumps(results, indent=2) + "\n")
    lines = ["| target | segments | ‖p~‖_L2(10 s) [m^1.5] | relative to t = 0 | allocation residual (median) "
             "| saturated chambers |", "|---|---|---|---|---|---|"]
    for tname, rows in results["segments"].items():
        for k, r in rows.items():
            lines.append(f"| {tname} | {k} | {_err(r)} | {100 * r['ratio']:.3g} % | "
                         f"{r['alloc_residual_median']:.3f} | {100 * r['saturated_share']:.1f} % |")
    lines += ["", "| target | P_max [kPa] (8 segments) | ‖p~‖_L2(10 s) [m^1.5] | relative to t = 0 | "
              "allocation residual (median) | saturated chambers |", "|---|---|---|---|---|---|"]
    for tname, rows in results["bounds"].items():
        for k, r in rows.items():
            lines.append(f"| {tname} | {k} | {_err(r)} | {100 * r['ratio']:.3g} % | "
                         f"{r['alloc_residual_median']:.3f} | {100 * r['saturated_share']:.1f} % |")
    (ROOT / "docs/allocation_study.md").write_text("\n".join(lines) + "\n")
    fig, ax = plt.subplots(1, 2, figsize=(10, 3.8))
    for tname in TARGETS:
        segs = results["segments"][tname]
        xs = [int(k) for k in segs if k != "continuous"]
        ax[0].semilogy(xs, [segs[str(x)]["p_err_10s"] for x in xs], "o-", label=tname)
        ax[0].axhline(segs["continuous"]["p_err_10s"], ls=":", color=ax[0].lines[-1].get_color())
        b = results["bounds"][tname]
        ax[1].semilogy([int(k) for k in b], [v["p_err_10s"] for v in b.values()], "o-", label=tname)
    ax[0].set_xscale("log", base=2)
    ax[0].set_xlabel("segments (dotted: continuous m_c)")
    ax[1].set_xlabel("P_max [kPa] (8 segments)")
    for a in ax:
        a.set_ylabel("||p~||_L2 at 10 s")
        a.grid(alpha=0.3, which="both")
        a.legend(fontsize=8)
    fig.suptitle("Chamber allocation: tracking error at 10 s (paper rod, eta = 0.1 s)")
    fig.tight_layout()
    fig.savefig(ROOT / "docs/figures/allocation_study.png", dpi=110)
    print("wrote docs/allocation_study.md, docs/allocation_study.json, docs/figures/allocation_study.png")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
