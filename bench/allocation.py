"""Chamber allocation time per control step (the inner loop's extra work with chambers)."""
from __future__ import annotations

import time

import numpy as np
from soft_arm_control.allocation import Allocator, allocate
from soft_arm_model.chambers import ATM, ChamberGeometry
from soft_arm_model.grid import Grid

from .common import repeat, save


def run(repeats: int = 5) -> None:
    rows = []
    rng = np.random.default_rng(0)
    for n_nodes, n_seg, offsets, areas, label in (
            (41, 8, (0.01, -0.01), (1e-4, 1e-4), "8 segments x 2 (antagonistic)"),
            (41, 8, (0.01, -0.01), (1e-4, 1e-4), "8 segments x 2, pressure-only"),
            (101, 16, (0.01, -0.01), (1e-4, 1e-4), "16 segments x 2"),
            (101, 8, (0.01, 0.0, -0.01, 0.005), (1e-4, 1e-4, 1e-4, 1e-4), "8 segments x 4")):
        p_min = 0.0 if "pressure-only" in label else -0.9 * ATM
        mode = "account" if "pressure-only" in label else "cancel"
        al = Allocator(ChamberGeometry(0.5, n_seg, offsets, areas, p_min=p_min, n_c_mode=mode), Grid(0.5, n_nodes))
        demands = [rng.normal(0.0, 0.05, n_nodes - 1) for _ in range(200)]

        def per_step(al=al, demands=demands):
            t0 = time.perf_counter()
            for m in demands:
                allocate(al, m)
            return (time.perf_counter() - t0) / len(demands) * 1e3
        r = repeat(per_step, repeats)
        rows.append({"case": label, "N": n_nodes, "ms_per_step": r})
        print(f"  allocation {label} (N={n_nodes}): {r['median']:.4f} ms per step", flush=True)
    save("Chamber allocation time per step", rows, [("case", "case"), ("N", "N"),
                                                    ("ms_per_step", "ms per step, median (min-max)")],
         notes=f"Random designed m_c, 200 steps per run, {repeats} runs; includes the realised fields and saturation.")
