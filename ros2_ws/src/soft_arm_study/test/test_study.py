"""The study runner: designs (grid, random, Latin hypercube), the study file's refusals, and a
small study on a real Dask LocalCluster: one Parquet row a case, a case past its time limit as a
`timeout` row while the others go on, and a resume that runs only the cases not done."""
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from soft_arm_study.cases import expand
from soft_arm_study.study_file import StudyError, load_study

ROOT = Path(__file__).resolve().parents[4]


def _file(tmp_path, text, name="s.yaml"):
    p = tmp_path / name
    p.write_text(text)
    return p


def test_a_grid_is_the_product_of_the_axes_and_ids_are_stable(tmp_path):
    s = load_study(_file(tmp_path, "base: paper_damped\naxes:\n  - {field: controller.outer.k_p, values: [1, 2, 3]}\n"
                                   "  - {field: controller.inner.k_w, values: [0.5, 1.0]}\n"))
    cases = expand(s)
    assert len(cases) == 6 and cases[0].values == {"controller.outer.k_p": 1, "controller.inner.k_w": 0.5}
    assert len({c.id for c in cases}) == 6 and [c.id for c in expand(s)] == [c.id for c in cases]


def test_latin_hypercube_puts_one_sample_in_each_stratum_of_each_axis_seeded(tmp_path):
    text = ("base: paper_damped\ndesign: lhs\nsamples: 40\nseed: 3\naxes:\n"
            "  - {field: rod.kelvin_voigt, range: [0.05, 0.2]}\n"
            "  - {field: controller.model.k4, range: [0.5, 2.0], scale: log}\n")
    s = load_study(_file(tmp_path, text))
    cases = expand(s)
    kv = np.array([c.values["rod.kelvin_voigt"] for c in cases])
    k4 = np.array([c.values["controller.model.k4"] for c in cases])
    assert sorted(np.floor((kv - 0.05) / 0.15 * 40).astype(int)) == list(range(40))
    assert sorted(np.floor(np.log(k4 / 0.5) / np.log(4.0) * 40).astype(int)) == list(range(40))
    assert [c.values for c in expand(load_study(_file(tmp_path, text, "t.yaml")))] == [c.values for c in cases]
    other = load_study(_file(tmp_path, text.replace("seed: 3", "seed: 4"), "u.yaml"))
    assert [c.values for c in expand(other)] != [c.values for c in cases]


def test_a_list_of_bases_runs_every_case_on_each_base_by_base_and_names_it(tmp_path):
    """base: [a, b]: every variant x axis value on each base, in that order, the base in the column
    `base` and in the case's id; each case's scenario is built on its own base."""
    from soft_arm_study.run_case import scenario_of

    text = ("base: [paper_damped, paper]\nvariants:\n  slow: {controller.outer.k_p: 2.0}\n"
            "  fast: {controller.outer.k_p: 8.0}\naxes:\n  - {field: sim.duration, values: [1.0, 2.0]}\n")
    s = load_study(_file(tmp_path, text))
    cases = expand(s)
    assert [(c.labels["base"], c.labels["variant"], c.values["sim.duration"]) for c in cases] == [
        (b, v, d) for b in ("paper_damped", "paper") for v in ("slow", "fast") for d in (1.0, 2.0)]
    assert len({c.id for c in cases}) == 8 and cases[0].columns()["base"] == "paper_damped"
    kv = [scenario_of(s, c).sections["rod"].get("kelvin_voigt", 0.0) for c in (cases[0], cases[4])]
    assert kv[0] > 0 and kv[1] == 0   # paper_damped's Kelvin-Voigt damping, the paper's none
    one = expand(load_study(_file(tmp_path, text.replace("[paper_damped, paper]", "paper_damped"), "one.yaml")))
    assert "base" not in one[0].labels and one[0].id != cases[0].id


@pytest.mark.parametrize("text, named", [
    ("base: [paper, paper]\naxes: [{field: a.b, values: [1]}]\n", "base = ['paper', 'paper']: a bundled"),
    ("base: [paper, 3]\naxes: [{field: a.b, values: [1]}]\n", "base = ['paper', 3]: a bundled"),
    ("base: []\naxes: [{field: a.b, values: [1]}]\n", "base = []: a bundled"),
    ("base: paper_damped\ndesign: sobol\naxes: [{field: a.b, values: [1]}]\n", "design = 'sobol'"),
    ("base: paper_damped\naxes: [{field: a.b}]\n", "axes[0].values = None"),
    ("base: paper_damped\ndesign: lhs\nsamples: 4\naxes: [{field: a.b, range: [2, 1]}]\n", "axes[0].range = [2, 1]"),
    ("base: paper_damped\naxes: [{field: a.b, values: [1]}]\nmetrics: [speed]\n", "metrics: 'speed'"),
    ("base: paper_damped\naxes: [{field: a.b, values: [1]}]\nparallel: 4\n", "parallel: unknown key"),
    ("base: paper_damped\ndesign: random\naxes: [{field: a.b, range: [0, 1]}]\n", "samples = 0"),
    ("base: no_such_scenario\naxes: [{field: a.b, values: [1]}]\n", "scenario 'no_such_scenario'"),
])
def test_a_study_that_cannot_be_run_is_refused_by_name(tmp_path, text, named):
    with pytest.raises(Exception) as e:
        load_study(_file(tmp_path, text))
    assert named in str(e.value)


def _study(tmp_path, limit=None, out="out"):
    cmd = [sys.executable, "-m", "soft_arm_study.cli", str(tmp_path / "study.yaml"), "--workers", "2",
           "--out", str(tmp_path / out)]
    return subprocess.run(cmd + (["--limit", str(limit)] if limit else []), capture_output=True, text=True,
                          timeout=600, cwd=tmp_path)


def test_a_study_on_a_local_cluster_isolates_a_hung_case_and_resumes(tmp_path):
    import pyarrow.parquet as pq

    (tmp_path / "study.yaml").write_text(
        "name: small\nbase: paper_damped\nset: {sim.duration: 0.2}\ntime_limit: 20\n"
        "axes:\n  - {field: controller.outer.k_p, values: [2.0, 8.0]}\n"
        "  - {field: sim.duration, values: [0.2, 0.1, 1.0e+4]}\n"      # the last one hangs past the limit
        "metrics: [p_err_ratio, v_err_peak]\n")
    first = _study(tmp_path, limit=2)
    assert first.returncode == 0, first.stderr[-3000:]
    assert "2 cases run, 0 done before; 2 ok" in first.stdout
    rows_before = {p.stem: json.loads(p.read_text()) for p in (tmp_path / "out/cases").glob("*.json")}
    second = _study(tmp_path)
    print(second.stdout, second.stderr[-1500:])
    assert second.returncode == 0, second.stderr[-3000:]
    assert "4 cases run, 2 done before" in second.stdout and "4 ok, 2 timeout" in second.stdout
    assert "failed=2" in second.stderr and "case/s" in second.stderr or "s/case" in second.stderr   # the progress bar
    for case, row in rows_before.items():   # not run again
        assert json.loads((tmp_path / "out/cases" / f"{case}.json").read_text()) == row
    t = pq.read_table(tmp_path / "out/results.parquet").to_pylist()
    assert len(t) == 6 and {r["status"] for r in t} == {"ok", "timeout"}
    assert set(t[0]) >= {"case", "controller.outer.k_p", "sim.duration", "p_err_ratio", "v_err_peak", "status",
                         "error", "wall_time"}
    hung = [r for r in t if r["status"] == "timeout"]
    assert all(r["sim.duration"] == 1.0e4 and "time_limit = 20 s" in r["error"] and np.isnan(r["p_err_ratio"])
               for r in hung)
    ok = [r for r in t if r["status"] == "ok"]
    assert all(0 < r["p_err_ratio"] < 1.5 for r in ok)
    summary = (tmp_path / "out/summary.md").read_text()
    assert "6 cases: 4 ok, 2 timeout" in summary and (tmp_path / "out").glob("fig_*.png")
    other = tmp_path / "study.yaml"
    other.write_text(other.read_text().replace("8.0]", "16.0]"))
    refused = _study(tmp_path)
    assert refused.returncode == 2 and "holds another study" in refused.stderr


def test_the_example_studies_load_and_every_case_is_a_valid_scenario():
    from soft_arm_study.cli import check_cases

    for f in sorted((ROOT / "studies").glob("*.yaml")):
        s = load_study(f)
        check_cases(s, expand(s))


def test_a_bad_flag_or_file_is_one_line_and_exit_2(tmp_path):
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.cli", str(tmp_path / "none.yaml")],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1 and "cannot read" in res.stderr
    f = _file(tmp_path, "base: paper_damped\naxes: [{field: controller.outer.k_p, values: [1.0]}]\n")
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.cli", str(f), "--limit", "0"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "--limit 0: must be >= 1" in res.stderr


def test_a_case_the_scenario_layer_refuses_stops_the_study_before_any_runs(tmp_path):
    f = _file(tmp_path, "base: paper_damped\naxes: [{field: controller.outer.k_p, values: [1.0, -4.0]}]\n")
    with pytest.raises(StudyError, match=r"case 1 \(controller.outer.k_p = -4.0\)"):
        from soft_arm_study.cli import check_cases
        s = load_study(f)
        check_cases(s, expand(s))


def test_the_documented_smoke_test_runs_as_written(tmp_path):
    """docs/studies.md's first command (with --out in the test's own folder), through scripts/with_env.sh."""
    res = subprocess.run([str(ROOT / "scripts/with_env.sh"), "study", "studies/gains_grid.yaml", "--limit", "2",
                          "--workers", "2", "--out", str(tmp_path / "gains")], cwd=ROOT, capture_output=True, text=True,
                         timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "gains_grid: 2 cases run, 0 done before; 2 ok" in res.stdout
    assert (tmp_path / "gains/results.parquet").exists() and (tmp_path / "gains/summary.md").exists()


def _small(tmp_path, name="small", values="[2.0, 4.0, 8.0]"):
    f = tmp_path / f"{name}.yaml"
    f.write_text(f"name: {name}\nbase: paper_damped\nset: {{sim.duration: 0.3}}\n"
                 f"axes:\n  - {{field: controller.outer.k_p, values: {values}}}\n"
                 "  - {field: controller.inner.k_w, values: [1.0, 2.0]}\nmetrics: [p_err_ratio, v_err_peak]\n")
    return f


def test_a_study_through_a_scheduler_and_two_workers_started_as_a_user_starts_them(tmp_path):
    """`dask scheduler` and two `dask worker` processes of their own, then a 6-case study with
    --scheduler: the table holds the 6 rows, and the metrics equal a LocalCluster run of 1
    worker bit for bit (they do not depend on where or beside what a case ran)."""
    import os
    import signal
    import time

    import pyarrow.parquet as pq

    dask = Path(sys.executable).parent / "dask"
    sched_file = tmp_path / "scheduler.json"
    procs = [subprocess.Popen([str(dask), "scheduler", "--port", "0", "--no-dashboard", "--scheduler-file",
                               str(sched_file)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                              start_new_session=True)]
    try:
        end = time.monotonic() + 60
        while not sched_file.exists() and time.monotonic() < end:
            time.sleep(0.2)
        address = json.loads(sched_file.read_text())["address"]
        for _ in range(2):
            procs.append(subprocess.Popen([str(dask), "worker", address, "--nthreads", "1", "--no-dashboard"],
                                          stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                                          start_new_session=True))
        f = _small(tmp_path)
        res = subprocess.run([sys.executable, "-m", "soft_arm_study.cli", str(f), "--scheduler", address, "--out",
                              str(tmp_path / "cluster")], capture_output=True, text=True, timeout=600)
        assert res.returncode == 0, res.stderr[-3000:]
        assert "6 cases run, 0 done before; 6 ok" in res.stdout
    finally:
        for p in procs:
            os.killpg(p.pid, signal.SIGTERM)
        for p in procs:
            p.wait(30)
    one = subprocess.run([sys.executable, "-m", "soft_arm_study.cli", str(f), "--workers", "1", "--out",
                          str(tmp_path / "one")], capture_output=True, text=True, timeout=600)
    assert one.returncode == 0, one.stderr[-3000:]
    a = sorted(pq.read_table(tmp_path / "cluster/results.parquet").to_pylist(), key=lambda r: r["case"])
    b = sorted(pq.read_table(tmp_path / "one/results.parquet").to_pylist(), key=lambda r: r["case"])
    assert len(a) == 6 and [r["case"] for r in a] == [r["case"] for r in b]
    for ra, rb in zip(a, b, strict=True):
        assert (ra["p_err_ratio"], ra["v_err_peak"]) == (rb["p_err_ratio"], rb["v_err_peak"])   # bitwise


def _workers_of(pid: int) -> list[int]:
    """The processes whose parent is pid, or that were (reparented to 1 with pid's session)."""
    ps = subprocess.run(["ps", "-eo", "pid,sid,args"], capture_output=True, text=True).stdout.splitlines()[1:]
    return [int(line.split()[0]) for line in ps if int(line.split()[1]) == pid and int(line.split()[0]) != pid]


def _stopped_after_three(tmp_path, sig) -> tuple[subprocess.Popen, str, set, Path]:
    """A 12-case study's runner sent `sig` once 3 cases have rows: the runner (exited), its stderr,
    the finished cases' ids once its workers are gone (asserted), and the study file."""
    import time

    f = _small(tmp_path, "stopped", "[1.0, 2.0, 3.0, 4.0, 5.0, 6.0]")   # 12 cases
    out = tmp_path / "out"
    runner = subprocess.Popen([sys.executable, "-m", "soft_arm_study.cli", str(f), "--workers", "2", "--out",
                               str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                              start_new_session=True)
    end = time.monotonic() + 300
    while time.monotonic() < end and len(list((out / "cases").glob("*.json"))) < 3:
        time.sleep(0.05)
    runner.send_signal(sig)
    _, err = runner.communicate(timeout=120)
    end = time.monotonic() + 30   # its workers die with it (DieWithRunner)
    while time.monotonic() < end and _workers_of(runner.pid):
        time.sleep(0.2)
    assert not _workers_of(runner.pid), "workers of the stopped runner left behind"
    done = {p.stem for p in (out / "cases").glob("*.json")}
    assert 3 <= len(done) < 12, len(done)
    return runner, err, done, f


def _only_the_rest_run(tmp_path, f: Path, done: set) -> None:
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.cli", str(f), "--workers", "2", "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    assert f"{12 - len(done)} cases run, {len(done)} done before; 12 ok" in res.stdout, res.stdout


def test_after_a_sigkill_of_the_runner_only_the_missing_cases_run(tmp_path):
    import signal

    runner, _, done, f = _stopped_after_three(tmp_path, signal.SIGKILL)
    assert runner.returncode == -signal.SIGKILL
    _only_the_rest_run(tmp_path, f, done)


def test_a_study_stopped_by_ctrl_c_exits_130_keeps_its_rows_and_leaves_no_worker(tmp_path):
    """SIGINT (Ctrl-C) to the runner: exit 130 with the line that says how to go on, the finished
    cases' rows kept, no worker left behind, and the same command then runs only the rest."""
    import signal

    runner, err, done, f = _stopped_after_three(tmp_path, signal.SIGINT)
    assert runner.returncode == 130, err[-3000:]
    assert "stopped by SIGINT (Ctrl-C); the finished cases are kept" in err
    _only_the_rest_run(tmp_path, f, done)


def test_criteria_name_a_metric_of_the_study_and_the_model_can_stay_apart_from_the_arm(tmp_path):
    with pytest.raises(StudyError, match="criteria.v_err_peak: not one of this study's metrics"):
        load_study(_file(tmp_path, "base: paper_damped\naxes: [{field: rod.k4, values: [1.0]}]\n"
                                   "metrics: [p_err_ratio]\ncriteria: {v_err_peak: 0.1}\n"))
    from soft_arm_control.controller import Controller
    from soft_arm_study.run_case import scenario_of

    s = load_study(ROOT / "studies/paper_damped_monte_carlo.yaml")
    case = expand(s)[0]
    sc = scenario_of(s, case)
    arm, model = sc.sim.rod, Controller.from_scenario(sc).model   # K_2 = k4 rho J
    assert arm.k2 / arm.rho_j == pytest.approx(case.values["rod.k4"]) and model.k2 / model.rho_j == pytest.approx(1.0)
    assert case.values["rod.k4"] != pytest.approx(1.0)


def _has_heartbeat_filter() -> bool:
    import logging

    from soft_arm_study.engine import ClosedAtHeartbeat
    return any(isinstance(f, ClosedAtHeartbeat) for f in logging.getLogger("distributed.worker").filters)


def test_two_local_clusters_side_by_side_take_no_fixed_port(recwarn):
    """Two studies at once (a test run beside a study): each LocalCluster's scheduler serves its
    HTTP routes on a free port of its own, so neither asks for Dask's default 8787 (where Dask
    warns "Port 8787 is already in use" and takes another)."""
    from soft_arm_study.engine import DaskEngine

    engines = [DaskEngine(workers=1), DaskEngine(workers=1)]
    try:
        ports = [e.cluster.scheduler.http_server.port for e in engines]
        assert 8787 not in ports and ports[0] != ports[1], ports
        assert list(e.workers for e in engines) == [1, 1]
        for e in engines:   # each worker's log has the filter (DieWithRunner.setup)
            assert list(e.client.run(_has_heartbeat_filter).values()) == [True]
    finally:
        for e in engines:
            e.close()
    assert not [w for w in recwarn if "already in use" in str(w.message)]


def test_a_worker_log_drops_only_the_heartbeat_that_finds_the_scheduler_closed():
    """ClosedAtHeartbeat (a LocalCluster worker's log filter): the heartbeat's record with a
    CommClosedError (the scheduler gone at the study's end) is dropped; the same message with
    another OSError (a timeout, a refused connection) and any other record are kept."""
    import logging

    from distributed.comm.core import CommClosedError
    from soft_arm_study.engine import ClosedAtHeartbeat

    def record(msg, exc):
        return logging.LogRecord("distributed.worker", logging.ERROR, __file__, 1, msg, None,
                                 (type(exc), exc, None) if exc else None)

    beat = "Failed to communicate with scheduler during heartbeat."
    keep = ClosedAtHeartbeat().filter
    assert not keep(record(beat, CommClosedError("in <TCP (closed)>: Stream is closed")))
    assert keep(record(beat, TimeoutError("timed out")))
    assert keep(record(beat, ConnectionRefusedError("refused")))
    assert keep(record("Compute Failed", CommClosedError("closed")))
    assert keep(record("another error", None))


def _variant_study(tmp_path, a_pin=""):
    f = tmp_path / "v.yaml"
    f.write_text("name: v\nbase: paper_damped\nset: {sim.duration: 0.3}\n"
                 f"variants:\n  a: {{controller.outer.k_p: 2.0{a_pin}}}\n  b: {{controller.outer.k_p: 4.0}}\n"
                 "axes: [{field: controller.inner.k_u, values: [0.5, 1.0]}]\nmetrics: [p_err_ratio, v_err_peak]\n")
    return load_study(f)


def test_a_pinned_variant_keeps_its_rows_under_new_ids_and_the_check_reruns_them(tmp_path):
    """study-migrate: variant a pinned to the value it ran with (paper_damped's k_w 2.0) gives its
    cases new ids; their rows move (JSON and the table's case column), b's stay, the folder takes
    the new file, and --check first runs the moving cases again, bitwise. A pin to another value
    is caught by the check (exit 1, naming the case, the folder untouched); a study of other cases
    is refused (exit 2)."""
    import pyarrow.parquet as pq
    from soft_arm_study.results import Results
    from soft_arm_study.run_case import run_case

    old, out = _variant_study(tmp_path), tmp_path / "out"
    results = Results(out, old.path.read_text())
    rows = [run_case(old, out, c) for c in expand(old)]
    for r in rows:
        results.add(r)
    results.write_table(results.rows())
    new = _variant_study(tmp_path, ", controller.inner.k_w: 2.0")
    moved = {c.id for c in expand(new)} - {r["case"] for r in rows}
    assert len(moved) == 2
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.migrate", str(new.path), "--out", str(out),
                          "--check", "2"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr
    assert "2 rows moved to their new ids, 2 kept" in res.stdout and res.stdout.count("bitwise the row") == 2
    assert {p.stem for p in (out / "cases").glob("*.json")} == {c.id for c in expand(new)}
    assert set(pq.read_table(out / "results.parquet").column("case").to_pylist()) == {c.id for c in expand(new)}
    assert (out / "study.yaml").read_text() == new.path.read_text()
    assert sorted(r["p_err_ratio"] for r in Results(out, new.path.read_text()).rows()) == \
        sorted(r["p_err_ratio"] for r in rows)
    wrong = _variant_study(tmp_path, ", controller.inner.k_w: 3.0")
    before = {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()}
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.migrate", str(wrong.path), "--out", str(out),
                          "--check", "1"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 1 and "variant a" in res.stderr and "differs in" in res.stderr
    assert {p.name: p.read_bytes() for p in out.rglob("*") if p.is_file()} == before   # left as it was
    other = tmp_path / "other.yaml"
    other.write_text("name: v\nbase: paper_damped\nset: {sim.duration: 0.3}\n"
                     "variants:\n  a: {controller.outer.k_p: 2.0}\n"
                     "axes: [{field: controller.inner.k_u, values: [0.5, 1.0]}]\nmetrics: [p_err_ratio]\n")
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.migrate", str(other), "--out", str(out)],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "2 cases, the folder's study 4" in res.stderr
