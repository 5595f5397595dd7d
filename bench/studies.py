"""Benchmark of the study runner (soft_arm_study) on this machine: 40 cases of paper_damped
(1 s of sim time each, in process) as a serial loop in one process against the study on a
LocalCluster of one worker a core; the engine's overhead per task (no-op tasks through the same
seam); the workers' memory."""
from __future__ import annotations

import tempfile
import time
from pathlib import Path

from .common import CONFIG, save

N_CASES = 40


def _study_file(folder: Path) -> Path:
    f = folder / "bench_study.yaml"
    values = ", ".join(f"{2.0 + 0.1 * i:.1f}" for i in range(N_CASES))
    f.write_text(f"name: bench_study\nbase: {CONFIG / 'paper_damped.yaml'}\nset: {{sim.duration: 1.0}}\n"
                 f"axes:\n  - {{field: controller.outer.k_p, values: [{values}]}}\nmetrics: [p_err_ratio]\n")
    return f


def _noop(x):
    return x


def run(repeats: int = 3) -> None:
    import os

    import psutil
    from soft_arm_study.cases import expand
    from soft_arm_study.cli import run_study
    from soft_arm_study.engine import DaskEngine
    from soft_arm_study.run_case import _in_process, _warm_up
    from soft_arm_study.study_file import load_study

    serial, parallel, overhead, rss = [], [], [], []
    with tempfile.TemporaryDirectory() as d:
        study = load_study(_study_file(Path(d)))
        cases = expand(study)
        _warm_up(study)   # compiled once, as each worker does
        for k in range(repeats):
            t0 = time.perf_counter()
            for c in cases:
                _in_process(study, c)
            serial.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_study(study, Path(d) / f"out{k}", workers=os.cpu_count(), progress=False)
            parallel.append(time.perf_counter() - t0)
            engine = DaskEngine(None, os.cpu_count())
            list(engine.map(_noop, range(20)))   # the workers up and the function shipped
            t0 = time.perf_counter()
            list(engine.map(_noop, range(500)))
            overhead.append((time.perf_counter() - t0) / 500)
            rss.append(max(engine.client.run(lambda: psutil.Process().memory_info().rss).values()))
            engine.close()
            print(f"  studies: serial {serial[-1]:.1f} s, study {parallel[-1]:.1f} s, "
                  f"{1e3 * overhead[-1]:.2f} ms a task, worker RSS {rss[-1] / 1e6:.0f} MB", flush=True)

    def stat(v):
        v = sorted(v)
        return {"median": v[len(v) // 2], "min": v[0], "max": v[-1], "n": len(v)}
    s, p = stat(serial), stat(parallel)
    rows = [{"case": f"{N_CASES} cases of 1 s of paper_damped, serial loop (warm, one process)", "wall": s},
            {"case": f"the same as a study, LocalCluster of {os.cpu_count()} workers (its start and each "
                     f"worker's compile included)", "wall": p, "speedup": s["median"] / p["median"]},
            {"case": "engine overhead per task (500 no-op tasks) [ms]", "wall": {k: (1e3 * v if k != "n" else v)
                                                                               for k, v in stat(overhead).items()}},
            {"case": "RSS of a worker after the no-op tasks [MB]", "wall": {k: (v / 1e6 if k != "n" else v)
                                                                         for k, v in stat(rss).items()}}]
    save("Studies on Dask (soft_arm_study)", rows,
         [("case", "what"), ("wall", "wall [s], or as the row says"), ("speedup", "speed-up")],
         notes="The targets of Step 16: a speed-up >= 1.8x on 2 cores, <= 5 ms overhead a task.")
