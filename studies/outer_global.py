"""Step 11's closed-loop study of the global outer-loop solve (solver: global): paper_damped and
the undamped paper.yaml, the status counts, and where the design equation cannot hold.

    python -m studies.outer_global

Writes docs/outer_global.json and docs/figures/outer_infeasible.png: the nodes and times where a
gain of the global solve sits at its bound (p~_t has the wrong sign, or no grip, for K_v inside
[k_v_min, k_v_max]), over the relative residual of each step.
"""
from __future__ import annotations

import json
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from soft_arm_control.closed_loop import run_closed_loop  # noqa: E402
from soft_arm_sim.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"


def run(name: str, solver: str):
    """(scenario, the row of the table, the closed-loop log) of one run."""
    sc = load_scenario(CONFIG / f"{name}.yaml", {"controller.outer.solver": solver})
    log = run_closed_loop(sc)
    s = log.summary()
    status = log.status[:-1]
    row = {"scenario": name, "solver": solver, "p_err_0": s["p_err_0"], "p_err_10s": s["p_err_final"],
           "ratio": s["p_err_ratio"], "error": log.error, "t_end": float(log.t[-1]),
           "ok": int(np.count_nonzero(status == 0)), "not_converged": int(np.count_nonzero(status == 1)),
           "held": int(np.count_nonzero(status == 2)), "residual_median": s["residual_median"],
           "solve_median_ms": 1e3 * s["solve_time_median"]}
    return sc, row, log


def infeasible_map(log, sc):
    """(t, s, mask): where, in a run with the global solve, a gain sits at its bound. The
    equation can fail only at such nodes (elsewhere a gain absorbs any residual); whether it does
    at a given step is the relative residual of the log."""
    from soft_arm_control.gains import OuterLoopGains

    g = OuterLoopGains()
    at_bound = (log.k_v[:, 1:] <= g.k_v_min * (1 + 1e-6)) | (log.k_v[:, 1:] >= g.k_v_max * (1 - 1e-6))
    s = np.linspace(0, sc.sim.rod.length, sc.sim.rod.n_nodes)[1:]
    return log.t, s, at_bound.any(axis=2)


def main() -> int:
    rows, undamped = [], None
    for name in ("paper_damped", "paper"):
        for solver in ("sweep", "global"):
            sc, row, log = run(name, solver)
            rows.append(row)
            if (name, solver) == ("paper", "global"):
                undamped = (log, sc)
            print(f"[outer_global] {name} {solver}: ||p~||(end) = {row['p_err_10s']:.3e} ({100 * row['ratio']:.3g} %), "
                  f"OK {row['ok']}, NOT_CONVERGED {row['not_converged']}, HELD {row['held']}, "
                  f"solve median {row['solve_median_ms']:.3f} ms{'; ' + row['error'] if row['error'] else ''}",
                  flush=True)
    log = undamped[0]
    t, s, mask = infeasible_map(*undamped)
    fig, ax = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    ax[0].pcolormesh(t, s, mask.T.astype(float), cmap="Greys", shading="nearest", vmin=0, vmax=1)
    ax[0].set_ylabel("s [m] (node)")
    ax[0].set_title("paper.yaml (undamped), global solve: nodes with a gain at its bound (black)", fontsize=9)
    ax[1].semilogy(log.t, np.maximum(log.p_err, 1e-12), label="||p~||_L2")
    ax[1].semilogy(log.t, np.maximum(log.residual_rel, 1e-16), label="relative residual")
    ax[1].set_xlabel("t [s]")
    ax[1].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    out = ROOT / "docs/figures/outer_infeasible.png"
    fig.savefig(out, dpi=110)
    share = float(mask.mean())
    (ROOT / "docs/outer_global.json").write_text(json.dumps({"rows": rows, "infeasible_share_undamped": share},
                                                            indent=2) + "\n")
    print(f"[outer_global] undamped: a gain at its bound in {100 * share:.1f} % of node-steps; figure {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
