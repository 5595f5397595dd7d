"""One case of a study, run where the engine puts it (a Dask worker): the base scenario with the
study's and the case's overrides, in process (the default) or through the node graph, within the
study's time limit. Whatever happens, it returns a row: its status, its metrics, its wall time
and, for a case that failed, the error.

In process, the case runs in a child forked from the worker, so that a case that hangs can be
killed at the time limit and one that crashes takes no worker with it. The worker warms the
compiled kernels up once (a one-step run of the base scenario) before its first fork, so every
child starts with them compiled.
"""
from __future__ import annotations

import json
import math
import os
import select
import signal
import subprocess
import time
import traceback
from pathlib import Path

from .cases import Case
from .study_file import Study

STATUSES = ("ok", "blew_up", "error", "timeout")
_WARM: set = set()


def base_of(study: Study, case: Case) -> Path:
    """The case's base scenario file: the study's, or its own of the study's list of bases."""
    return dict(study.bases)[case.labels["base"]] if "base" in case.labels else study.base


def scenario_of(study: Study, case: Case):
    """The case's complete scenario (the scenario layer checks it): the base (a population case:
    its arm's scenario for its task) with the study's `set`, the variant's and the axes' values."""
    from soft_arm_bringup.scenario import load_scenario

    base = base_of(study, case)
    if "arm" in case.labels:
        from .population import draw_arm

        base = draw_arm(case.labels["seed"], case.labels["arm"]).scenario(case.labels["task"])
    return load_scenario(base, {**study.set, **case.overrides, **case.values})


def case_metrics(log, scenario) -> dict:
    """Every metric of a closed-loop run (study_file.METRICS): the run's summary (tracking and the
    outer loop), growth, ||p~|| after 10 s, the motion's tracking, and with chambers the
    allocation's figures and the pressure use."""
    from soft_arm_control import metrics
    from soft_arm_control.allocation import ALLOCATION

    out = log.summary()
    out["growth"] = metrics.growth(out)
    out.update(metrics.late(log.p_err, log.t))
    out.update(metrics.motion(log.weights, log.p, log.p_star, log.t))
    if log.pressures is not None:
        out.update(metrics.allocation(log.pressures, log.saturated, log.alloc_residual))
        a = ALLOCATION.merge(scenario.sections.get("allocation"))
        out.update(metrics.pressure_use(log.pressures, a["p_min"], a["p_max"], log.t))
    return out


def _in_process(study: Study, case: Case) -> dict:
    from soft_arm_bringup.closed_loop import run_closed_loop

    scenario = scenario_of(study, case)
    log = run_closed_loop(scenario)
    summary = case_metrics(log, scenario)
    status = "blew_up" if log.error else "ok"
    return {"status": status, "error": log.error or "", "metrics": {m: summary.get(m) for m in study.metrics}}


def _warm_up(study: Study, case: Case) -> None:
    """Compile the kernels in this worker process once (children forked later inherit them)."""
    key = str(base_of(study, case))
    if key in _WARM:
        return
    from soft_arm_bringup.closed_loop import run_closed_loop

    sc = scenario_of(study, case)
    target = sc.sections.get("target") or {}
    if target.get("type") == "pressure_program":   # its response is a whole open-loop run: not for a warm-up
        sc.sections["target"] = {"type": "pressure_pattern", "fraction": target.get("fraction", 0.5)}
    try:
        run_closed_loop(sc, duration=2 * sc.sim.control_period)
    except Exception:  # noqa: BLE001 (a base that fails shows in its cases' rows)
        pass
    _WARM.add(key)


def _forked(study: Study, case: Case) -> dict:
    _warm_up(study, case)
    read, write = os.pipe()
    pid = os.fork()
    if pid == 0:   # the child: run, send the result, and leave by os._exit whatever happens (a
        code = 1   # fork of a Dask worker must never return into the worker's code)
        try:
            os.close(read)
            signal.signal(signal.SIGTERM, signal.SIG_DFL)
            import ctypes  # SIGKILL when the worker goes (PR_SET_PDEATHSIG; the forking thread waits for us)
            ctypes.CDLL(None).prctl(1, signal.SIGKILL, 0, 0, 0)
            try:
                out = _in_process(study, case)
                code = 0
            except BaseException as e:  # noqa: BLE001 (every failure becomes the row's error)
                out = {"status": "error", "error": f"{type(e).__name__}: {e}"[:2000],
                       "trace": traceback.format_exc()[-4000:], "metrics": {}}
            with os.fdopen(write, "w") as f:
                f.write(json.dumps(out, default=float))
        finally:
            os._exit(code)
    os.close(write)
    chunks, end = [], time.monotonic() + study.time_limit
    with os.fdopen(read) as f:
        while True:
            left = end - time.monotonic()
            if left <= 0 or not select.select([f], [], [], left)[0]:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                return {"status": "timeout", "error": f"no result within time_limit = {study.time_limit:g} s",
                        "metrics": {}}
            chunk = os.read(f.fileno(), 1 << 16)
            if not chunk:
                break
            chunks.append(chunk)
    _, status = os.waitpid(pid, 0)
    if not chunks:
        return {"status": "error", "error": f"the case's process died ({_wait_text(status)})", "metrics": {}}
    return json.loads(b"".join(chunks))


def _wait_text(status: int) -> str:
    if os.WIFSIGNALED(status):
        return f"signal {os.WTERMSIG(status)}"
    return f"exit code {os.WEXITSTATUS(status)}"


def _graph(study: Study, case: Case, out: Path) -> dict:
    """launch_graph for the case (its own domain, its own run folder under out/runs)."""
    run = out / "runs" / case.id
    if run.exists():   # a case stopped half-way before (resume): start it again
        import shutil
        shutil.rmtree(run)
    cmd = ["launch_graph", str(base_of(study, case)), "--out", str(run)]
    for k, v in {**study.set, **case.overrides, **case.values}.items():
        cmd += ["--set", f"{k}={json.dumps(v)}"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        _, err = proc.communicate(timeout=study.time_limit)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGTERM)   # the launcher stops its graph and closes the bag
        try:
            proc.communicate(timeout=60)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
        return {"status": "timeout", "error": f"no result within time_limit = {study.time_limit:g} s", "metrics": {}}
    metrics_file = run / "metrics.json"
    m = json.loads(metrics_file.read_text()) if metrics_file.exists() else {}
    if proc.returncode in (0, 4, 5) and m:
        status = "blew_up" if m.get("run_status") != "finished" else "ok"
        return {"status": status, "error": "" if proc.returncode == 0 else f"launch_graph exit {proc.returncode}",
                "metrics": {k: m.get(k) for k in study.metrics}}
    last = (err.strip().splitlines() or [""])[-1]
    return {"status": "error", "error": f"launch_graph exit {proc.returncode}: {last}"[:2000], "metrics": {}}


def run_case(study: Study, out: Path, case: Case) -> dict:
    """The row of one case: its id, index and axis values, status, error, wall time [s] and metrics."""
    t0 = time.monotonic()
    try:
        res = _graph(study, case, Path(out)) if study.mode == "graph" else _forked(study, case)
    except Exception as e:  # noqa: BLE001 (the study goes on)
        res = {"status": "error", "error": f"{type(e).__name__}: {e}"[:2000], "metrics": {}}
    row = {"case": case.id, "index": case.index, **case.columns(), "status": res["status"], "error": res["error"],
           "wall_time": time.monotonic() - t0}
    for m in study.metrics:
        v = res["metrics"].get(m)
        row[m] = float(v) if isinstance(v, (int, float)) and v is not None else math.nan
    return row


def lost_row(study: Study, case: Case, exc: BaseException) -> dict:
    """The row of a case whose worker was lost (the engine gave an exception in place of a row)."""
    return {"case": case.id, "index": case.index, **case.columns(), "status": "error",
            "error": f"the worker running it was lost: {type(exc).__name__}: {exc}"[:2000],
            "wall_time": math.nan, **dict.fromkeys(study.metrics, math.nan)}
