"""Our simulator against PyElastica on one physical case: a horizontal silicone cantilever
released from straight under gravity, undamped, simulated for 1 s.

Accuracy is the tip error at t = 1 s against a converged reference (our simulator at 640
elements). For each simulator we refine N (same element counts for both) until the tip is within
1 % of L, and report the wall time of that run; also raw steps per second at 50 and 100
elements. PyElastica runs in its own venv (.venv-bench, `make bench-env`) as a subprocess.
"""
from __future__ import annotations

import json
import math
import subprocess
import time
from pathlib import Path

import numpy as np
from soft_arm_model.rod_params import RodParams
from soft_arm_model.stability import max_stable_dt
from soft_arm_sim.stepper import Simulator

from .common import save

ROOT = Path(__file__).resolve().parents[1]
BENCH_PY = ROOT / ".venv-bench" / "bin" / "python"
CASE = {"length": 0.25, "radius": 0.01, "density": 1070.0, "youngs_modulus": 1.0e6, "g": 9.81}
CASE["shear_modulus"] = CASE["youngs_modulus"] / 3.0  # nu = 0.5
T_FINAL, CONTROL_DT = 1.0, 0.005
ELEMENTS = (10, 20, 40, 80, 160, 320)
REFERENCE_ELEMENTS = 640


def ours_params(n_elements: int) -> RodParams:
    return RodParams.physical(n_elements + 1, CASE["length"], CASE["density"], CASE["youngs_modulus"],
                              radius=CASE["radius"], shear_modulus=CASE["shear_modulus"],
                              shear_coefficient=27.0 / 28.0,  # PyElastica's alpha_c, for the same rod
                              gravity=(-CASE["g"], 0.0), name="bench-cantilever")


def run_ours(n_elements: int, t_final: float = T_FINAL):
    sim = Simulator(ours_params(n_elements), CONTROL_DT)
    t0 = time.perf_counter()
    for _ in range(round(t_final / CONTROL_DT)):
        sim.step()
    return {"tip": sim.state.p[-1].tolist(), "wall": time.perf_counter() - t0,
            "steps": sim.substeps * round(t_final / CONTROL_DT), "dt": sim.dt}


def run_elastica(n_elements: int, dt: float, t_final: float = T_FINAL):
    out = subprocess.run([str(BENCH_PY), str(ROOT / "bench" / "elastica_case.py"), "--elements", str(n_elements),
                          "--dt", repr(dt), "--time", repr(t_final), "--params", json.dumps(CASE)],
                         capture_output=True, text=True, timeout=3600)
    if out.returncode != 0:
        raise RuntimeError(out.stderr[-2000:])
    r = json.loads(out.stdout.strip().splitlines()[-1])
    r["dt"] = dt
    return r


def elastica_dt(n_elements: int) -> float:
    """The same safety factor on the same stability limit as ours (0.8 x 2/omega_max)."""
    return 0.8 * max_stable_dt(ours_params(n_elements))


def run(repeats: int = 3) -> None:
    if not BENCH_PY.exists():
        raise SystemExit("bench: PyElastica's venv is missing: run `make bench-env` first")
    ref = run_ours(REFERENCE_ELEMENTS)
    L = CASE["length"]
    rows, chosen = [], {}
    for n in ELEMENTS:
        cases = (("soft_arm", lambda n=n: run_ours(n)), ("PyElastica", lambda n=n: run_elastica(n, elastica_dt(n))))
        for name, fn in cases:
            results = [fn() for _ in range(repeats)]
            walls = sorted(r["wall"] for r in results)
            r = results[0]
            err = math.dist(r["tip"], ref["tip"]) / L if r.get("finite", True) else float("inf")
            row = {"simulator": name, "elements": n, "dt": r["dt"], "steps": r["steps"],
                   "tip_error_pct_L": 100 * err, "wall": {"median": walls[len(walls) // 2], "min": walls[0],
                                                          "max": walls[-1], "n": repeats}}
            rows.append(row)
            print(f"  {name:10s} n={n:4d} dt={r['dt']:.2e} tip error {100 * err:7.3f} % L, "
                  f"wall {walls[len(walls) // 2]:.3f} s", flush=True)
            if err <= 0.01 and name not in chosen:
                chosen[name] = row
    # How PyElastica converges towards the reference (a ratio of 2 per halving is first order).
    pe = [r for r in rows if r["simulator"] == "PyElastica"]
    if len(pe) >= 2:
        e1, e2 = pe[-2]["tip_error_pct_L"], pe[-1]["tip_error_pct_L"]
        print(f"  PyElastica error ratio between its two finest runs: {e1 / e2:.2f} (2 = first order)", flush=True)
    summary = []
    for name in ("soft_arm", "PyElastica"):
        c = chosen.get(name)
        summary.append({"simulator": name, "elements": c["elements"] if c else "-",
                        "tip_error_pct_L": c["tip_error_pct_L"] if c else float("nan"),
                        "wall": c["wall"] if c else float("nan")})
    if all(name in chosen for name in ("soft_arm", "PyElastica")):
        ratio = chosen["PyElastica"]["wall"]["median"] / chosen["soft_arm"]["wall"]["median"]
        for s in summary:
            s["ratio_pyelastica_over_ours"] = ratio
    notes = (f"Case: horizontal cantilever, L = {L} m, r = {CASE['radius']} m, rho = {CASE['density']} kg/m^3, "
             f"E = {CASE['youngs_modulus']:.0e} Pa, G = E/3, shear coefficient 27/28 in both, g = 9.81 m/s^2, released "
             f"straight, undamped, 1 s. Reference: soft_arm at {REFERENCE_ELEMENTS} elements, "
             f"tip {np.round(ref['tip'], 5).tolist()} m. "
             "Both use position/velocity Verlet at 0.8 x the same stability limit. Wall: median (min-max) of "
             f"{repeats} runs; PyElastica after a numba warm-up.")
    save("Simulator vs PyElastica: refinement to 1 % of L", rows, [
        ("simulator", "simulator"), ("elements", "elements"), ("dt", "dt [s]"), ("steps", "steps"),
        ("tip_error_pct_L", "tip error [% L]"), ("wall", "wall for 1 s [s]")], notes=notes)
    save("Simulator vs PyElastica: wall time to simulate 1 s at 1 % of L", summary, [
        ("simulator", "simulator"), ("elements", "elements needed"), ("tip_error_pct_L", "tip error [% L]"),
        ("wall", "wall [s]"), ("ratio_pyelastica_over_ours", "PyElastica / soft_arm")], notes=notes)
    speed = []
    for n in (50, 100):
        dt = elastica_dt(n)
        ours = Simulator(ours_params(n), dt, substeps=1)
        t0 = time.perf_counter()
        for _ in range(2000):
            ours.step()
        ours_rate = 2000 / (time.perf_counter() - t0)
        el = run_elastica(n, dt, 4000 * dt)
        el_rate = el["steps"] / el["wall"]
        speed.append({"elements": n, "soft_arm_steps_per_s": ours_rate, "pyelastica_steps_per_s": el_rate,
                      "ratio": ours_rate / el_rate})
        print(f"  raw steps/s at {n} elements: soft_arm {ours_rate:.0f}, PyElastica {el_rate:.0f}", flush=True)
    save("Simulator vs PyElastica: raw steps per second at equal element counts", speed, [
        ("elements", "elements"), ("soft_arm_steps_per_s", "soft_arm steps/s"),
        ("pyelastica_steps_per_s", "PyElastica steps/s"), ("ratio", "soft_arm / PyElastica")],
        notes="Same dt (0.8 x the stability limit) for both; PyElastica is 3D (twist, two bending planes).")
