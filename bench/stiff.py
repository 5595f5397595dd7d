"""Step 19 item 1, the stiff stepper (sim.integrator: sdirk2) against Verlet: its convergence figure
(docs/figures/stiff_convergence.png: the RMS shape error of both steppers against the sub-step,
on soft_arm_sim.comparison's convergence cases), and per arm the sub-steps, the cost of a control
period and the distance between the two over 10 s of the drive (medians of repeats, one run):
the shipped arms and the stiffest arms of the population (seed 16)."""
from __future__ import annotations

import time
from dataclasses import replace
from pathlib import Path

import numpy as np
from soft_arm_bringup.scenario import load_scenario
from soft_arm_sim.comparison import (
    CONVERGENCE_PERIOD,
    convergence_cases,
    convergence_run,
    rms_shape,
    shapes,
)
from soft_arm_sim.stepper import Simulator

from .common import CONFIG, repeat, save

FIGURE = Path(__file__).resolve().parents[1] / "docs/figures/stiff_convergence.png"
SHIPPED = ("paper_damped", "silicone_hanging", "thick_arm")
POPULATION_ARMS = (5, 3, 9, 0)   # seed 16: Verlet needs 382, 72, 87 and 18 sub-steps
REFERENCE_SUBSTEPS = 256


def convergence_figure() -> dict:
    """Both steppers' RMS shape error / L against h on each convergence case, against sdirk2 at
    REFERENCE_SUBSTEPS; writes FIGURE and returns {case: {stepper: [(h [s], error), ...]}}."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from soft_arm_model.stability import substeps_for

    out = {}
    fig, axes = plt.subplots(1, 3, figsize=(13, 4), sharey=True)
    for ax, (case, (params, _, _)) in zip(axes, convergence_cases().items(), strict=True):
        ref = convergence_run(case, REFERENCE_SUBSTEPS)
        first = substeps_for(params, CONVERGENCE_PERIOD, "auto")
        runs = {"sdirk2": [1, 2, 4, 8, 16, 32], "verlet": [first * 2**k for k in range(4)]}
        out[case] = {}
        for stepper, counts in runs.items():
            pts = [(CONVERGENCE_PERIOD / n, rms_shape(convergence_run(case, n, stepper), ref, params.length))
                   for n in counts]
            out[case][stepper] = pts
            h, e = np.array(pts).T
            ax.loglog(h * 1e3, e, "o-", label=stepper)
        h = np.array([CONVERGENCE_PERIOD / 32, CONVERGENCE_PERIOD / 2]) * 1e3
        anchor = out[case]["sdirk2"][-1][1]
        ax.loglog(h, anchor * (h / h[0]) ** 2, "k--", lw=0.8, label="slope 2")
        ax.loglog(h, anchor * (h / h[0]), "k:", lw=0.8, label="slope 1")
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("sub-step h [ms]")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].set_ylabel("RMS over 1 s of ||p - p_ref||_L2 / sqrt(L), over L")
    axes[0].legend(fontsize=8)
    fig.suptitle(f"Stepper error against the sub-step (control period {CONVERGENCE_PERIOD * 1e3:g} ms; reference: "
                 f"sdirk2 at h = {CONVERGENCE_PERIOD / REFERENCE_SUBSTEPS * 1e6:.0f} us)", fontsize=10)
    fig.tight_layout()
    FIGURE.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(FIGURE, dpi=110)
    plt.close(fig)
    return out


def _scenarios():
    from soft_arm_study.population import draw_arm

    for name in SHIPPED:
        yield name, load_scenario(CONFIG / f"{name}.yaml")
    for i in POPULATION_ARMS:
        arm = draw_arm(16, i)
        yield f"population seed 16 arm {i} ({arm.rate} Hz, E {arm.youngs_modulus / 1e6:.2f} MPa)", \
            load_scenario(arm.scenario("static"))


def per_period_us(sc, integrator: str, steps: int) -> tuple[float, Simulator, np.ndarray]:
    """[us] a control period of the drive (the simulator alone), the simulator and its shapes."""
    sim = Simulator.from_config(replace(sc.sim, integrator=integrator), sc.initial)
    t0 = time.perf_counter()
    p = shapes(sim, steps, frequency=0.5)
    return (time.perf_counter() - t0) / steps * 1e6, sim, p


def closed_loop_rows() -> list[dict]:
    """The shipped scenarios' in-process closed loop with either stepper: the error at the end and
    the RMS shape difference (deterministic)."""
    from soft_arm_bringup.closed_loop import run_closed_loop

    rows = []
    for name in SHIPPED:
        logs = {i: run_closed_loop(load_scenario(CONFIG / f"{name}.yaml", {"sim": {"integrator": i}}))
                for i in ("verlet", "sdirk2")}
        a, b = logs["verlet"], logs["sdirk2"]
        rows.append({"case": f"{name}, closed loop in process, {a.t[-1]:g} s",
                     "verlet": 100 * a.p_err[-1] / a.p_err[0], "sdirk2": 100 * b.p_err[-1] / b.p_err[0],
                     "diff": 100 * rms_shape(b.p, a.p, float(a.weights.sum()))})
    return rows


def program_rows(arms: int = 12) -> list[dict]:
    """The population's 1 Hz pressure-program targets (seed 16, the first `arms`), the arm's own
    response with either stepper: their RMS shape difference."""
    from soft_arm_control.targets import Target
    from soft_arm_study.population import draw_arm

    diffs = []
    for i in range(arms):
        arm = draw_arm(16, i)
        sc = load_scenario(arm.scenario("program_1"))
        p = {integrator: Target.from_scenario(replace(sc, sim=replace(sc.sim, integrator=integrator))).p
             for integrator in ("verlet", "sdirk2")}
        diffs.append(100 * rms_shape(p["sdirk2"], p["verlet"], arm.length))
    return [{"case": f"the 1 Hz pressure programs of arms 0-{arms - 1} of seed 16 (the target, 10 s), median "
                     f"(max)", "diff": {"median": float(np.median(diffs)), "min": min(diffs), "max": max(diffs),
                                        "n": arms}}]


def run(repeats: int = 5) -> None:
    loops, programs = closed_loop_rows(), program_rows()
    for r in loops + programs:
        print(f"  {r['case']}: {r}", flush=True)
    save("Stiff stepper (Step 19) in the closed loop and on the population's programs", loops + programs,
         [("case", "case"), ("verlet", "||p~||/||p~||(0) at the end, Verlet [%]"),
          ("sdirk2", "the same, sdirk2 [%]"), ("diff", "RMS shape difference [% of L]")],
         notes="Each stepper at its auto sub-steps; the closed loop's error is the scenario's own (its target and "
               "law); the programs' difference is between the two targets, each the arm's response.")
    conv = convergence_figure()
    rows = []
    for label, sc in _scenarios():
        steps = round(10.0 / sc.sim.control_period)
        kept = {}
        cost = {}
        for integrator in ("verlet", "sdirk2"):
            def once(i=integrator, sc=sc, steps=steps, kept=kept):
                us, sim, p = per_period_us(sc, i, steps)
                kept[i] = (sim, p)
                return us
            cost[integrator] = repeat(once, repeats)
        (sv, pv), (si, pi) = kept["verlet"], kept["sdirk2"]
        rows.append({"case": label, "verlet_substeps": sv.substeps, "sdirk2_substeps": si.substeps,
                     "verlet_us": cost["verlet"], "sdirk2_us": cost["sdirk2"],
                     "speedup": cost["verlet"]["median"] / cost["sdirk2"]["median"],
                     "diff": 100 * rms_shape(pi, pv, sc.sim.rod.length),
                     "newton": si.newton_iterations / (2 * steps * si.substeps)})
        r = rows[-1]
        print(f"  {label}: Verlet x{r['verlet_substeps']} {r['verlet_us']['median']:.0f} us, sdirk2 "
              f"x{r['sdirk2_substeps']} {r['sdirk2_us']['median']:.0f} us a period ({r['speedup']:.2f}x); "
              f"RMS shape difference {r['diff']:.4f} % of L", flush=True)
    orders = []
    for case, by in conv.items():
        (h1, e1), (h2, e2) = by["sdirk2"][-2:]
        (g1, f1), (g2, f2) = by["verlet"][-2:]
        implicit_order, explicit_order = np.log(e1 / e2) / np.log(h1 / h2), np.log(f1 / f2) / np.log(g1 / g2)
        orders.append(f"{case}: sdirk2 {implicit_order:.2f}, Verlet {explicit_order:.2f}")
    save("Stiff stepper (Step 19): sdirk2 against Verlet", rows,
         [("case", "arm"), ("verlet_substeps", "Verlet sub-steps"), ("sdirk2_substeps", "sdirk2 sub-steps"),
          ("verlet_us", "Verlet, us a period"), ("sdirk2_us", "sdirk2, us a period"),
          ("speedup", "speed-up"), ("diff", "RMS shape difference [% of L]"),
          ("newton", "Newton iterations a stage")],
         notes="10 s of soft_arm_sim.comparison.drive (a quarter-circle moment and a 3 % stretch, stepped on at "
               "0.1 s, then a 0.5 Hz sine), the simulator alone, each arm's own actuator and control period, "
               "auto sub-steps for both; the shape difference is sdirk2's from Verlet's at its own auto step "
               "(on the paper rod most of it is Verlet's: its own auto step is 0.24 % of L from its converged "
               "answer, velocity Verlet being first order in the damping force). Observed orders at the finest "
               "pair of docs/figures/stiff_convergence.png: " + "; ".join(orders) + ".")
