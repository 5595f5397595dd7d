"""Tracking error at 10 s against the number of chamber segments and against the pressure bound,
for the paper's target and for the time-varying one. Writes docs/allocation_study.md and
docs/figures/allocation_study.png.   python -m studies.allocation
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from soft_arm_bringup.closed_loop import run_closed_loop  # noqa: E402
from soft_arm_bringup.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"
SEGMENTS = (1, 2, 4, 8, 16, None)        # None: continuous (ideal) m_c
BOUNDS_KPA = (10, 25, 50, 100, 200)      # P_max; P_min = -min(P_max, 90 kPa)
TARGETS = {"paper target": {"type": "static_shape", "curvature": 2.0},
           "0.2 Hz sweep": {"type": "arc_sweep", "u0": 2.0, "u1": 1.0, "frequency": 0.2}}


def run_case(target: dict, n_seg, p_max_kpa: float) -> dict:
    sc = load_scenario(CONFIG / "paper_chambers.yaml")
    sc.sections["target"] = target
    if target["type"] == "arc_sweep":
        sc = load_scenario({**sc.sections, "rod": {**sc.sections["rod"], "gravity": [0.0, 0.0]}})
    if n_seg is None:
        sc.sections.pop("allocation")
    else:
        sc.sections["allocation"].update(n_segments=n_seg, p_max=p_max_kpa * 1e3,
                                         p_min=-min(p_max_kpa, 90.0) * 1e3)
    log = run_closed_loop(sc)
    s = log.summary()
    return {"p_err_10s": s["p_err_final"], "ratio": s["p_err_ratio"], "error": s["error"], "t_end": s["t_final"],
            "alloc_residual_median": float(np.median(log.alloc_residual)) if log.alloc_residual is not None else 0.0,
            "saturated_share": float(log.saturated.astype(bool).mean()) if log.saturated is not None else 0.0}


def _err(r: dict) -> str:
    if r["error"]:
        return f"blew up at t = {r['t_end']:.2f} s ({r['p_err_10s']:.2e} then)"
    return f"{r['p_err_10s']:.3e}"


def main() -> int:
    results = {"segments": {}, "bounds": {}}
    for tname, target in TARGETS.items():
        for n_seg in SEGMENTS:
            r = run_case(target, n_seg, 100.0)
            results["segments"].setdefault(tname, {})[str(n_seg or "continuous")] = r
            print(f"{tname:13s} segments={str(n_seg or 'cont'):5s} ||p~||(10 s) = {r['p_err_10s']:.3e}", flush=True)
        for bound in BOUNDS_KPA:
            r = run_case(target, 8, bound)
            results["bounds"].setdefault(tname, {})[str(bound)] = r
            print(f"{tname:13s} P_max={bound:4d} kPa  ||p~||(10 s) = {r['p_err_10s']:.3e}", flush=True)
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
