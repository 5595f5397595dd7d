"""A study's cases: the axis values of each run, from the study's design (grid, random or Latin
hypercube, seeded), each with a stable id (a hash of its overrides) that resume keys on."""
from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass

import numpy as np

from .study_file import Study


@dataclass(frozen=True)
class Case:
    index: int        # its place in the study (the order --limit takes)
    values: dict      # scenario field -> value (the axes of this case)

    @property
    def id(self) -> str:
        """12 hex digits of the SHA-256 of the case's values (its row and its folder)."""
        text = json.dumps(self.values, sort_keys=True, default=float)
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def _scaled(u: np.ndarray, axis) -> np.ndarray:
    """u in [0, 1) onto the axis's range, uniformly or log-uniformly."""
    if axis.log:
        return np.exp(np.log(axis.low) + u * (np.log(axis.high) - np.log(axis.low)))
    return axis.low + u * (axis.high - axis.low)


def expand(study: Study) -> list[Case]:
    """Every case of the study, in order."""
    if study.design == "grid":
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
    return [Case(i, r) for i, r in enumerate(rows)]
