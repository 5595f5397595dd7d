"""Benchmark of the physical closed loop (silicone_hanging, N = 51, the sub-steps its simulator
needs): real-time factor in process and through the node graph, at 200 and 50 Hz."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_model.stability import substeps_for

from .common import CONFIG, repeat, save
from .graph import graph_run

SCENARIO = CONFIG / "silicone_hanging.yaml"


def run(repeats: int = 3) -> None:
    rows = []
    for hz, period in ((200, 0.005), (50, 0.02)):
        sc = load_scenario(SCENARIO, {"sim.duration": 10.0, "sim.control_period": period})
        substeps = substeps_for(sc.sim.rod, period, "auto", sc.sim.cfl)

        def rtf(sc=sc):
            t0 = time.perf_counter()
            log = run_closed_loop(sc)
            return log.t[-1] / (time.perf_counter() - t0)
        r = repeat(rtf, repeats)
        rows.append({"case": f"in process, {hz} Hz", "substeps": substeps, "rtf": r})
        print(f"  physical loop in process at {hz} Hz: real-time factor {r['median']:.2f}", flush=True)
        graph = []
        for _ in range(repeats):
            with tempfile.TemporaryDirectory() as d:
                graph.append(graph_run(SCENARIO, {"sim.duration": 10.0, "sim.control_period": period},
                                       Path(d) / "run", probe=False)["rtf"])
        graph.sort()
        rows.append({"case": f"node graph (5 processes, recorder on), {hz} Hz", "substeps": substeps,
                     "rtf": {"median": graph[len(graph) // 2], "min": graph[0], "max": graph[-1], "n": repeats}})
        print(f"  physical loop through the graph at {hz} Hz: real-time factor {graph}", flush=True)
    save("Physical closed loop (silicone_hanging, N = 51, chambers, 30 ms lag)", rows,
         [("case", "case"), ("substeps", "Verlet sub-steps per control period"),
          ("rtf", "real-time factor, median (min-max)")],
         notes=f"{repeats} runs of 10 s of sim time each: the physical law, 8 segments x 2 chambers, viscous and "
               "Kelvin-Voigt damping (docs/physical_control.md).")
