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


def test_the_gains_study_on_the_runner_reproduces_its_table_to_the_last_digit(tmp_path):
    """studies/gains.py runs studies/gains.yaml on the runner: the paper's gains, damped and
    undamped, equal docs/gains_study.json's first row bitwise (all 18 rows did when it was ported)."""
    import json

    ref = json.loads((__import__("pathlib").Path(__file__).resolve().parents[1] / "docs/gains_study.json").read_text())
    rows = _runner_rows(tmp_path, "gains.yaml", 2)
    for r, model in zip(rows, ("paper_damped", "paper"), strict=True):
        assert r["variant"] == ref[0]["case"] == "paper gains"
        want = ref[0][model]
        assert (r["p_err_final"], r["p_err_ratio"], r["v_err_peak"]) == (want["p_err_final"], want["ratio"],
                                                                         want["v_peak"]), model


def test_the_allocation_study_on_the_runner_reproduces_its_table_to_the_last_digit(tmp_path):
    """studies/allocation.py runs studies/allocation.yaml on the runner: its first case (the
    paper's target on 1 segment) equals docs/allocation_study.json bitwise."""
    import json

    ref = json.loads((__import__("pathlib").Path(__file__).resolve().parents[1]
                      / "docs/allocation_study.json").read_text())["segments"]["paper target"]["1"]
    (r,) = _runner_rows(tmp_path, "allocation.yaml", 1)
    assert (r["variant"], r["variant_2"]) == ("paper target", "segments 1")
    assert (r["p_err_final"], r["p_err_ratio"], r["alloc_residual_median"]) == (
        ref["p_err_10s"], ref["ratio"], ref["alloc_residual_median"])


def test_the_physical_study_on_the_runner_reproduces_its_table_to_the_last_digit(tmp_path):
    """studies/physical.py runs studies/physical.yaml on the runner: its first two cases
    (silicone_hanging at 200 Hz, static, and static with the model 20 % soft and 10 % heavy, given
    as controller.model.scale) equal docs/physical_study.json's rows in every number of the table."""
    import json

    from studies.physical import study_row

    root = __import__("pathlib").Path(__file__).resolve().parents[1]
    ref = json.loads((root / "docs/physical_study.json").read_text())["rows"][:2]
    rows = [study_row(r) for r in _runner_rows(tmp_path, "physical.yaml", 2)]
    keys = ("arm", "rate_hz", "case", "p_err_0", "t_end", "blew_up_at_s", "ratio_10s", "max_ratio_last_10s",
            "rms_after_10s", "max_after_10s", "p_min_kpa", "p_max_kpa")
    for r, want in zip(rows, ref, strict=True):
        assert {k: r[k] for k in keys} == {k: want[k] for k in keys}, r["case"]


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
