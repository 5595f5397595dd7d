"""Simulator core throughput: control steps per second and real-time factor (200 Hz control)."""
from __future__ import annotations

from soft_arm_model.rod_params import RodParams
from soft_arm_sim.stepper import Simulator

from .common import repeat, save, timed

CONTROL_DT = 0.005


def cases():
    for n in (11, 51, 101, 201):
        yield "paper", RodParams.paper(n_nodes=n)
        yield "silicone E=1 MPa", RodParams.silicone(n, gravity=(0.0, 9.81))


def _advance(sim, n):
    for _ in range(n):
        sim.step()


def run(repeats: int = 5, seconds: float = 0.4) -> list[dict]:
    rows = []
    for label, params in cases():
        sim = Simulator(params, CONTROL_DT)
        for _ in range(10):
            sim.step()
        probe = timed(_advance, sim, 5) / 5
        n_steps = max(5, int(seconds / probe))

        def rate(sim=sim, n_steps=n_steps):
            return n_steps / timed(_advance, sim, n_steps)
        r = repeat(rate, repeats)
        rows.append({"case": label, "N": params.n_nodes, "substeps": sim.substeps,
                     "dt_limit": sim.dt_limit, "steps_per_s": r,
                     "substeps_per_s": r["median"] * sim.substeps,
                     "rtf": {k: (v * CONTROL_DT if k != "n" else v) for k, v in r.items()}})
        print(f"  sim {label:18s} N={params.n_nodes:3d}: {r['median']:9.1f} control steps/s, "
              f"RTF {r['median'] * CONTROL_DT:7.2f}, {sim.substeps} substeps")
    save("Simulator core (in-process, 200 Hz control period)", rows, [
        ("case", "case"), ("N", "N"), ("substeps", "substeps / 5 ms"), ("dt_limit", "stability limit [s]"),
        ("steps_per_s", "control steps/s, median (min-max)"), ("substeps_per_s", "substeps/s"),
        ("rtf", "real-time factor"),
    ], notes=f"Median over {repeats} runs of about {seconds} s each; spread is min-max.")
    return rows
