"""A study's cases: the axis values of each run, from the study's design (grid, random or Latin
hypercube, seeded), each with a stable id (a hash of its overrides) that resume keys on."""
from __future__ import annotations

import hashlib
import itertools
import json
from dataclasses import dataclass, field

import numpy as np

from .study_file import Study


@dataclass(frozen=True)
class Case:
    index: int        # its place in the study (the order --limit takes)
    values: dict      # scenario field -> value (the axes of this case)
    labels: dict = field(default_factory=dict)      # a population case: the arm's columns, task, variant
    overrides: dict = field(default_factory=dict)   # the variant's scenario fields

    @property
    def id(self) -> str:
        """12 hex digits of the SHA-256 of the case's values (its row and its folder); a population
        case's also of its arm (seed, index), task and variant, a case of a list of bases of its base."""
        key = self.values if not self.labels else {
            "values": self.values, "overrides": self.overrides,
            "labels": {k: v for k, v in self.labels.items()
                       if k in ("seed", "arm", "task", "base") or k.startswith("variant")}}
        text = json.dumps(key, sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def columns(self) -> dict:
        """The case's columns in the table (the labels, then the axis values)."""
        return {**{k: v for k, v in self.labels.items() if k != "seed"}, **self.values}


def _scaled(u: np.ndarray, axis) -> np.ndarray:
    """u in [0, 1) onto the axis's range, uniformly or log-uniformly."""
    if axis.log:
        return np.exp(np.log(axis.low) + u * (np.log(axis.high) - np.log(axis.low)))
    return axis.low + u * (axis.high - axis.low)


def expand(study: Study) -> list[Case]:
    """Every case of the study, in order."""
    if not study.axes:
        rows = [{}]
    elif study.design == "grid":
        grids = np.meshgrid(*[np.arange(len(a.values)) for a in study.axes], indexing="ij")
        idx = np.stack([g.ravel() for g in grids], axis=1)
        rows = [{a.field: a.values[int(i)] for a, i in zip(study.axes, row, strict=True)} for row in idx]
    else:
        rng = np.random.default_rng(study.seed)
        n, d = study.samples, len(study.axes)
        if study.design == "random":
            u = rng.random((n, d))
        else:   # Latin hypercube: one sample in each of n strata per axis, strata shuffled per axis
            u = (np.stack([rng.permutation(n) for _ in range(d)], axis=1) + rng.random((n, d))) / n
        cols = [_scaled(u[:, j], a) for j, a in enumerate(study.axes)]
        rows = [{a.field: float(cols[j][i]) for j, a in enumerate(study.axes)} for i in range(n)]
    if study.population is None and not study.variants and not study.bases:
        return [Case(i, r) for i, r in enumerate(rows)]
    return _population_cases(study, rows)


def _population_cases(study: Study, rows: list[dict]) -> list[Case]:
    """arm x task x variant x axis row, arm by arm (a study with variants only: variant x row; with
    a list of bases: base x variant x row, base by base)."""
    from .population import population

    pop = study.population
    arms = population(pop["seed"], pop["size"]) if pop else [None]
    groups = [list(g.items()) for g in study.variants] or [[("", {})]]
    out = []
    for arm, base in itertools.product(arms, [name for name, _ in study.bases] or [None]):
        for task in (pop["tasks"] if pop else [None]):
            for combo in itertools.product(*groups):
                over, names = {}, {}
                for g, (name, values) in enumerate(combo):
                    over.update(values)
                    if name:
                        names["variant" if g == 0 else f"variant_{g + 1}"] = name
                for r in rows:
                    labels = {} if arm is None else {"seed": pop["seed"], **arm.labels(), "task": task}
                    if base is not None:
                        labels["base"] = base
                    out.append(Case(len(out), r, {**labels, **names}, dict(over)))
    return out
