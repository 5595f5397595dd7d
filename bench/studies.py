"""Benchmark of the study runner (soft_arm_study) on this machine: 40 cases of paper_damped (10 s
of sim time each, in process) as a serial loop in one process against the same study on Dask,
both from a cold start (`study FILE`: the LocalCluster's start and each worker's first case
included) and on a cluster already running and warm (`study FILE --scheduler ...`); the engine's
overhead per task (no-op tasks through the same seam); the workers' memory."""
from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from .common import CONFIG, save

N_CASES = 40
CASE_S = 10.0   # [s] of sim time a case


def _study_file(folder: Path) -> Path:
    f = folder / "bench_study.yaml"
    values = ", ".join(f"{2.0 + 0.1 * i:.1f}" for i in range(N_CASES))
    f.write_text(f"name: bench_study\nbase: {CONFIG / 'paper_damped.yaml'}\nset: {{sim.duration: {CASE_S}}}\n"
                 f"axes:\n  - {{field: controller.outer.k_p, values: [{values}]}}\nmetrics: [p_err_ratio]\n")
    return f


def _noop(x):
    return x


def _rss() -> int:
    import psutil
    return psutil.Process().memory_info().rss


def run(repeats: int = 3) -> None:
    from soft_arm_study.cases import expand
    from soft_arm_study.cli import run_study
    from soft_arm_study.engine import DaskEngine
    from soft_arm_study.run_case import _in_process, _warm_up
    from soft_arm_study.study_file import load_study

    workers = os.cpu_count()
    serial, cold, warm, overhead, rss = [], [], [], [], []
    with tempfile.TemporaryDirectory() as d:
        study = load_study(_study_file(Path(d)))
        cases = expand(study)
        _warm_up(study, cases[0])   # compiled once, as each worker does
        for k in range(repeats):
            t0 = time.perf_counter()
            for c in cases:
                _in_process(study, c)
            serial.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            run_study(study, Path(d) / f"cold{k}", workers=workers, progress=False)
            cold.append(time.perf_counter() - t0)
            engine = DaskEngine(None, workers)   # a cluster already running, as with --scheduler
            address = engine.cluster.scheduler_address
            run_study(study, Path(d) / f"prime{k}", scheduler=address, limit=2 * workers, progress=False)
            t0 = time.perf_counter()
            run_study(study, Path(d) / f"warm{k}", scheduler=address, progress=False)
            warm.append(time.perf_counter() - t0)
            list(engine.map(_noop, range(20)))   # the function shipped
            t0 = time.perf_counter()
            list(engine.map(_noop, range(500)))
            overhead.append((time.perf_counter() - t0) / 500)
            rss.append(max(engine.client.run(_rss).values()))
            engine.close()
            print(f"  studies: serial {serial[-1]:.1f} s, study {cold[-1]:.1f} s cold, {warm[-1]:.1f} s warm, "
                  f"{1e3 * overhead[-1]:.2f} ms a task, worker RSS {rss[-1] / 1e6:.0f} MB", flush=True)

    def stat(v, scale=1.0):
        v = sorted(scale * x for x in v)
        return {"median": v[len(v) // 2], "min": v[0], "max": v[-1], "n": len(v)}
    s, c, w = stat(serial), stat(cold), stat(warm)
    what = f"{N_CASES} cases of {CASE_S:g} s of paper_damped"
    rows = [{"case": f"{what}, serial loop (warm, one process)", "wall": s},
            {"case": f"the same as a study, LocalCluster of {workers} workers, cold (its start and each worker's "
                     f"first case included)", "wall": c, "speedup": s["median"] / c["median"]},
            {"case": f"the same on a running, warm cluster of {workers} workers (--scheduler)", "wall": w,
             "speedup": s["median"] / w["median"]},
            {"case": "engine overhead per task (500 no-op tasks) [ms]", "wall": stat(overhead, 1e3)},
            {"case": "RSS of a worker after a study and the no-op tasks [MB]", "wall": stat(rss, 1e-6)}]
    save("Studies on Dask (soft_arm_study)", rows,
         [("case", "what"), ("wall", "wall [s], or as the row says"), ("speedup", "speed-up")],
         notes="The targets of Step 16: a speed-up >= 1.8x on 2 cores for 40 runs, <= 5 ms overhead a task. "
               "Speed-ups are ratios of medians of the same run.")
