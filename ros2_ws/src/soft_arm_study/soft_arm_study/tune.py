"""Gain tuning with Optuna on the study runner: each trial's cases (the training arms, with the
trial's gains) run as tasks on the same engine, and the trial's value is a named statistic of a
metric over them plus a pressure-effort term. The best gains are then judged on held-out arms (a
population of another seed), beside the variant's own (default) gains.

    tune:
      trials: 30
      seed: 0                                       # the sampler's (TPE)
      objective: {metric: p_err_ratio_10s, statistic: median, effort_weight: 0.01, failed: 10.0}
      params:
        - {field: controller.physical.k_p, range: [0.01, 10.0], scale: log}
      held_out: {seed: 17, size: 40}

The study's population (its size, seed and tasks) is the training set, its single variant the
law being tuned. Resumable: the trials live in DIR/optuna.db (SQLite) and every case's row in
DIR/cases/, so a tuning stopped half-way goes on, and no finished case runs again.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .cases import Case
from .study_file import METRICS, StudyError, axis_of, check_integer, check_mapping

TUNE_KEYS = ("trials", "seed", "objective", "params", "held_out")
OBJECTIVE_KEYS = ("metric", "statistic", "effort_weight", "failed")
STATISTICS = {"median": np.median, "mean": np.mean, "max": np.max}


def parse_tune(d, population: dict | None, variants: tuple) -> dict | None:
    """The study file's tune: section, checked (StudyError naming the field)."""
    if d is None:
        return None
    check_mapping("tune", d, TUNE_KEYS)
    if population is None or len(variants) != 1 or len(variants[0]) != 1:
        raise StudyError("tune: tunes one variant (variants: with one entry) on a population (population:)")
    check_integer("tune.trials", d.get("trials"), 1)
    check_integer("tune.seed", d.get("seed", 0), 0)
    obj = d.get("objective") or {}
    check_mapping("tune.objective", obj, OBJECTIVE_KEYS)
    metric = obj.get("metric", "p_err_ratio_10s")
    if metric not in METRICS:
        raise StudyError(f"tune.objective.metric = {metric!r}: must be one of {', '.join(METRICS)}")
    stat = obj.get("statistic", "median")
    if stat not in STATISTICS:
        raise StudyError(f"tune.objective.statistic = {stat!r}: must be one of {', '.join(STATISTICS)}")
    numbers = {}
    for key, default in (("effort_weight", 0.0), ("failed", 10.0)):
        v = obj.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
            raise StudyError(f"tune.objective.{key} = {v!r}: must be a finite number >= 0")
        numbers[key] = float(v)
    params = d.get("params")
    if not isinstance(params, list) or not params:
        raise StudyError(f"tune.params = {params!r}: a non-empty list of {{field, range, scale}}")
    axes = tuple(axis_of(f"tune.params[{i}]", p, "random") for i, p in enumerate(params))
    held = d.get("held_out") or {}
    check_mapping("tune.held_out", held, ("seed", "size"))
    check_integer("tune.held_out.seed", held.get("seed"), 0)
    check_integer("tune.held_out.size", held.get("size"), 1)
    if held["seed"] == population["seed"]:
        raise StudyError(f"tune.held_out.seed = {held['seed']!r}: must differ from population.seed (held out)")
    return {"trials": d["trials"], "seed": d.get("seed", 0), "metric": metric, "statistic": stat, **numbers,
            "params": axes, "held_out": dict(held)}


def _cases(study, seed: int, size: int, values: dict, start: int) -> list[Case]:
    from .population import population

    (name, over), = study.variants[0].items()
    out = []
    for arm in population(seed, size):
        for task in study.population["tasks"]:
            labels = {"seed": seed, **arm.labels(), "task": task, "variant": name}
            out.append(Case(start + len(out), dict(values), labels, dict(over)))
    return out


def objective_of(tune: dict, rows: list[dict]) -> float:
    """The statistic of the metric over the rows (a failed case counts as `failed`), plus
    effort_weight times the median pressure effort."""
    vals = [r[tune["metric"]] if r["status"] == "ok" and math.isfinite(r.get(tune["metric"], math.nan))
            else tune["failed"] for r in rows]
    effort = [r.get("pressure_effort", math.nan) for r in rows if r["status"] == "ok"]
    effort = [e for e in effort if math.isfinite(e)]
    return float(STATISTICS[tune["statistic"]](vals)) + tune["effort_weight"] * (float(np.median(effort))
                                                                                 if effort else 1.0)


def run_tuning(study, out: Path, engine, results, bar) -> dict:
    """The trials, then the held-out score; returns the report's figures."""
    import optuna

    from .run_case import lost_row, run_case

    tune = study.tune
    done = {r["case"]: r for r in results.rows()}

    def evaluate(cases):
        rows, todo = [], []
        for c in cases:
            if c.id in done:
                rows.append(done[c.id])
            else:
                todo.append(c)
        for case, row in engine.map(run_case, todo, study, out):
            if isinstance(row, BaseException):   # an error row, as in a study: it counts as `failed`
                row = lost_row(study, case, row)
            results.add(row)
            done[row["case"]] = row
            rows.append(row)
            bar.update(1)
        return rows

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    storage = f"sqlite:///{(Path(out) / 'optuna.db').resolve()}"
    sampler = optuna.samplers.TPESampler(seed=tune["seed"])
    opt = optuna.create_study(study_name=study.name, storage=storage, sampler=sampler, direction="minimize",
                              load_if_exists=True)
    pop = study.population

    def trial_fn(trial):
        values = {}
        for a in tune["params"]:
            values[a.field] = trial.suggest_float(a.field, a.low, a.high, log=a.log)
        rows = evaluate(_cases(study, pop["seed"], pop["size"], values, 0))
        return objective_of(tune, rows)

    finished = sum(1 for t in opt.trials if t.state == optuna.trial.TrialState.COMPLETE)
    if finished < tune["trials"]:
        opt.optimize(trial_fn, n_trials=tune["trials"] - finished)
    best = dict(opt.best_params)
    held = tune["held_out"]
    tuned = evaluate(_cases(study, held["seed"], held["size"], best, 0))
    default = evaluate(_cases(study, held["seed"], held["size"], {}, 0))
    train_default = evaluate(_cases(study, pop["seed"], pop["size"], {}, 0))
    trials = [{"number": t.number, "value": t.value, **t.params} for t in opt.trials
              if t.state == optuna.trial.TrialState.COMPLETE]
    return {"best": best, "best_value": opt.best_value, "trials": trials,
            "held_out_tuned": objective_of(tune, tuned), "held_out_default": objective_of(tune, default),
            "train_default": objective_of(tune, train_default), "rows": {"tuned": tuned, "default": default}}


def report(study, fig: dict) -> str:
    """tuning.md: the best gains, the objective on the training and the held-out arms, each trial."""
    from .population_report import criteria_of

    tune, held = study.tune, study.tune["held_out"]
    crit = {}
    for name, rows in fig["rows"].items():
        for r in rows:
            for c, holds in criteria_of(r).items():
                if c in ("no_growth", "static") and not r.get("t_final", 0.0) >= 30.0 - 1e-9:
                    continue   # growth is judged over 20-30 s: not on a shorter run
                h, n = crit.setdefault((c, name), (0, 0))
                crit[(c, name)] = (h + bool(holds), n + 1)
    med = {name: float(np.median([r[tune["metric"]] if r["status"] == "ok" else math.nan for r in rows]))
           for name, rows in fig["rows"].items()}
    pop = study.population
    lines = [f"# Tuning {study.name}", "", study.description or "", "",
             f"Objective: the {tune['statistic']} of `{tune['metric']}` over the training arms (seed {pop['seed']}, "
             f"{pop['size']} arms, tasks {', '.join(pop['tasks'])}; a failed case counts {tune['failed']:g}) "
             f"+ {tune['effort_weight']:g} x the median pressure effort. {len(fig['trials'])} trials (TPE, seed "
             f"{tune['seed']}).", "",
             "| gains | " + " | ".join(a.field for a in tune["params"]) + " | objective, training arms "
             f"| objective, held-out arms (seed {held['seed']}, {held['size']}) | median {tune['metric']}, held out |",
             "|---|" + "---|" * (len(tune["params"]) + 3),
             "| default (the variant's own) | " + " | ".join("-" for _ in tune["params"])
             + f" | {fig['train_default']:.4g} | {fig['held_out_default']:.4g} | {med['default']:.4g} |",
             "| tuned | " + " | ".join(f"{fig['best'][a.field]:.4g}" for a in tune["params"])
             + f" | {fig['best_value']:.4g} | {fig['held_out_tuned']:.4g} | {med['tuned']:.4g} |", ""]
    if crit:
        lines += ["Held-out arms that hold each criterion (docs/population.md):", "",
                  "| criterion | default | tuned |", "|---|---|---|"]
        for c in dict.fromkeys(c for c, _ in crit):
            cells = []
            for name in ("default", "tuned"):
                h, n = crit.get((c, name), (0, 0))
                cells.append(f"{100.0 * h / n:.1f} % ({h}/{n})" if n else "-")
            lines.append(f"| {c} | " + " | ".join(cells) + " |")
        lines.append("")
    lines += ["| trial | objective | " + " | ".join(a.field for a in tune["params"]) + " |",
              "|---|---|" + "---|" * len(tune["params"])]
    for t in fig["trials"]:
        lines.append(f"| {t['number']} | {t['value']:.4g} | " + " | ".join(f"{t[a.field]:.4g}" for a in tune["params"])
                     + " |")
    return "\n".join(lines) + "\n"
