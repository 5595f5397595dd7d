"""Step 19's speed table, measured in one run: the closed loop's real-time factor in process
(paper_damped, silicone_hanging), through the graph as processes and composed in one process
(launch_graph --composed), each a median of repeated runs; and the share of the in-process loop
that the outer loop's NOT_CONVERGED text would cost if it were built at every step (it is built
only when read, outer_loop.LazyText), as the ratio of alternated runs."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario

from .common import CONFIG, repeat, save

SCENARIOS = ("paper_damped", "silicone_hanging")
GRAPH_DURATION = {"paper_damped": 10.0, "silicone_hanging": 4.0}   # [s] sim


def inprocess_rtf(name: str) -> float:
    """Real-time factor of a whole in-process run (start-up included) of the scenario's duration."""
    sc = load_scenario(CONFIG / f"{name}.yaml")
    t0 = time.perf_counter()
    log = run_closed_loop(sc)
    return log.t[-1] / (time.perf_counter() - t0)


def eager_text_ratio(repeats: int) -> float:
    """paper_damped in process: the lazy text's real-time factor over one that reads every
    result's message (built as the old code did at every step), medians of alternated runs."""
    import statistics

    from soft_arm_control import outer_loop

    solve = outer_loop.OuterLoop.solve

    def eager(self, *a, **k):
        r = solve(self, *a, **k)
        _ = r.message
        return r
    lazy, built = [], []
    try:
        for _ in range(repeats):
            outer_loop.OuterLoop.solve = solve
            lazy.append(inprocess_rtf("paper_damped"))
            outer_loop.OuterLoop.solve = eager
            built.append(inprocess_rtf("paper_damped"))
    finally:
        outer_loop.OuterLoop.solve = solve
    return statistics.median(lazy) / statistics.median(built)


def graph_rtf(name: str, composed: bool) -> float:
    """The simulator's real-time factor of a graph run (start-up excluded), processes or composed."""
    from soft_arm_bringup.launch_graph import run

    with tempfile.TemporaryDirectory() as tmp:
        m = run(CONFIG / f"{name}.yaml", Path(tmp) / "run", {"sim.duration": GRAPH_DURATION[name]},
                composed=composed)
    if m["run_status"] != "finished":
        raise RuntimeError(f"{name}: the graph run ended {m['run_status']}")
    return float(m["real_time_factor"])


def run(repeats: int = 5) -> None:
    rows = []
    for name in SCENARIOS:
        rows.append({"case": f"{name}, in process", "rtf": repeat(lambda n=name: inprocess_rtf(n), repeats)})
    for name in SCENARIOS:
        for composed in (False, True):
            how = "composed (one process)" if composed else "processes (one a node)"
            rows.append({"case": f"{name}, graph, {how}",
                         "rtf": repeat(lambda n=name, c=composed: graph_rtf(n, c), max(3, repeats // 2))})
    ratio = eager_text_ratio(max(3, repeats // 2))
    for r in rows:
        print(f"  {r['case']}: real-time factor {r['rtf']['median']:.2f}")
    print(f"  the lazy NOT_CONVERGED text: {ratio:.2f}x the real-time factor of building it every step")
    save("Speed (Step 19): the closed loop's real-time factor", rows,
         [("case", "case"), ("rtf", "real-time factor, median (min-max)")],
         notes=f"In process: a whole run of the scenario (its duration, start-up included). Graph: the simulator's "
               f"own real-time factor (start-up excluded), "
               f"{', '.join(f'{n} {d:g} s' for n, d in GRAPH_DURATION.items())} of sim, lockstep, recorded; "
               f"composed: launch_graph --composed. The outer loop's NOT_CONVERGED text is built only when read: "
               f"paper_damped in process runs {ratio:.2f}x as fast as when every step's text is built (medians of "
               f"alternated runs).")
