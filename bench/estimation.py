"""The estimators' cost per sample (Step 18 item 4: at most 2 ms at N = 51, so that 100 Hz leaves
room): the shape fit's update (the iterated EKF's on 5 markers) and its estimate on the grid."""
from __future__ import annotations

import math
import time

import numpy as np
from soft_arm_estimation.shape_fit import ShapeFitEstimator, ShapeFitSettings

from .common import save

LENGTH, MARKERS, SAMPLES = 0.5, 5, 400


def _arc(kappa: float, s: np.ndarray) -> np.ndarray:
    th = kappa * s
    return np.stack([(np.cos(th) - 1.0) / kappa, np.sin(th) / kappa], axis=1)


def run(repeats: int = 5) -> None:
    rows = []
    rng = np.random.default_rng(0)
    markers = LENGTH * np.arange(1, MARKERS + 1) / MARKERS
    for n in (11, 51, 101):
        s = np.linspace(0.0, LENGTH, n)
        times = []
        for _ in range(repeats):
            est = ShapeFitEstimator(ShapeFitSettings(), s, markers)
            for k in range(SAMPLES):   # an arm bending at 0.5 Hz, 100 Hz samples with 0.5 mm noise
                t = 0.01 * k
                y = _arc(1.0 + 2.0 * math.sin(math.pi * t), markers) + rng.normal(0.0, 0.5e-3, (MARKERS, 2))
                t0 = time.perf_counter()
                est.update(t, y, np.ones(MARKERS, bool), 0.5e-3)
                est.estimate(t + 0.01)
                times.append((time.perf_counter() - t0) * 1e3)
        times = np.array(times[10:])   # the first samples of a run converge from the straight rod
        rows.append({"method": "shape_fit", "N": n, "median_ms": float(np.median(times)),
                     "p99_ms": float(np.percentile(times, 99))})
        print(f"  shape_fit N={n}: {rows[-1]['median_ms']:.3f} ms median, {rows[-1]['p99_ms']:.3f} ms p99 per sample",
              flush=True)
    save("Estimator cost per sample", rows, [("method", "estimator"), ("N", "N"),
                                             ("median_ms", "ms per sample, median"), ("p99_ms", "p99")],
         notes=f"One update (the iterated EKF's on {MARKERS} markers, 4 curvature modes and a stretch) and one "
               f"estimate on the grid, {SAMPLES} samples of an arm bending at 0.5 Hz per run, {repeats} runs; the "
               "target is 2 ms at N = 51. Measured while the test suite ran beside it (2 cores).")
