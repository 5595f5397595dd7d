"""The closed loop's per-step profile (Step 19 item 3): what each stage of one control step costs,
in microseconds, in process (closed_loop.run_closed_loop's `stages`: the target's sample, the
estimator (when on), the controller (outer and inner stages, the allocation with chambers), the
log, the simulator's period with its valves and the safety envelope), over the steps of one run
after start-up, and the outer loop's own solve time (the log's); medians of repeats, the cases
alternated within each repeat so that the machine's drift falls on all of them alike.
silicone_tracking runs the physical law's default design, whose feedforward scales are estimated
online (controller.physical.adapt); its row with the estimate off gives the estimate's cost."""
from __future__ import annotations

import statistics

import numpy as np
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario

from .common import CONFIG, save

# case: (scenario, sim duration [s], overrides)
SCENARIOS = {"paper_damped": ("paper_damped", 10.0, {}), "silicone_hanging": ("silicone_hanging", 4.0, {}),
             "silicone_tracking": ("silicone_tracking", 4.0, {}),
             "silicone_tracking, adapt off": ("silicone_tracking", 4.0, {"controller.physical.adapt": 0.0})}
STAGES = ("target", "estimator", "controller", "log", "simulator")


def profile_once(name: str, duration: float, overrides: dict) -> dict:
    """{stage: us per control step} of one run, with 'of which the outer solve' and 'whole step'."""
    sc = load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": duration, **overrides})
    run_closed_loop(sc, duration=2 * sc.sim.control_period)   # compiled kernels, caches
    stages: dict = {}
    log = run_closed_loop(sc, stages=stages)
    steps = len(log.t)
    out = {s: 1e6 * stages.get(s, 0.0) / steps for s in STAGES}
    out["  of which the outer solve"] = 1e6 * float(np.mean(log.solve_time))
    out["whole step"] = 1e6 * log.wall_time / steps
    return out


def run(repeats: int = 5) -> None:
    rows = []
    by_case = {case: [] for case in SCENARIOS}
    for _ in range(max(3, repeats // 2)):
        for case, spec in SCENARIOS.items():
            by_case[case].append(profile_once(*spec))
    for name, runs in by_case.items():
        for stage in runs[0]:
            values = [r[stage] for r in runs]
            rows.append({"case": name, "stage": stage, "us": {"median": statistics.median(values), "min": min(values),
                                                               "max": max(values), "n": len(values)}})
            print(f"  {name}: {stage}: {statistics.median(values):.1f} us a step")
    save("Per-step profile of the closed loop in process (Step 19)", rows,
         [("case", "scenario"), ("stage", "stage"), ("us", "us per control step, median (min-max)")],
         notes=f"{', '.join(f'{n} {d:g} s' for n, (_, d, _) in SCENARIOS.items())} in process, after start-up "
               f"(run_closed_loop's stages, bench/profile.py). The outer solve is within the controller; the simulator "
               f"row holds the valves and the safety envelope too. silicone_tracking runs the physical law's default "
               f"design; beside it the same with the feedforward's online estimate off (controller.physical.adapt 0) "
               f"gives the estimate's cost within the controller row.")
