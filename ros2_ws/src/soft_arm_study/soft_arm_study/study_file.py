"""The study file (YAML): a base scenario, axes over any scenario field, the metrics, the run mode.

    name: gains_grid
    base: paper_damped               # a bundled scenario, or a YAML path (relative to this file);
                                     # a list of them: every case on each (the column `base`)
    set: {sim.duration: 2.0}         # --set overrides of every case
    design: grid                     # grid: the product of each axis's values;
                                     # random | lhs: `samples` draws over each axis's range (seeded)
    samples: 20                      # random | lhs only
    seed: 0
    axes:
      - {field: controller.outer.k_p, values: [2.0, 4.0, 8.0]}           # grid
      - {field: rod.youngs_modulus, range: [5.0e4, 2.0e6], scale: log}    # random | lhs
    metrics: [p_err_ratio, v_err_peak]
    criteria: {p_err_ratio: 0.01}    # the summary gives the share of cases at or below each bound
    mode: in_process                 # or graph: launch_graph per case (the node graph)
    time_limit: 300                  # [s] wall per case; past it the case is a `timeout` row

A population study takes its arms from the generator (population.py) in place of `base`, and
named `variants` (each a set of overrides, e.g. a control law with its gains; a list of such
groups runs their product, the names in the columns variant, variant_2, ...); axes are then
optional. Its cases are every arm x task x variant x axis value, arm by arm (so --limit K runs
whole arms first):
    population: {size: 200, seed: 16, tasks: [static, program_0.5, program_1]}
    variants:
      physical: {controller.law: physical}
      pd: {controller.law: pcc, controller.physical.k_p: 1.0, controller.physical.k_d: 0.02}

Every case is a complete scenario: the base with `set` and the case's axis values as --set
overrides, checked by the scenario layer (soft_arm_bringup.scenario) before any case runs.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

from soft_arm_common.errors import ParameterError

DESIGNS = ("grid", "random", "lhs")
MODES = ("in_process", "graph")
# What a case reports (soft_arm_control.metrics: tracking and outer_loop; in graph mode the same
# names from launch_graph's metrics.json).
METRICS = ("p_err_0", "p_err_final", "p_err_ratio", "v_err_peak", "v_err_final", "p_err_ratio_10s",
           "p_err_ratio_max_last_10s", "residual_median", "residual_p99", "solve_time_median", "solve_time_p99",
           "outer_not_ok", "t_final",
           # in process only (soft_arm_control.metrics: growth, late, motion, pressure_use)
           "growth", "p_err_rms_after_10s", "p_err_max_after_10s", "p_err_rms_rel", "motion_amplitude",
           "pressure_min", "pressure_max", "pressure_low", "pressure_high", "at_p_max_share", "pressure_effort",
           "pressure_rms", "saturated_share", "alloc_residual_median",
           # with estimation.enabled (soft_arm_control.metrics.estimation)
           "estimation_p_rms_mm", "estimation_theta_rms_mrad", "estimation_tip_median_mm", "estimation_tip_p95_mm")
KEYS = ("name", "description", "base", "set", "design", "samples", "seed", "axes", "metrics", "criteria", "mode",
        "time_limit", "population", "variants", "tune")
POPULATION_KEYS = ("size", "seed", "tasks")


class StudyError(ParameterError):
    """A study file that cannot be run; the message names the field and the value."""


@dataclass(frozen=True)
class Axis:
    """One scenario field the study varies: explicit `values` (grid) or a `range` [low, high]
    sampled uniformly, or log-uniformly with scale: log (random, lhs)."""

    field: str
    values: tuple = ()
    low: float | None = None
    high: float | None = None
    log: bool = False


@dataclass(frozen=True)
class Study:
    name: str
    base: Path
    axes: tuple
    metrics: tuple
    design: str = "grid"
    samples: int = 0
    seed: int = 0
    mode: str = "in_process"
    time_limit: float = 300.0
    set: dict = field(default_factory=dict)
    description: str = ""
    path: Path | None = None
    criteria: dict = field(default_factory=dict)   # metric -> the bound a case meets at or below
    population: dict | None = None                  # {size, seed, tasks} (population.py), or None
    variants: tuple = ()                            # groups of {name: {scenario field: value}}
    tune: dict | None = None                        # tune.py: the Optuna tuning, or None
    bases: tuple = ()                               # base: a list: ((name, path), ...), the column `base`


def _number(value, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise StudyError(f"{where} = {value!r}: must be a finite number")
    return float(value)


def _axis(i: int, d, design: str) -> Axis:
    return axis_of(f"axes[{i}]", d, design)


def axis_of(where: str, d, design: str) -> Axis:
    """An axis (or a tuned parameter) at `where` in the study file, checked."""
    if not isinstance(d, dict) or not isinstance(d.get("field"), str) or "." not in d["field"]:
        raise StudyError(f"{where} = {d!r}: must be a mapping with field: <section>.<key> (a scenario field)")
    unknown = sorted(set(d) - {"field", "values", "range", "scale"})
    if unknown:
        raise StudyError(f"{where}.{unknown[0]}: unknown key (known: field, values, range, scale)")
    if design == "grid":
        values = d.get("values")
        if not isinstance(values, list) or not values:
            raise StudyError(f"{where}.values = {values!r}: a grid axis needs a non-empty list of values")
        return Axis(d["field"], tuple(values))
    rng = d.get("range")
    if not (isinstance(rng, list) and len(rng) == 2):
        raise StudyError(f"{where}.range = {rng!r}: a {design} axis needs range: [low, high]")
    low, high = (_number(v, f"{where}.range") for v in rng)
    scale = d.get("scale", "linear")
    if scale not in ("linear", "log"):
        raise StudyError(f"{where}.scale = {scale!r}: must be linear or log")
    if not low < high or (scale == "log" and low <= 0):
        extra = " and low > 0 (log)" if scale == "log" else ""
        raise StudyError(f"{where}.range = {rng!r}: must have low < high{extra}")
    return Axis(d["field"], (), low, high, scale == "log")


def load_study(path: Path) -> Study:
    """The study in the YAML file at path, checked field by field (StudyError naming the first
    bad one). The scenario layer's strict reader: aliases and duplicate keys are refused."""
    from soft_arm_bringup.launch_graph import resolve
    from soft_arm_bringup.scenario import read_yaml

    path = Path(path)
    data = read_yaml(path)
    if not isinstance(data, dict):
        raise StudyError(f"{path}: a study file is a mapping (name, base, axes, metrics, ...)")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise StudyError(f"{path}: {unknown[0]}: unknown key (known: {', '.join(KEYS)})")
    name = data.get("name") or path.stem
    from soft_arm_bringup.scenario import check_name
    check_name(str(name))
    population = _population(data.get("population"))
    variants = _variants(data.get("variants"))
    base = data.get("base")
    bases = ()
    if population is not None:
        if base is not None:
            raise StudyError(f"base = {base!r}: a population study takes its arms from population:, not a base")
        base_path = Path("population")
    else:
        names = base if isinstance(base, list) else [base]
        if not names or any(not isinstance(b, str) or not b for b in names) or len(set(names)) < len(names):
            raise StudyError(f"base = {base!r}: a bundled scenario name or a YAML path, or a list of distinct ones")
        paths = []
        for b in names:
            local = (path.parent / b)
            paths.append(local if local.is_file() else resolve(b))
        base_path = paths[0]
        if isinstance(base, list):
            bases = tuple(zip(names, paths, strict=True))
    design = data.get("design", "grid")
    if design not in DESIGNS:
        raise StudyError(f"design = {design!r}: must be one of {', '.join(DESIGNS)}")
    samples = data.get("samples", 0)
    if design != "grid" and (isinstance(samples, bool) or not isinstance(samples, int) or samples < 1):
        raise StudyError(f"samples = {samples!r}: a {design} design needs an integer number of samples >= 1")
    seed = data.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise StudyError(f"seed = {seed!r}: must be an integer >= 0")
    axes = data.get("axes")
    if axes is None and (population is not None or variants):
        axes = []
    elif not isinstance(axes, list) or not axes:
        raise StudyError(f"axes = {axes!r}: a non-empty list of axes")
    axes = tuple(_axis(i, a, design) for i, a in enumerate(axes))
    fields = [a.field for a in axes]
    if len(set(fields)) != len(fields):
        raise StudyError(f"axes: field {next(f for f in fields if fields.count(f) > 1)!r} appears twice")
    metrics = data.get("metrics", ["p_err_ratio"])
    if not isinstance(metrics, list) or not metrics or any(m not in METRICS for m in metrics):
        bad = metrics if not isinstance(metrics, list) else next((m for m in metrics if m not in METRICS), metrics)
        raise StudyError(f"metrics: {bad!r}: each must be one of {', '.join(METRICS)}")
    mode = data.get("mode", "in_process")
    if mode not in MODES:
        raise StudyError(f"mode = {mode!r}: must be one of {', '.join(MODES)}")
    time_limit = _number(data.get("time_limit", 300.0), "time_limit")
    if time_limit <= 0:
        raise StudyError(f"time_limit = {time_limit!r}: must be > 0 [s]")
    criteria = data.get("criteria") or {}
    if not isinstance(criteria, dict):
        raise StudyError(f"criteria = {criteria!r}: a mapping of metrics to bounds")
    for m, bound in criteria.items():
        if m not in metrics:
            raise StudyError(f"criteria.{m}: not one of this study's metrics ({', '.join(metrics)})")
        _number(bound, f"criteria.{m}")
    overrides = data.get("set") or {}
    if not isinstance(overrides, dict):
        raise StudyError(f"set = {overrides!r}: a mapping of scenario fields to values")
    from .tune import parse_tune

    tune = parse_tune(data.get("tune"), population, variants)
    if tune is not None and tune["metric"] not in metrics:
        raise StudyError(f"tune.objective.metric = {tune['metric']!r}: not one of this study's metrics "
                         f"({', '.join(metrics)})")
    if population is not None and mode != "in_process":
        raise StudyError(f"mode = {mode!r}: a population study runs in_process (its arms are no files)")
    if population is not None and design != "grid":
        raise StudyError(f"design = {design!r}: a population study's axes are a grid (the arms are its samples)")
    return Study(str(name), base_path, axes, tuple(metrics), design, int(samples), seed, mode, time_limit,
                 dict(overrides), str(data.get("description", "")), path,
                 {m: float(b) for m, b in criteria.items()}, population, variants, tune, bases)


def check_mapping(where: str, d, keys: tuple) -> None:
    """StudyError unless d is a mapping of some of `keys` (naming the first unknown one)."""
    if not isinstance(d, dict):
        raise StudyError(f"{where} = {d!r}: a mapping with {', '.join(keys)}")
    unknown = sorted(set(d) - set(keys))
    if unknown:
        raise StudyError(f"{where}.{unknown[0]}: unknown key (known: {', '.join(keys)})")


def check_integer(where: str, value, low: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise StudyError(f"{where} = {value!r}: must be an integer >= {low}")
    return value


def _population(d) -> dict | None:
    """population: {size, seed, tasks} checked (None: not a population study)."""
    from .population import TASKS

    if d is None:
        return None
    check_mapping("population", d, POPULATION_KEYS)
    size, seed = d.get("size"), d.get("seed", 0)
    for key, value, low in (("size", size, 1), ("seed", seed, 0)):
        check_integer(f"population.{key}", value, low)
    tasks = d.get("tasks", ["static"])
    if not isinstance(tasks, list) or not tasks or any(t not in TASKS for t in tasks) or len(set(tasks)) < len(tasks):
        raise StudyError(f"population.tasks = {tasks!r}: a list of distinct tasks out of {', '.join(TASKS)}")
    return {"size": size, "seed": seed, "tasks": list(tasks)}


def _variants(d) -> tuple:
    """variants: {name: {scenario field: value}}, or a list of such groups (their product), checked
    (): none). A field is <section>.<key>, or a whole <section> given as a mapping."""
    if d is None:
        return ()
    groups = d if isinstance(d, list) else [d]
    out = []
    for g, group in enumerate(groups):
        where = "variants" if not isinstance(d, list) else f"variants[{g}]"
        if not isinstance(group, dict) or not group:
            raise StudyError(f"{where} = {group!r}: a mapping of names to mappings of scenario fields to values")
        for name, over in group.items():
            if not isinstance(name, str) or not name:
                raise StudyError(f"{where}: name {name!r}: must be a non-empty string")
            if not isinstance(over, dict) or any(not isinstance(k, str) or ("." not in k and not isinstance(v, dict))
                                                 for k, v in over.items()):
                raise StudyError(f"{where}.{name} = {over!r}: a mapping of <section>.<key> fields (or whole "
                                 f"<section>s, as mappings) to values")
        out.append({name: dict(over) for name, over in group.items()})
    return tuple(out)
