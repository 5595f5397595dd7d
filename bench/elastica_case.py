"""One PyElastica run of the benchmark cantilever (run with the bench venv's python, not ours).

    .venv-bench/bin/python bench/elastica_case.py --elements 40 --dt 1e-4 --time 1.0
Prints JSON: tip position (y, z) at the final time, wall time of the integration (after a
warm-up run that pays for numba's compilation), steps.
"""
import argparse
import json
import time

import numpy as np
from elastica import (
    BaseSystemCollection,
    Constraints,
    CosseratRod,
    Forcing,
    GravityForces,
    OneEndFixedBC,
    PositionVerlet,
)


class Sim(BaseSystemCollection, Constraints, Forcing):
    pass


def build(n, p):
    sim = Sim()
    rod = CosseratRod.straight_rod(n, np.zeros(3), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]),
                                   p["length"], p["radius"], p["density"], youngs_modulus=p["youngs_modulus"],
                                   shear_modulus=p["shear_modulus"])
    sim.append(rod)
    sim.constrain(rod).using(OneEndFixedBC, constrained_position_idx=(0,), constrained_director_idx=(0,))
    sim.add_forcing_to(rod).using(GravityForces, acc_gravity=np.array([0.0, -p["g"], 0.0]))
    sim.finalize()
    return sim, rod


def run(n, dt, t_final, p):
    sim, rod = build(n, p)
    stepper = PositionVerlet()
    steps = round(t_final / dt)
    t = 0.0
    t0 = time.perf_counter()
    for _ in range(steps):
        t = stepper.step(sim, t, dt)
    wall = time.perf_counter() - t0
    tip = rod.position_collection[:, -1]
    return {"tip": [float(tip[1]), float(tip[2])], "wall": wall, "steps": steps,
            "finite": bool(np.all(np.isfinite(rod.position_collection)))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--elements", type=int, required=True)
    ap.add_argument("--dt", type=float, required=True)
    ap.add_argument("--time", type=float, default=1.0)
    ap.add_argument("--params", type=str, required=True, help="JSON: length, radius, density, youngs_modulus, "
                                                             "shear_modulus, g")
    a = ap.parse_args()
    p = json.loads(a.params)
    run(a.elements, a.dt, 20 * a.dt, p)  # warm-up: numba compiles here
    print(json.dumps(run(a.elements, a.dt, a.time, p)))


if __name__ == "__main__":
    main()
