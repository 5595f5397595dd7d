"""Step 11's closed-loop study of the global outer-loop solve (solver: global): paper_damped and
the undamped paper.yaml, the status counts, and where the design equation cannot hold.

    python -m studies.outer_global [--seeds 8]

Writes docs/outer_global.json, docs/figures/outer_closed_loop.png (item 4: ||p~|| of paper_damped
with each solver, and the spread of ||p~||(10 s) over runs whose start moves by 1e-9 m; the late
transient as one damped mode, against the material damping, K_p and the rod's stiffnesses, in the
JSON) and docs/figures/outer_infeasible.png (item 5: the nodes and times of paper.yaml where the
design equation is not met by the global solve, and the sign of the unmet part's power r . p~_t;
below it ||p~|| with the shipped loop, a perfect inner loop and pure feedforward, and with the
axial solve, which meets the equation at every step with the actuator's n_c, with and without a
perfect inner loop). Every table has a row for solver axial (outer_axial.py).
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
from soft_arm_control.controller import controller_settings  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"


SOLVERS = ("sweep", "global", "least_squares_baseline", "axial")   # axial: with the actuator's n_c too
# Step 11's global solve, which these figures describe: from the sweep's answer every step. Since
# Step 19 the default start is the previous step's point (global_start: previous; its closed-loop
# figures are in docs/controller.md and test_global_solve.py).
STEP11 = {"controller.outer.global_start": "sweep"}


def run(name: str, solver: str):
    """(scenario, the row of the table, the closed-loop log) of one run."""
    sc = load_scenario(CONFIG / f"{name}.yaml", {**STEP11, "controller.outer.solver": solver})
    log = run_closed_loop(sc)
    s = log.summary()
    status = log.status[:-1]
    row = {"scenario": name, "solver": solver, "p_err_0": s["p_err_0"], "p_err_10s": s["p_err_final"],
           "ratio": s["p_err_ratio"], "error": log.error, "t_end": float(log.t[-1]),
           "ok": int(np.count_nonzero(status == 0)), "not_converged": int(np.count_nonzero(status == 1)),
           "held": int(np.count_nonzero(status == 2)), "residual_median": s["residual_median"],
           "solve_median_ms": 1e3 * s["solve_time_median"]}
    return sc, row, log


def run_variant(sc, mode: str, duration: float = 10.0) -> dict:
    """One closed loop of paper.yaml with the scenario's outer-loop solve (global, or axial), for the
    undamped diagnostics of Step 11:

    - "global": as shipped; logs per node the residual r (N, 2) and p~_t of every step;
    - "perfect_inner": theta := theta*, omega := theta*_t before every step (a perfect inner loop);
    - "feedforward": theta* held at the target shape's own theta (no outer loop).
    """
    from soft_arm_control.controller import Controller, OuterCommand
    from soft_arm_control.targets import Target
    from soft_arm_model.statics import solve_static
    from soft_arm_sim.stepper import BlowUpError, Simulator

    cfg, params = sc.sim, sc.sim.rod
    dt = cfg.control_period
    sim = Simulator.from_scenario(sc)
    target = Target.from_scenario(sc)
    ctl = Controller.from_scenario(sc)
    curvature = (sc.sections.get("target") or {}).get("curvature", 2.0)
    theta_target = solve_static(params, m_c=np.full(params.n_nodes - 1, params.k2 * curvature)).theta
    zero = np.zeros_like(theta_target)
    weights = sim.rod.grid.node_weights
    t_log, p_err, res, pt, kv, scale = [], [], [], [], [], []
    error = None
    for k in range(round(duration / dt) + 1):
        st, tg = sim.state, target(k * dt)
        t_log.append(k * dt)
        p_err.append(float(np.sqrt(weights @ ((st.p - tg.p) ** 2).sum(axis=1))))
        if mode == "feedforward":
            cmd = OuterCommand(None, theta_target, zero, zero)
        else:
            cmd = ctl.outer.step(st, tg)
            res.append(cmd.result.residual.copy())
            pt.append(st.v - tg.p_t)
            kv.append(cmd.result.k_v.copy())
            scale.append(cmd.result.residual_abs / max(cmd.result.residual_rel, 1e-300))
        if mode == "perfect_inner":
            st.theta[:], st.omega[:] = cmd.theta_star, cmd.theta_star_t
            sim.state_modified()   # the cached accelerations belong to the old theta
        act = ctl.inner.step(st, cmd)
        try:
            sim.step(act.m_c, act.n_c)
        except BlowUpError as e:
            error = str(e)
            break
    out = {"t": np.array(t_log), "p_err": np.array(p_err), "error": error}
    if res:
        out.update(residual=np.array(res), p_t=np.array(pt), k_v=np.array(kv), term_scale=np.array(scale),
                   length=params.length)
    return out


def discontinuity(sc, run: dict, size: float = 1e-6, every: int = 100, seed: int = 0) -> dict:
    """How far theta* moves when the measured velocity moves by `size` [m/s] with a random sign
    pattern (the independent implementation's test), on the states of `run`'s times."""
    from soft_arm_control.controller import Controller, controller_settings
    from soft_arm_control.outer_loop import OuterLoop
    from soft_arm_control.targets import Target
    from soft_arm_sim.stepper import Simulator

    params, dt = sc.sim.rod, sc.sim.control_period
    settings = controller_settings(sc.sections.get("controller"))
    sim = Simulator.from_scenario(sc)
    target = Target.from_scenario(sc)
    ctl = Controller.from_scenario(sc)
    rng = np.random.default_rng(seed)
    jumps, vel = [], []
    for k in range(len(run["t"]) - 1):
        st, tg = sim.state, target(k * dt)
        cmd = ctl.outer.step(st, tg)
        if k % every == 0 and k > 0:
            probe = OuterLoop(params, settings.outer, global_solve=True, global_start="sweep")
            probe.theta_prev = ctl.outer.solver.theta_prev
            ref = probe.solve(st.p, st.v, tg).theta_star
            probe.theta_prev = ctl.outer.solver.theta_prev
            moved = probe.solve(st.p, st.v + size * rng.choice([-1.0, 1.0], size=st.v.shape), tg).theta_star
            jumps.append(float(np.abs(moved - ref).max()))
            vel.append(float(np.abs(st.v - tg.p_t).max()))
        sim.step(ctl.inner.step(st, cmd).m_c)
    j = np.array(jumps)
    return {"size": size, "states": len(j), "median_rad": float(np.median(j)), "max_rad": float(j.max()),
            "share_over_1e-3_rad": float(np.mean(j > 1e-3)), "median_gain_rad_per_m_s": float(np.median(j) / size)}


def energy_sign(run: dict, rel: float = 1e-6) -> dict:
    """At the global solve's points, the sign of r_j,c p~_t,j,c where the equation is not met:
    |r_j,c| above rel (the outer loop's tolerance) of the step's term scale (the sum of the L2 norms
    of the equation's terms, outer_loop.residual_norms) over sqrt(l). With the sweep's sign (r = right-hand side
    minus left-hand side, outer_loop.py) the closed loop is p~_tt = ... - K_v p~_t - r, so the part
    not achieved feeds the error's energy at the rate -r . p~_t: energy in where r p~_t < 0."""
    r, pt = run["residual"], run["p_t"]
    scale = run["term_scale"][:, None, None] / np.sqrt(run["length"])
    left = np.abs(r) > rel * scale
    left[:, 0] = False
    prod = (r * pt)[left]
    return {"entries_not_met": int(left.sum()), "energy_in": int(np.count_nonzero(prod < 0)),
            "energy_out": int(np.count_nonzero(prod > 0)), "mask": left}


def decay(t: np.ndarray, p_err: np.ndarray, t0: float = 2.0) -> dict:
    """The late transient of ||p~||(t) as one damped mode: its local maxima after t0 [s] fitted by
    log ||p~|| = c - rate t (rate [1/s]), and the mode's angular frequency [rad/s] from their
    spacing (the norm peaks twice per period)."""
    e = p_err
    i = np.flatnonzero((e[1:-1] > e[:-2]) & (e[1:-1] >= e[2:])) + 1
    i = i[t[i] >= t0]
    slope = np.polyfit(t[i], np.log(e[i]), 1)[0]
    return {"rate": float(-slope), "omega": float(np.pi / np.mean(np.diff(t[i]))), "peaks": int(i.size)}


def late_mode(solvers=("sweep", "global"), etas=(0.05, 0.1, 0.2), k_ps=(4.0, 9.0)) -> list[dict]:
    """What sets the late decay of paper_damped: the fitted mode (decay) against the Kelvin-Voigt
    time eta [s] and the gain K_p [1/s^2], next to eta omega^2 / 2 [1/s], the decay that material
    damping alone gives a mode of angular frequency omega (a rod mode's strain rate is omega times
    its strain)."""
    rows = []
    for solver in solvers:
        for eta in etas:
            for k_p in k_ps:
                sc = load_scenario(CONFIG / "paper_damped.yaml", {**STEP11, "controller.outer.solver": solver,
                                                                  "rod.kelvin_voigt": eta, "controller.outer.k_p": k_p})
                log = run_closed_loop(sc)
                d = decay(log.t, log.p_err)
                rows.append({"solver": solver, "kelvin_voigt": eta, "k_p": k_p, **d,
                             "material_rate": eta * d["omega"] ** 2 / 2, "p_err_10s": float(log.p_err[-1])})
                print(f"[outer_global] late mode {solver} eta {eta} K_p {k_p}: {d['omega']:.2f} rad/s decaying at "
                      f"{d['rate']:.2f} 1/s (eta omega^2/2 = {rows[-1]['material_rate']:.2f} 1/s)", flush=True)
    return rows


def axial_mode(solver: str = "sweep", k3s=((1.0, 1.5), (2.0, 1.5), (1.0, 3.0))) -> list[dict]:
    """Which rod mode the late error of paper_damped is: for the shipped stiffnesses (k3 = [shear,
    axial]), the shear one doubled and the axial one doubled, the fitted mode (decay) next to the
    first axial and shear frequencies of the clamped-free rod, (pi / 2l) sqrt(K_1 / rho_sigma)
    [rad/s], and the L2 norms over s of p~ along the target's tangent and across it after 5 s
    (their RMS over time) [m^1.5]. An internal moment m_c cannot stretch the rod, so an axial
    mode is left to the material damping."""
    from soft_arm_control.metrics import l2

    rows = []
    for k3 in k3s:
        sc = load_scenario(CONFIG / "paper_damped.yaml", {**STEP11, "controller.outer.solver": solver,
                                                            "rod.k3": list(k3)})
        rod = sc.sim.rod
        log = run_closed_loop(sc)
        tangent = np.diff(log.p_star, axis=1)
        tangent /= np.linalg.norm(tangent, axis=2, keepdims=True)
        tangent = np.concatenate([tangent[:, :1], tangent], axis=1)   # node j: the element before it (0: after)
        p_tilde = log.p - log.p_star
        along = np.sum(p_tilde * tangent, axis=2, keepdims=True) * tangent
        late = log.t >= 5.0
        rms = {name: float(np.sqrt(np.mean(l2(log.weights, x[late]) ** 2)))
               for name, x in (("along", along), ("across", p_tilde - along))}
        k1 = np.asarray(rod.k1, dtype=float)
        first = np.pi / (2 * rod.length) * np.sqrt(k1 / rod.rho_sigma)
        rows.append({"solver": solver, "k3": list(k3), **decay(log.t, log.p_err), "axial_omega": float(first[1]),
                     "shear_omega": float(first[0]), "late_rms_along": rms["along"], "late_rms_across": rms["across"]})
        r = rows[-1]
        print(f"[outer_global] late mode, k3 = {list(k3)}: {r['omega']:.2f} rad/s decaying at {r['rate']:.2f} 1/s; "
              f"first axial mode {r['axial_omega']:.2f} rad/s, shear {r['shear_omega']:.2f} rad/s; p~ after 5 s "
              f"along the rod {r['late_rms_along']:.2e}, across {r['late_rms_across']:.2e}", flush=True)
    return rows


GAIN_CHANGES = ({}, {"controller.outer.k_q": 0.5}, {"controller.outer.k_q": 2.0}, {"controller.outer.k_v_ref": 8.0},
                {"controller.inner.k_theta": 9.0}, {"controller.inner.k_w": 4.0}, {"controller.inner.k_u": 1.0},
                {"controller.filter.bandwidth": 20.0}, {"controller.inner.midpoint": False},
                {"rod.gravity": [0.0, 0.0]})


def gain_changes(solver: str = "sweep") -> list[dict]:
    """The late mode (decay) of paper_damped when one controller setting (or gravity) changes at a
    time: a mode the law reaches would move with its gains."""
    rows = []
    for change in GAIN_CHANGES:
        log = run_closed_loop(load_scenario(CONFIG / "paper_damped.yaml", {**STEP11, "controller.outer.solver": solver,
                                                                           **change}))
        rows.append({"solver": solver, "change": change, **decay(log.t, log.p_err),
                     "p_err_10s": float(log.p_err[-1])})
        print(f"[outer_global] late mode with {change or 'the shipped settings'}: {rows[-1]['omega']:.2f} rad/s "
              f"decaying at {rows[-1]['rate']:.2f} 1/s", flush=True)
    return rows


def sensitivity(seeds: int, size: float = 1e-9) -> dict:
    """||p~||(10 s) of paper_damped when the initial node positions move by `size` [m] (Gaussian,
    per component, seeds 0..seeds-1, the base fixed): how much of each solver's point value is
    the phase of its history rather than the solve."""
    out = {}
    for solver in SOLVERS:
        sc = load_scenario(CONFIG / "paper_damped.yaml", {**STEP11, "controller.outer.solver": solver})
        n = sc.sim.rod.n_nodes
        finals, last_max, last_mean = [], [], []
        for seed in range(seeds):
            offset = np.zeros((n, 2))
            offset[1:] = size * np.random.default_rng(seed).standard_normal((n - 1, 2))
            log = run_closed_loop(sc, initial_offset=offset)
            last = log.t >= log.t[-1] - 1.0
            finals.append(float(log.p_err[-1]))
            last_max.append(float(log.p_err[last].max()))
            last_mean.append(float(log.p_err[last].mean()))
            print(f"[outer_global] sensitivity {solver} seed {seed}: ||p~||(10 s) = {finals[-1]:.3e}", flush=True)
        out[solver] = {"size_m": size, "seeds": seeds, "p_err_10s": finals, "last_1s_max": last_max,
                       "last_1s_mean": last_mean, "median_10s": float(np.median(finals)),
                       "min_10s": float(np.min(finals)), "max_10s": float(np.max(finals)),
                       "median_last_1s_mean": float(np.median(last_mean))}
    return out


def main(argv=None) -> int:
    import argparse

    ap = argparse.ArgumentParser(prog="python -m studies.outer_global", description=__doc__.split("\n\n")[0])
    ap.add_argument("--seeds", type=int, default=8, help="perturbed runs per solver for the sensitivity of "
                    "||p~||(10 s) (0: none; the baseline takes about a minute per run)")
    args = ap.parse_args(argv)
    if args.seeds < 0:
        ap.error(f"--seeds {args.seeds}: must be >= 0")
    rows, logs = [], {}
    for name in ("paper_damped", "paper"):
        for solver in ("sweep", "global") + (("least_squares_baseline",) if name == "paper_damped" else ()) + (
                "axial",):
            sc, row, log = run(name, solver)
            last = log.t >= log.t[-1] - 1.0
            row["p_err_last_1s_max"], row["p_err_last_1s_mean"] = float(log.p_err[last].max()), float(
                log.p_err[last].mean())
            if log.error is None:
                late = log.t >= 5.0
                row["late_decay"] = decay(log.t, log.p_err)
                k_v_ref = np.asarray(controller_settings(sc.sections.get("controller")).outer.k_v_ref)
                row["k_v_below_1pc_late"] = float(np.mean(log.k_v[late][:, 1:] < 0.01 * k_v_ref))
                print(f"[outer_global] {name} {solver}: after 2 s one mode of {row['late_decay']['omega']:.2f} "
                      f"rad/s decaying at {row['late_decay']['rate']:.2f} 1/s; after 5 s K_v below 1 % of "
                      f"k_v_ref in {100 * row['k_v_below_1pc_late']:.0f} % of the node-components", flush=True)
            rows.append(row)
            logs[name, solver] = log
            print(f"[outer_global] {name} {solver}: ||p~||(end) = {row['p_err_10s']:.3e} ({100 * row['ratio']:.3g} %), "
                  f"last second max {row['p_err_last_1s_max']:.3e} mean {row['p_err_last_1s_mean']:.3e}, "
                  f"OK {row['ok']}, NOT_CONVERGED {row['not_converged']}, HELD {row['held']}, "
                  f"solve median {row['solve_median_ms']:.3f} ms{'; ' + row['error'] if row['error'] else ''}",
                  flush=True)
    modes = late_mode()
    axial = axial_mode()
    gains = gain_changes()
    spread = sensitivity(args.seeds) if args.seeds else {}
    solvers = SOLVERS
    fig, axes = plt.subplots(1, 2 if spread else 1, figsize=(9.6 if spread else 6.4, 3.4), squeeze=False,
                             gridspec_kw={"width_ratios": [2, 1]} if spread else None)
    ax = axes[0, 0]
    for solver in solvers:
        log = logs["paper_damped", solver]
        ax.semilogy(log.t, log.p_err, lw=0.9, label=solver)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("||p~||_L2 [m^1.5]")
    ax.set_title("paper_damped: closed loop with each outer-loop solver", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if spread:
        ax = axes[0, 1]
        for i, solver in enumerate(solvers):
            v = spread[solver]["p_err_10s"]
            ax.semilogy(np.full(len(v), i) + np.linspace(-0.15, 0.15, len(v)), v, "o", ms=3, color=f"C{i}")
            ax.semilogy([i - 0.25, i + 0.25], [spread[solver]["median_10s"]] * 2, "-", color=f"C{i}", lw=2)
            ax.semilogy([i], [logs["paper_damped", solver].p_err[-1]], "x", color="k", ms=7)
        ax.set_xticks(range(len(solvers)), ["sweep", "global", "baseline", "axial\n(+ n_c)"], fontsize=8)
        ax.set_xlim(-0.6, len(solvers) - 0.4)
        ax.set_ylabel("||p~||(10 s)")
        ax.set_title(f"start moved by {spread['global']['size_m']:.0e} m: {args.seeds} runs each\n"
                     "(bar: median, x: unperturbed)", fontsize=8)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(ROOT / "docs/figures/outer_closed_loop.png", dpi=110)

    sc = load_scenario(CONFIG / "paper.yaml", {**STEP11, "controller.outer.solver": "global"})
    shipped = run_variant(sc, "global")
    diag = {mode: run_variant(sc, mode) for mode in ("perfect_inner", "feedforward")}
    # With n_c (solver axial) the equation holds at every step: what is left is the inner loop's.
    sc_axial = load_scenario(CONFIG / "paper.yaml", {**STEP11, "controller.outer.solver": "axial"})
    diag["axial"], diag["axial_perfect_inner"] = (run_variant(sc_axial, mode) for mode in ("global", "perfect_inner"))
    sign = energy_sign(shipped)
    jump = discontinuity(sc, shipped)
    summary = {}
    for mode, r in (("global", shipped), *diag.items()):
        summary[mode] = {"p_err_0": float(r["p_err"][0]), "p_err_peak": float(r["p_err"].max()),
                         "p_err_end": float(r["p_err"][-1]), "t_end": float(r["t"][-1]), "error": r["error"],
                         "p_err_max_last_5s": float(r["p_err"][r["t"] >= r["t"][-1] - 5.0].max())}
        m = summary[mode]
        print(f"[outer_global] undamped {mode}: ||p~|| {m['p_err_0']:.3e} -> peak {m['p_err_peak']:.3e}, max over "
              f"the last 5 s {m['p_err_max_last_5s']:.3e}, end {m['p_err_end']:.3e} at {m['t_end']:.2f} s"
              f"{'; ' + r['error'] if r['error'] else ''}", flush=True)
    print(f"[outer_global] undamped: equation not met in {sign['entries_not_met']} node-components: energy in "
          f"{sign['energy_in']}, out {sign['energy_out']}", flush=True)
    print(f"[outer_global] undamped: a {jump['size']:.0e} m/s random-sign velocity change moves theta* by median "
          f"{jump['median_rad']:.3e} rad, max {jump['max_rad']:.3e} rad over {jump['states']} states", flush=True)

    mask = sign["mask"]
    r, pt = shipped["residual"], shipped["p_t"]
    code = np.zeros(mask.shape[:2])
    code[(mask & (r * pt < 0)).any(axis=2)] = 1.0          # energy in (either component)
    code[(mask & (r * pt > 0)).any(axis=2) & (code == 0)] = -1.0
    s = np.linspace(0, sc.sim.rod.length, sc.sim.rod.n_nodes)
    t = shipped["t"][: len(code)]
    fig, ax = plt.subplots(2, 1, figsize=(6.4, 5.2), sharex=True)
    ax[0].pcolormesh(t, s[1:], code[:, 1:].T, cmap="bwr", shading="nearest", vmin=-1, vmax=1)
    ax[0].set_ylabel("s [m] (node)")
    ax[0].set_title("paper.yaml (undamped), global solve: where the design equation cannot hold\n"
                    "red: the unmet part feeds energy in (r p~_t < 0), blue: out, white: met", fontsize=8)
    ax[1].semilogy(shipped["t"], shipped["p_err"], label="||p~||, global solve")
    ax[1].semilogy(diag["perfect_inner"]["t"], diag["perfect_inner"]["p_err"], label="theta := theta* (perfect inner)")
    ax[1].semilogy(diag["feedforward"]["t"], diag["feedforward"]["p_err"], label="theta* = target theta")
    ax[1].semilogy(diag["axial"]["t"], diag["axial"]["p_err"], "--", label="axial (+ n_c): equation met every step")
    ax[1].semilogy(diag["axial_perfect_inner"]["t"], diag["axial_perfect_inner"]["p_err"], "--",
                   label="axial, perfect inner")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("||p~||_L2")
    ax[1].legend(fontsize=7)
    for a in ax:
        a.grid(alpha=0.3)
    fig.tight_layout()
    out = ROOT / "docs/figures/outer_infeasible.png"
    fig.savefig(out, dpi=110)
    share = float(mask[:, 1:].any(axis=2).mean())
    (ROOT / "docs/outer_global.json").write_text(json.dumps(
        {"rows": rows, "late_mode": modes, "axial_mode": axial, "gain_changes": gains,
         "sensitivity": spread, "undamped": summary,
         "infeasible_share_undamped": share, "energy_sign": {k: v for k, v in sign.items() if k != "mask"},
         "discontinuity": jump}, indent=2) + "\n")
    print(f"[outer_global] undamped: equation not met in {100 * share:.1f} % of node-steps; figure {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
