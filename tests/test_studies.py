"""The studies' own measuring functions, on signals whose answer is known."""
import numpy as np
import pytest


def test_decay_fits_the_rate_and_frequency_of_a_damped_mode():
    """studies.outer_global.decay: ||p~|| of one damped mode, |A e^(-r t) cos(w t + phi)|, gives
    back r and w (docs/controller.md's late-mode figures rest on it); a growing mode gives r < 0."""
    from studies.outer_global import decay

    t = np.arange(0.0, 10.0 + 1e-9, 0.005)
    for rate, omega, phase in ((0.7, 3.8, 0.3), (1.3, 2.6, 1.1), (-0.1, 35.0, 0.0)):
        e = 0.07 * np.abs(np.exp(-rate * t) * np.cos(omega * t + phase))
        d = decay(t, e)
        assert d["rate"] == pytest.approx(rate, abs=0.01) and d["omega"] == pytest.approx(omega, rel=0.01), (rate, d)


def _runner_rows(tmp_path, study_file: str, limit: int) -> list:
    """The first `limit` cases of a study file in studies/, on the study runner (one worker)."""
    import pyarrow.parquet as pq
    from soft_arm_study.cli import run_study
    from soft_arm_study.study_file import load_study

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    run_study(load_study(root / "studies" / study_file), tmp_path / "out", workers=1, limit=limit, progress=False)
    return pq.read_table(tmp_path / "out/results.parquet").to_pylist()


# The committed tables were computed with one machine's BLAS kernels (OpenBLAS picks them by CPU,
# and some machines pin others with OPENBLAS_CORETYPE): on the same kernels a study reproduces them
# bitwise, on others to the rounding the loop carries: 1e-11 to 1e-8 relative in these 10 s runs,
# and 1e-15 of the initial error in a ratio that has fallen to 1e-7 of it.
SAME_RUN, SAME_RATIO = 1e-8, 1e-12


def test_the_gains_study_on_the_runner_reproduces_its_table(tmp_path):
    """studies/gains.py runs studies/gains.yaml on the runner: the paper's gains on the damped
    model equal docs/gains_study.json's first row to SAME_RUN (bitwise on the kernels that computed
    it; all 18 rows were when it was ported). On the undamped model the loop diverges (the paper's
    divergence, docs/paper.md) and so amplifies rounding to O(1): 0.438 against 0.525 m^1.5 at
    the end across two kernel sets. Bitwise on the same kernels; across them, that it diverges as
    the row says, its error growing more than twofold."""
    import json

    ref = json.loads((__import__("pathlib").Path(__file__).resolve().parents[1] / "docs/gains_study.json").read_text())
    damped, undamped = _runner_rows(tmp_path, "gains.yaml", 2)
    for r in (damped, undamped):
        assert r["variant"] == ref[0]["case"] == "paper gains"
    want = ref[0]["paper_damped"]
    assert (damped["p_err_final"], damped["p_err_ratio"], damped["v_err_peak"]) == pytest.approx(
        (want["p_err_final"], want["ratio"], want["v_peak"]), rel=SAME_RUN, abs=0)
    assert undamped["p_err_ratio"] > 2.0 and ref[0]["paper"]["ratio"] > 2.0 > 1.0 > want["ratio"]


def test_the_allocation_study_on_the_runner_reproduces_its_table(tmp_path):
    """studies/allocation.py runs studies/allocation.yaml on the runner: its first case (the
    paper's target on 1 segment) equals docs/allocation_study.json to SAME_RUN."""
    import json

    ref = json.loads((__import__("pathlib").Path(__file__).resolve().parents[1]
                      / "docs/allocation_study.json").read_text())["segments"]["paper target"]["1"]
    (r,) = _runner_rows(tmp_path, "allocation.yaml", 1)
    assert (r["variant"], r["variant_2"]) == ("paper target", "segments 1")
    assert (r["p_err_final"], r["p_err_ratio"], r["alloc_residual_median"]) == pytest.approx((
        ref["p_err_10s"], ref["ratio"], ref["alloc_residual_median"]), rel=SAME_RUN, abs=0)


def test_the_physical_study_on_the_runner_reproduces_its_table(tmp_path):
    """studies/physical.py runs studies/physical.yaml on the runner: its first two cases
    (silicone_hanging at 200 Hz, static, and static with the model 20 % soft and 10 % heavy, given
    as controller.model.scale) equal docs/physical_study.json's rows in every number of the table,
    to SAME_RUN."""
    import json

    from studies.physical import study_row

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    ref = json.loads((root / "docs/physical_study.json").read_text())["rows"][:2]
    rows = [study_row(r) for r in _runner_rows(tmp_path, "physical.yaml", 2)]
    keys = ("arm", "rate_hz", "case", "p_err_0", "t_end", "blew_up_at_s", "ratio_10s", "max_ratio_last_10s",
            "rms_after_10s", "max_after_10s", "p_min_kpa", "p_max_kpa")
    for r, want in zip(rows, ref, strict=True):
        got = {k: r[k] for k in keys}
        near = {k: pytest.approx(v, rel=SAME_RUN, abs=SAME_RATIO) if isinstance(v, float) else v
                for k, v in ((k, want[k]) for k in keys)}
        assert got == near, r["case"]


def test_the_population_margin_rows_are_reproduced_and_its_table_is_theirs():
    """studies/population_margin.py: two arms' pre-flight margins computed again equal the
    committed rows (to 1e-8, the fixed point's tolerance: the rows were computed before the chord
    Newton took a pseudo-inverse, which moves rho in the 11th digit), and summary.md is the report
    of the committed rows against the population study's."""
    import json

    from studies.population_margin import STUDY, margin_of, measured_rows, report

    root = __import__("pathlib").Path(__file__).resolve().parents[1] / "studies/results/population_margin"
    margins = json.loads((root / "margins.json").read_text())
    committed = {m["arm"]: m for m in margins}
    for arm in (0, 2):
        again = margin_of(arm, {})
        for key in ("bounds", "n_states"):
            assert again[key] == committed[arm][key], (arm, key)
        assert again["rho"] == pytest.approx(committed[arm]["rho"], rel=1e-8, abs=0)
        for key in ("growth_rate", "frequency", "offset"):   # (growth_rate = ln(rho) / dt: 1e-8 of rho is 2e-6 1/s)
            assert again[key] == pytest.approx(committed[arm][key], rel=1e-4, abs=1e-5), (arm, key)
    assert STUDY.is_dir() and report(margins, measured_rows()) == (root / "summary.md").read_text()


def test_a_step17_envelope_row_is_reproduced_and_its_table_is_the_rows(tmp_path):
    """studies/step17_envelope.yaml: the Step 17 law on the vacuum arm (k_i from the model, in
    the case's own process) computed again equals its committed row: the error at 10 s to 1e-7 of
    its start, the pressures to 1e-5, the three figures of the error at 30-40 s (2e-6 of its
    start) to 5 %. Rounding sets these bounds: the study's workers run numpy at one BLAS thread,
    this process at two, and on other BLAS kernels (SAME_RUN) the row moved by 2.2e-9 of the start
    at 10 s, 3.2e-7 in p_min and 1.2 % in the late figures. table.md is the table of the committed
    rows, with step17_envelope_damped's and step17_envelope_filter's beside them."""
    import math

    import pyarrow.parquet as pq
    from soft_arm_study.cases import expand
    from soft_arm_study.run_case import run_case
    from soft_arm_study.study_file import load_study

    from studies.step17_envelope import COLUMNS, RESULTS, table

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    study = load_study(root / "studies/step17_envelope.yaml")
    committed = pq.read_table(RESULTS / "results.parquet").to_pylist()
    columns = [pq.read_table(d / "results.parquet").to_pylist() for d in COLUMNS]   # step17_envelope_*.yaml
    assert (RESULTS / "table.md").read_text() == table(committed, *columns) + "\n"
    case = next(c for c in expand(study) if c.labels == {"variant": "Step 17 law",
                                                           "variant_2": "vacuum, p_min -60 kPa"})
    want = next(r for r in committed if r["case"] == case.id)
    got = run_case(study, tmp_path, case)
    assert got["status"] == want["status"] == "ok"
    late = ("growth", "p_err_ratio_max_last_10s", "p_err_rms_after_10s")
    for m in study.metrics:
        tol = {"rel_tol": 0.05} if m in late else {"rel_tol": 1e-5, "abs_tol": 1e-7 if "ratio" in m else 0.0}
        assert (math.isnan(got[m]) and math.isnan(want[m])) or math.isclose(got[m], want[m], **tol), (
            m, got[m], want[m])
    assert want["p_err_ratio_10s"] < 0.01 < 0.1 < next(
        r for r in committed if r["variant"] == "Step 10 law" and r["variant_2"] == case.labels["variant_2"]
    )["p_err_ratio_10s"]


def test_the_estimation_study_on_the_runner_reproduces_its_table(tmp_path):
    """studies/estimation.py runs studies/estimation.yaml on the runner: its first three cases
    (paper_damped on the true state, on the shape fit's and on the Cosserat EKF's estimate) equal
    docs/estimation_study.json's rows (the error at 10 s, its ratio to the true state's, the
    estimate's errors); 1e-6 relative, for the EKF's BLAS-heavy covariance in a closed loop."""
    import json

    from studies.estimation import table

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    ref = json.loads((root / "docs/estimation_study.json").read_text())["estimation"][:3]
    rows, text = table(_runner_rows(tmp_path, "estimation.yaml", 3))
    assert [(r["arm"], r["state"]) for r in rows] == [("paper_damped", s) for s in
                                                      ("true state", "shape fit", "Cosserat EKF")]
    for r, want in zip(rows, ref, strict=True):
        for k, v in want.items():
            assert r[k] == (pytest.approx(v, rel=1e-6, nan_ok=True) if isinstance(v, float) else v), (r["state"], k)
    assert "| paper_damped | Cosserat EKF |" in text and rows[2]["times_true"] < rows[1]["times_true"]


def test_the_stiff_stepper_population_rows_are_reproduced_and_its_table_is_theirs(tmp_path):
    """studies/population_step19_stiff.yaml: a program case of the stiff stepper computed again
    equals its committed row (its error's RMS to 1e-6 relative), and stepper.md is the report of
    the committed rows (studies/stiff_population.py)."""
    import math

    import pyarrow.parquet as pq
    from soft_arm_study.cases import expand
    from soft_arm_study.run_case import run_case
    from soft_arm_study.study_file import load_study

    from studies.stiff_population import STUDY, report

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    study = load_study(root / "studies/population_step19_stiff.yaml")
    committed = pq.read_table(STUDY / "results.parquet").to_pylist()
    assert (STUDY / "stepper.md").read_text() == report(committed)
    case = next(c for c in expand(study)
                if (c.labels["variant"], c.labels["task"], c.labels["arm"]) == ("sdirk2", "program_0.5", 2))
    want = next(r for r in committed if r["case"] == case.id)
    got = run_case(study, tmp_path, case)
    assert got["status"] == want["status"] == "ok"
    assert math.isclose(got["p_err_rms_rel"], want["p_err_rms_rel"], rel_tol=1e-6)


def _population_row_again(tmp_path, name: str, task: str, arm: int, before: str) -> tuple[dict, dict, dict]:
    """studies/NAME.yaml's case of `task` on `arm` run again on the runner, its committed row, and
    the committed row of the same task and arm in the study folder `before`."""
    import pyarrow.parquet as pq
    from soft_arm_study.cases import expand
    from soft_arm_study.run_case import run_case
    from soft_arm_study.study_file import load_study

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    study = load_study(root / f"studies/{name}.yaml")
    committed = pq.read_table(root / f"studies/results/{name}/results.parquet").to_pylist()
    earlier = pq.read_table(root / f"studies/results/{before}/results.parquet").to_pylist()
    case = next(c for c in expand(study) if (c.labels["task"], c.labels["arm"]) == (task, arm))
    want = next(r for r in committed if r["case"] == case.id)
    was = next(r for r in earlier if (r["task"], r["arm"]) == (task, arm))
    return run_case(study, tmp_path, case), want, was


def test_the_rest_offset_population_row_is_reproduced_and_holds_where_step17_ki_lagged(tmp_path):
    """studies/population_step17_rest.yaml: arm 18's program to 0.5 Hz (sideways, its model E +8 %)
    computed again equals its committed row (the RMS to 1e-6 relative); it holds the dynamic
    criterion (<= 10 %), where the same law without the offset (population_step17_ki) lagged."""
    import math

    got, want, was = _population_row_again(tmp_path, "population_step17_rest", "program_0.5", 18,
                                           "population_step17_ki")
    print(f"\narm 18, program to 0.5 Hz: RMS {100 * got['p_err_rms_rel']:.2f} % (committed "
          f"{100 * want['p_err_rms_rel']:.2f} %, without the offset {100 * was['p_err_rms_rel']:.1f} %)")
    assert got["status"] == want["status"] == "ok"
    assert math.isclose(got["p_err_rms_rel"], want["p_err_rms_rel"], rel_tol=1e-6)
    assert got["p_err_rms_rel"] <= 0.10 < was["p_err_rms_rel"]


def test_the_integral_filter_population_row_is_reproduced_and_settles_where_step17_rest_was_slow(tmp_path):
    """studies/population_step17_filter.yaml: arm 65's static case (upright, c 0.084 1/s, whose
    3.16 Hz mode the integral drove unfiltered) computed again equals its committed row (its
    ||p~||(10 s)/||p~||(0) to 1e-6 relative); it settles (<= 1 % at 10 s), where the same law
    without the filter (population_step17_rest) was 6.05 %."""
    import math

    got, want, was = _population_row_again(tmp_path, "population_step17_filter", "static", 65, "population_step17_rest")
    print(f"\narm 65, static: {100 * got['p_err_ratio_10s']:.3g} % at 10 s (committed "
          f"{100 * want['p_err_ratio_10s']:.3g} %, without the filter {100 * was['p_err_ratio_10s']:.3g} %)")
    assert got["status"] == want["status"] == "ok"
    assert math.isclose(got["p_err_ratio_10s"], want["p_err_ratio_10s"], rel_tol=1e-6)
    assert got["p_err_ratio_10s"] <= 0.01 < was["p_err_ratio_10s"]


def test_the_population_baseline_rows_of_the_shipped_defaults_are_reproduced(tmp_path):
    """studies/population_baseline.yaml (Step 16: the laws with their defaults as shipped): arm 0's
    first cases computed again equal their committed rows. Bitwise on the BLAS kernels that
    computed them (OPENBLAS_CORETYPE=SkylakeX: 40 of the first 45 cases; the other 5 are arm 1,
    whose model solve_static no longer leaves on an unstable coil, 7796cf8); on other kernels to
    SAME_RUN (1e-10 to 1e-9 relative here) for the physical law's and the paper's programs; the PD's
    error grows and amplifies the rounding (1.5e-5 relative across two kernel sets), so not it."""
    import math

    import pyarrow.parquet as pq
    from soft_arm_study.cases import expand
    from soft_arm_study.run_case import run_case
    from soft_arm_study.study_file import load_study

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    study = load_study(root / "studies/population_baseline.yaml")
    committed = {r["case"]: r for r in pq.read_table(
        root / "studies/results/population_baseline/results.parquet").to_pylist()}
    picks = [("physical", "program_0.5"), ("physical", "program_1"), ("paper", "program_0.5")]
    cases = [c for c in expand(study) if c.labels["arm"] == 0
             and (c.labels["variant"], c.labels["task"]) in picks]
    assert len(cases) == 3
    for case in cases:
        got, want = run_case(study, tmp_path, case), committed[case.id]
        assert got["status"] == want["status"] == "ok"
        assert math.isclose(got["p_err_rms_rel"], want["p_err_rms_rel"], rel_tol=SAME_RUN), case.labels
