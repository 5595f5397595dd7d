"""Outer-loop solvers on the same recorded states (ours vs the lsqnonlin-style baseline), and
the closed loop's real-time factor in process."""
from __future__ import annotations

import time

import numpy as np
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_control.gains import OuterLoopGains
from soft_arm_control.outer_loop import OuterLoop
from soft_arm_control.outer_loop_baseline import BaselineOuterLoop
from soft_arm_control.targets import TargetSample, build_target

from .common import CONFIG, repeat, save


def recorded_states(n_nodes: int, duration: float = 2.0):
    """States and targets of a closed-loop run of the damped paper scenario at N nodes."""
    sc = load_scenario(CONFIG / "paper_damped.yaml", {"rod.n_nodes": n_nodes, "sim.duration": duration})
    log = run_closed_loop(sc)
    target = build_target(sc.sections["target"], sc.sim.rod)
    samples = [TargetSample(log.p_star[k], log.v_star[k], target(log.t[k]).p_tt) for k in range(len(log.t))]
    return sc.sim.rod, log, samples


def replay(solver, log, samples, every: int = 1):
    times, residuals = [], []
    for k in range(0, len(log.t), every):
        r = solver.solve(log.p[k], log.v[k], samples[k], theta=log.theta[k])
        times.append(r.solve_time)
        residuals.append(r.residual_rel)
    return np.array(times), np.array(residuals)


def solver_rows(nodes=(11, 51, 101)) -> list[dict]:
    rows = []
    for n in nodes:
        params, log, samples = recorded_states(n)
        cases = [("sweep (ours)", OuterLoop(params, OuterLoopGains()), 1),
                 ("global (projected LM from the last point, ours)",
                  OuterLoop(params, OuterLoopGains(), global_solve=True), 1),
                 ("least_squares, max_nfev=30", BaselineOuterLoop(params, OuterLoopGains(), max_nfev=30), 1)]
        if n == 11:
            cases.append(("least_squares, tight (tol 1e-10)", BaselineOuterLoop(params, OuterLoopGains(),
                                                                                 max_nfev=None), 20))
        medians = {}
        for label, solver, every in cases:
            t, r = replay(solver, log, samples, every)
            medians[label] = float(np.median(t))
            rows.append({"N": n, "solver": label, "states": len(t), "median_ms": 1e3 * float(np.median(t)),
                         "p99_ms": 1e3 * float(np.percentile(t, 99)), "residual_median": float(np.median(r)),
                         "residual_p99": float(np.percentile(r, 99))})
            print(f"  outer N={n:3d} {label:34s} median {rows[-1]['median_ms']:8.3f} ms, p99 "
                  f"{rows[-1]['p99_ms']:8.3f} ms, residual median {rows[-1]['residual_median']:.2e}")
        for row in rows[-len(cases):]:
            row["time_ratio_vs_ours"] = medians[row["solver"]] / medians["sweep (ours)"]
            row["time_ratio_vs_baseline"] = medians[row["solver"]] / medians["least_squares, max_nfev=30"]
    return rows


def run(repeats: int = 5) -> None:
    rows = solver_rows()
    save("Outer loop: solve time and residual on the same recorded states", rows, [
        ("N", "N"), ("solver", "solver"), ("states", "states"), ("median_ms", "median [ms]"), ("p99_ms", "p99 [ms]"),
        ("time_ratio_vs_ours", "time / sweep"), ("time_ratio_vs_baseline", "time / baseline"),
        ("residual_median", "residual median [-]"),
        ("residual_p99", "residual p99 [-]")],
        notes="States, targets and warm starts from a 2 s closed-loop run of paper_damped.yaml at N nodes; "
              "every solver replays the same sequence. Residual: design-equation residual relative to its terms.")


def run_inprocess(repeats: int = 5) -> None:
    sc = load_scenario(CONFIG / "paper_damped.yaml")

    def rtf():
        t0 = time.perf_counter()
        log = run_closed_loop(sc)
        return log.t[-1] / (time.perf_counter() - t0)
    r = repeat(rtf, repeats)
    print(f"  closed loop in process (paper setup): real-time factor {r['median']:.1f}")
    save("Closed loop in process (paper setup, N = 11, 10 s)", [{"case": "paper_damped.yaml", "rtf": r}],
         [("case", "scenario"), ("rtf", "real-time factor, median (min-max)")],
         notes=f"Simulator + outer loop + filter + inner loop in one process, {repeats} runs.")


CLOSED_LOOP_COLUMNS = [
    ("N", "N"), ("solver", "solver"), ("p_err_0", "‖p~‖(0)"), ("p_err_10s", "‖p~‖(10 s)"),
    ("error_ratio_vs_ours", "‖p~‖(10 s) / sweep"), ("residual_median", "residual median"),
    ("solve_median_ms", "solve median [ms]"), ("wall_s", "wall for 10 s [s]")]
CLOSED_LOOP_NOTES = ("paper_damped.yaml at N nodes, 10 s, with the shipped safety envelope; baseline = least_squares "
                     "with max_nfev = 30 (the paper's method). Saved after every N: a row missing here had not "
                     "finished. One run each: a start moved by 1e-9 m moves the baseline's value over a 12x range "
                     "(docs/controller.md, studies/outer_global.py). axial also drives the actuator's axial force "
                     "n_c (outer_axial.py): an equation with a second input per element, met in closed form, not "
                     "another solve of the m_c-only one.")


SOLVERS = ("sweep", "global", "least_squares_baseline", "axial")


def closed_loop_rows(nodes=(11, 51, 101), duration: float = 10.0) -> list[dict]:
    """Closed-loop error at 10 s with each solver in the loop (paper_damped at N nodes)."""
    rows = []
    for n in nodes:
        errs = {}
        for solver in SOLVERS:
            sc = load_scenario(CONFIG / "paper_damped.yaml", {"rod.n_nodes": n, "sim.duration": duration})
            sc.sections["controller"]["outer"]["solver"] = solver
            log = run_closed_loop(sc)
            s = log.summary()
            errs[solver] = s["p_err_final"]
            rows.append({"N": n, "solver": solver, "p_err_0": s["p_err_0"], "p_err_10s": s["p_err_final"],
                         "ratio": s["p_err_ratio"], "residual_median": s["residual_median"],
                         "solve_median_ms": 1e3 * s["solve_time_median"], "wall_s": log.wall_time})
            print(f"  closed loop N={n:3d} {solver:24s} ||p~||(10 s) = {s['p_err_final']:.3e}, "
                  f"wall {log.wall_time:.1f} s", flush=True)
        for row in rows[-len(SOLVERS):]:
            row["error_ratio_vs_ours"] = row["p_err_10s"] / errs["sweep"]
        save("Outer loop in the closed loop: error at 10 s, ours vs baseline", rows, CLOSED_LOOP_COLUMNS,
             notes=CLOSED_LOOP_NOTES)
    return rows


def run_closed_loop_comparison(repeats: int = 1) -> None:
    closed_loop_rows()
