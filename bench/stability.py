"""Benchmark of the stability limit (soft_arm_model/stability.py): the O(N) path (coloured
Jacobian, LAPACK's banded solver for the top eigenvalue) against a dense eigenvalue solve of the
same Jacobian, on the silicone rod of the cantilever case, and their relative difference."""
from __future__ import annotations

import math

from soft_arm_model import stability
from soft_arm_model.rod_params import MAX_NODES, RodParams

from .common import repeat, save, timed

DENSE_UP_TO = 801   # a 2400 x 2400 dense solve; 2001 nodes would take about a minute


def omega(params: RodParams, dense: bool) -> float:
    """omega_max by the banded path or the dense one (uncached)."""
    old = stability.DENSE_BELOW
    stability.DENSE_BELOW = math.inf if dense else 0
    try:
        return stability.max_frequency.__wrapped__(params)
    finally:
        stability.DENSE_BELOW = old


def run(repeats: int = 5) -> None:
    rows = []
    for n in (101, 401, 801, MAX_NODES):
        p = RodParams.physical(n_nodes=n, length=0.25, density=1070.0, youngs_modulus=1e6, radius=0.01)
        banded = repeat(lambda p=p: timed(omega, p, False), repeats)
        row = {"n": n, "banded": banded}
        if n <= DENSE_UP_TO:
            dense = repeat(lambda p=p: timed(omega, p, True), max(1, repeats // 2))
            row.update(dense=dense, ratio=dense["median"] / banded["median"],
                       rel=abs(omega(p, False) / omega(p, True) - 1.0))
        rows.append(row)
        print(f"  stability limit N = {n}: banded {banded['median']:.4f} s"
              + (f", dense {row['dense']['median']:.3f} s, rel. difference {row['rel']:.1e}" if "dense" in row else ""),
              flush=True)
    save("Stability limit in O(N) (stability.max_frequency)", rows,
         [("n", "N"), ("banded", "banded top eigenvalue [s], median (min-max)"),
          ("dense", "dense solve of the same Jacobian [s]"), ("ratio", "dense / banded"),
          ("rel", "relative difference of omega_max")],
         notes=f"Silicone rod L = 0.25 m, r = 1 cm, E = 1 MPa; both include the coloured Jacobian (15 evaluations "
               f"of the accelerations). {repeats} banded and {max(1, repeats // 2)} dense runs per N in one process. "
               f"N above {MAX_NODES} is refused (soft_arm_model.rod_params.MAX_NODES).")
