"""Gain tuning with Optuna on the runner: the tune: section's refusals, and a small tuning run end
to end (trials as tasks, the held-out score, tuning.md), resumed without running a case again."""
import subprocess
from pathlib import Path

import pytest
from soft_arm_study.study_file import StudyError, load_study

ROOT = Path(__file__).resolve().parents[4]
TUNE = ("name: t\npopulation: {size: 1, seed: 16, tasks: [static]}\n"
        "variants: {pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}}\n"
        "set: {sim.duration: 0.5}\nmetrics: [p_err_ratio, pressure_effort, t_final]\n"
        "tune:\n  trials: 2\n  objective: {metric: p_err_ratio, effort_weight: 0.1}\n"
        "  params: [{field: controller.physical.k_p, range: [0.1, 10.0], scale: log}]\n"
        "  held_out: {seed: 17, size: 1}\n")


@pytest.mark.parametrize("old, new, named", [
    ("trials: 2", "trials: 0", "tune.trials = 0"),
    ("metric: p_err_ratio,", "metric: speed,", "tune.objective.metric = 'speed'"),
    ("metric: p_err_ratio,", "metric: growth,", "not one of this study's metrics"),
    ("seed: 17", "seed: 16", "tune.held_out.seed = 16: must differ"),
    ("range: [0.1, 10.0]", "range: [10.0, 0.1]", "tune.params[0].range"),
    ("  trials: 2\n", "  trials: 2\n  budget: 4\n", "tune.budget: unknown key"),
])
def test_a_bad_tune_section_is_refused_by_name(tmp_path, old, new, named):
    f = tmp_path / "t.yaml"
    f.write_text(TUNE.replace(old, new))
    with pytest.raises(StudyError) as e:
        load_study(f)
    assert named in str(e.value)


def test_a_small_tuning_runs_judges_the_held_out_arms_and_resumes(tmp_path):
    f = tmp_path / "t.yaml"
    f.write_text(TUNE)
    cmd = [str(ROOT / "scripts/with_env.sh"), "study", str(f), "--workers", "1", "--out", str(tmp_path / "out")]
    res = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert res.returncode == 0, res.stderr[-3000:]
    # 2 trials x 1 arm, the default gains on it, the tuned and the default on 1 held-out arm
    assert "t: 5 cases run, 0 done before; 5 ok" in res.stdout, res.stdout
    md = (tmp_path / "out/tuning.md").read_text()
    assert "| tuned | " in md and "| default (the variant's own) |" in md and "held-out arms (seed 17, 1)" in md
    assert (tmp_path / "out/optuna.db").exists()
    again = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=900)
    assert again.returncode == 0 and "t: 0 cases run, 5 done before" in again.stdout, again.stdout
    assert (tmp_path / "out/tuning.md").read_text() == md
