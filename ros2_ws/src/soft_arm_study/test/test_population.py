"""The population of arms: seeded, within the documented ranges, physically consistent (upright
arms stand), every arm a scenario the scenario layer accepts; a population study's cases, its
criteria, and a small one run end to end through the CLI."""
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from soft_arm_study.cases import expand
from soft_arm_study.population import MAX_ELEMENTS, TASKS, buckling_length, draw_arm, n_nodes_for, population
from soft_arm_study.population_report import cause_of, criteria_of, failure_list, failures, quartiles, tables
from soft_arm_study.study_file import StudyError, load_study

ROOT = Path(__file__).resolve().parents[4]


def test_an_arm_depends_on_its_seed_and_index_only():
    assert population(16, 5) == population(16, 200)[:5]
    assert draw_arm(16, 3) == population(16, 4)[3] and draw_arm(17, 3) != draw_arm(16, 3)


def test_every_arm_lies_in_the_documented_ranges_and_upright_arms_stand():
    arms = population(16, 200)
    for a in arms:
        assert 0.05e6 <= a.youngs_modulus <= 2e6 and 1000 <= a.density <= 1250 and 0.45 <= a.poisson_ratio <= 0.5
        assert 0.005 <= a.radius <= 0.025 and 0.15 <= a.length <= 0.6 and 10 <= a.length / a.radius <= 60
        assert 3 <= a.n_segments <= 10 and 0.3 * a.radius <= a.offset <= 0.8 * a.radius
        chamber = math.sqrt(a.area / math.pi)   # its radius: off the axis and inside the rod
        assert chamber < a.offset and a.offset + chamber < a.radius
        assert 20e3 <= a.p_max <= 150e3 and (a.p_min == 0 or -80e3 <= a.p_min <= -20e3)
        assert 0.05 <= a.viscous <= 2 and 0 <= a.kelvin_voigt <= 2e-4 and a.rate in (50, 100, 200)
        assert 0.01 <= a.actuator_tau <= 0.06 and 0.8 <= a.model_e_ratio <= 1.2 and 0.9 <= a.model_rho_ratio <= 1.1
        assert a.n_nodes == n_nodes_for(a.length, a.radius, a.n_segments) <= MAX_ELEMENTS + 1
        if a.orientation == "upright":
            assert a.length < 0.7 * buckling_length(a.youngs_modulus, a.density, a.radius)
    vacuum = sum(a.p_min < 0 for a in arms)
    assert 70 <= vacuum <= 130   # about half (binomial(200, 1/2): 4.2 sigma)
    for o in ("hanging", "sideways", "upright"):
        assert 40 <= sum(a.orientation == o for a in arms) <= 95
    # E log-uniform: the log's mean at the middle (3.3 sigma), over the arms that need not stand (an
    # upright arm is redrawn until it stands, which favours the stiff ones)
    e = np.log([a.youngs_modulus for a in arms if a.orientation != "upright"])
    assert abs(e.mean() - 0.5 * (math.log(0.05e6) + math.log(2e6))) < 0.3


def test_greenhills_self_buckling_length():
    """(7.837 E I / q)^(1/3) with q = rho g A, against the definition for a steel rod, and a
    silicone rod of 1 MPa, rho 1070, r = 1 cm: 0.265 m (silicone_hanging's 0.5 m arm cannot stand)."""
    e, rho, r, g = 200e9, 7850.0, 0.005, 9.81
    q, inertia = rho * g * math.pi * r**2, math.pi * r**4 / 4
    assert buckling_length(e, rho, r) == pytest.approx((7.837 * e * inertia / q) ** (1 / 3), rel=1e-12)
    assert buckling_length(1e6, 1070.0, 0.01) == pytest.approx(0.2652, abs=1e-3)


def test_every_arm_and_task_is_a_scenario_the_scenario_layer_accepts():
    from soft_arm_bringup.scenario import load_scenario

    for a in population(16, 40):
        for task in TASKS:
            sc = load_scenario(a.scenario(task))
            assert sc.rod.n_nodes == a.n_nodes and sc.sim.control_period == 1.0 / a.rate


def _study(tmp_path, text, name="pop.yaml"):
    f = tmp_path / name
    f.write_text(text)
    return load_study(f)


POP = ("name: pop\npopulation: {size: 3, seed: 16, tasks: [static, program_1]}\n"
       "variants:\n  physical: {controller.law: physical}\n  pd: {controller.law: pcc}\n"
       "metrics: [p_err_ratio, p_err_rms_rel, growth, at_p_max_share]\n")


def test_a_population_study_runs_arm_by_arm_over_tasks_and_variants(tmp_path):
    cases = expand(_study(tmp_path, POP))
    assert len(cases) == 3 * 2 * 2 and len({c.id for c in cases}) == 12
    assert [(c.labels["arm"], c.labels["task"], c.labels["variant"]) for c in cases[:4]] == [
        (0, "static", "physical"), (0, "static", "pd"), (0, "program_1", "physical"), (0, "program_1", "pd")]
    assert cases[1].overrides == {"controller.law": "pcc"}
    assert [c.id for c in expand(_study(tmp_path, POP, "again.yaml"))] == [c.id for c in cases]


@pytest.mark.parametrize("text, named", [
    (POP.replace("size: 3", "size: 0"), "population.size = 0"),
    (POP.replace("tasks: [static, program_1]", "tasks: [walk]"), "population.tasks = ['walk']"),
    (POP.replace("seed: 16,", "seed: 16, arms: 4,"), "population.arms: unknown key"),
    (POP + "base: paper_damped\n", "base = 'paper_damped': a population study"),
    (POP + "mode: graph\n", "mode = 'graph': a population study runs in_process"),
    (POP.replace("  pd: {controller.law: pcc}", "  pd: {law: pcc}"), "variants.pd = {'law': 'pcc'}"),
])
def test_a_bad_population_study_is_refused_by_name(tmp_path, text, named):
    with pytest.raises(StudyError) as e:
        _study(tmp_path, text)
    assert named in str(e.value)


def test_the_criteria_of_a_row():
    static = {"status": "ok", "task": "static", "p_err_ratio_10s": 0.005, "p_err_ratio_max_last_10s": 0.0052,
              "at_p_max_share": 0.0}
    assert criteria_of(static) == {"settles": True, "no_growth": True, "in_bounds": True, "static": True}
    grows = {**static, "p_err_ratio_max_last_10s": 0.02}
    assert criteria_of(grows)["no_growth"] is False and criteria_of(grows)["static"] is False
    tiny = {**static, "p_err_ratio_10s": 1e-5, "p_err_ratio_max_last_10s": 5e-4}   # under the 0.1 % floor
    assert criteria_of(tiny)["no_growth"] is True
    assert criteria_of({**static, "at_p_max_share": 0.2})["in_bounds"] is False
    assert criteria_of({**static, "status": "blew_up"})["static"] is False
    dyn = {"status": "ok", "task": "program_0.5", "p_err_rms_rel": 0.09}
    assert criteria_of(dyn) == {"dynamic_0.5": True}
    assert criteria_of({**dyn, "task": "program_1", "p_err_rms_rel": 0.16}) == {"dynamic_1": False}
    arm = {"orientation": "upright", "vacuum": True, "rate": 50, "damping_decade": -1, "model_e_error": 0.15}
    rows = [{**static, **arm, "arm": 0, "variant": "a"}, {**grows, **arm, "arm": 1, "variant": "a"}]
    text = tables(rows)
    assert "| static | 50.0 % (1/2) |" in text and "| orientation: upright | 50.0 % (1/2) |" in text
    # quartiles of 0.5 and 1.0 % at 10 s (linear interpolation): 0.625 / 0.75 / 0.875 %
    ratio = [{**static, **arm, "arm": k, "variant": "a", "p_err_ratio_10s": x} for k, x in enumerate((0.005, 0.01))]
    failed = {**static, **arm, "arm": 2, "variant": "a", "status": "blew_up", "p_err_ratio_10s": 9.0}
    assert "| a | 0.625 / 0.75 / 0.875 % | - | - | - |" in quartiles(ratio + [failed])


def test_a_small_population_study_runs_through_the_cli(tmp_path):
    f = tmp_path / "pop.yaml"
    f.write_text(POP.replace("size: 3", "size: 1") + "set: {sim.duration: 2.5}\n")
    res = subprocess.run([str(ROOT / "scripts/with_env.sh"), "study", str(f), "--workers", "1", "--out",
                          str(tmp_path / "out")], cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    assert "pop: 4 cases run, 0 done before; 4 ok" in res.stdout
    import pyarrow.parquet as pq

    rows = pq.read_table(tmp_path / "out/results.parquet").to_pylist()
    assert [(r["arm"], r["task"], r["variant"]) for r in rows] == [
        (0, "static", "physical"), (0, "static", "pd"), (0, "program_1", "physical"), (0, "program_1", "pd")]
    arm = draw_arm(16, 0)
    assert rows[0]["youngs_modulus"] == arm.youngs_modulus and rows[0]["orientation"] == arm.orientation
    assert math.isnan(rows[0]["p_err_rms_rel"]) and math.isfinite(rows[2]["p_err_rms_rel"])
    assert math.isnan(rows[2]["p_err_ratio"]) and rows[0]["p_err_ratio"] > 0   # a program starts on the arm
    summary = (tmp_path / "out/summary.md").read_text()
    assert "| criterion | physical | pd |" in summary and "| dynamic_1 |" in summary
    listed = (tmp_path / "out/failures.md").read_text()   # a 2.5 s static run cannot have settled at 10 s
    failing = [r for r in rows if cause_of(r) is not None]
    assert failing and all(f"| {r['variant']} | {r['task']} | 0 |" in listed for r in failing)


def test_every_failure_has_its_cause():
    arm = {"orientation": "sideways", "vacuum": False, "p_min": 0.0, "viscous": 0.08, "rate": 100,
           "damping_decade": -2, "model_e_error": -0.12, "variant": "a"}
    static = {**arm, "status": "ok", "task": "static", "p_err_ratio_10s": 0.005, "p_err_ratio_max_last_10s": 0.004,
              "at_p_max_share": 0.0}
    assert cause_of(static) is None
    cases = {   # the row's changes -> its cause, and a figure the cause gives
        "failed run": ({"status": "blew_up", "error": "non-finite state at t = 3 s"}, "non-finite state"),
        "pinned": ({"p_err_ratio_10s": 0.3, "p_err_ratio_max_last_10s": 0.9, "at_p_max_share": 0.25}, "25.0 %"),
        "grows": ({"p_err_ratio_10s": 0.02, "p_err_ratio_max_last_10s": 0.05}, "2.5 x"),
        "slow": ({"p_err_ratio_10s": 0.04, "p_err_ratio_max_last_10s": 0.04 * math.exp(-1.0)}, "decay about 0.1 1/s"),
        "floor": ({"p_err_ratio_10s": 0.04, "p_err_ratio_max_last_10s": 0.041}, "4 % at 10 s"),
    }
    rows = [{**static, "arm": 0}]
    for k, (cause, (change, figure)) in enumerate(cases.items(), start=1):
        row = {**static, **change, "arm": k}
        found = cause_of(row)
        assert found[0] == cause and figure in found[1], (cause, found)
        rows.append(row)
    dyn = {**arm, "status": "ok", "task": "program_0.5", "p_err_rms_rel": 0.25, "at_p_max_share": 0.0, "arm": 9}
    assert cause_of(dyn) == ("lags", "RMS ||p~|| 25 % of the amplitude (bound 10 %)")
    assert cause_of({**dyn, "p_err_rms_rel": 0.05}) is None
    assert cause_of({**dyn, "at_p_max_share": 0.02})[0] == "pinned"
    assert cause_of({**static, "task": "program_7"}) is None   # a task without a criterion
    text = failures(rows + [dyn])
    assert "| slow | 1 |" in text and "| lags | 1 |" in text and "| floor | 1 |" in text
    listed = failure_list(rows + [dyn]).splitlines()
    assert len(listed) == 2 + 6   # a header and a row for each failing case, the holding one left out
    assert listed[2].startswith("| a | program_0.5 | 9 | sideways | 0 kPa | 0.08 | 100 | -12 % | lags |")
    assert [line.split(" | ")[8] for line in listed[3:]] == list(cases)   # by cause, in CAUSES' order


def test_an_arm_prints_as_a_scenario_file(tmp_path):
    res = subprocess.run([sys.executable, "-m", "soft_arm_study.population", "--seed", "16", "--index", "3"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 0, res.stderr
    f = tmp_path / "arm.yaml"
    f.write_text(res.stdout)
    from soft_arm_bringup.scenario import load_scenario

    assert load_scenario(f).sections["rod"]["youngs_modulus"] == draw_arm(16, 3).youngs_modulus
    bad = subprocess.run([sys.executable, "-m", "soft_arm_study.population", "--task", "walk"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and "task = 'walk'" in bad.stderr


def test_an_arm_under_the_physical_law_alone_runs_the_design_the_population_judged():
    """A population arm with `controller.law: physical` and nothing else is, setting for setting,
    the law the population studies of the held-out seeds judged (population_vented_seed17's and
    _seed18's variant: design adaptive, Step 17's 13 settings with adapt 2 s, with
    allocation.design_weight at_p_min); design: adaptive is population_step17_adapt_seed18's,
    pinned to it (no at_p_min); design: step17 is population_step17_filter's 13 settings, pinned
    to it; and Step 10's law with controller.physical.design: step10 (the rows of the baselines)."""
    from soft_arm_bringup.scenario import load_scenario

    judged = {}
    for name in ("population_vented_seed17", "population_vented_seed18", "population_step17_adapt_seed18",
                 "population_step17_filter"):
        (_, judged[name]), = load_study(ROOT / "studies" / f"{name}.yaml").variants[0].items()
    assert judged["population_vented_seed17"] == judged["population_vented_seed18"]

    def settings(sections):   # the scenario less the design's name, which says where they came from
        physical = {k: v for k, v in sections["controller"]["physical"].items() if k != "design"}
        return {**sections, "controller": {**sections["controller"], "physical": physical}}

    for task in TASKS:
        arm = draw_arm(18, 7).scenario(task)
        default = load_scenario(arm, {"controller.law": "physical"}).sections
        assert settings(default) == settings(load_scenario(arm, judged["population_vented_seed18"]).sections)
        assert default["controller"]["physical"]["adapt"] == 2.0
        assert default["allocation"]["design_weight"] == "at_p_min"
        adaptive = load_scenario(arm, judged["population_step17_adapt_seed18"]).sections
        assert adaptive["controller"]["physical"]["adapt"] == 2.0 and "design_weight" not in adaptive["allocation"]
        pinned = load_scenario(arm, judged["population_step17_filter"]).sections["controller"]["physical"]
        assert pinned["design"] == "step17" and "adapt" not in pinned   # its rows: Step 17's law, no estimate
        step10 = load_scenario(arm, {"controller.physical.design": "step10"}).sections
        assert step10["controller"]["physical"] == {"design": "step10"} and "preflight" not in step10
