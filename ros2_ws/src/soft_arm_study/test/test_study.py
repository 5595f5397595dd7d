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


@pytest.mark.parametrize("text, named", [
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
