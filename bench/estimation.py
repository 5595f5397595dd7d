"""The estimators' cost per sample (Step 18 item 4: at most 2 ms at N = 51, so that 100 Hz leaves
room): the shape fit's update (the iterated EKF's on 5 markers) and its estimate on the grid; the
Cosserat EKF's update and its estimates of the two control steps of a sample period (the model
stepped through them), on the silicone arm driven at 0.5 Hz."""
from __future__ import annotations

import math
import time

import numpy as np
from soft_arm_estimation.cosserat_ekf import CosseratEKF, CosseratEKFSettings, model_simulator
from soft_arm_estimation.shape_fit import ShapeFitEstimator, ShapeFitSettings
from soft_arm_sim.mocap import MocapSensor, MocapSettings

from .common import save

LENGTH, MARKERS, SAMPLES = 0.5, 5, 400
# silicone_hanging's arm (E = 1 MPa, r = 1 cm, L = 0.5 m, damped), hanging under gravity
SILICONE = {"model": "physical", "length": 0.5, "density": 1070.0, "youngs_modulus": 1.0e6, "poisson_ratio": 0.5,
            "radius": 0.01, "gravity": [0.0, 9.81], "viscous_linear": 1.0, "viscous_angular": 1.0,
            "kelvin_voigt": 1.0e-4}
EKF_SAMPLES = {11: 200, 51: 100, 101: 30}   # per run (the dearer the fewer)
COVARIANCE_MODES = (0, 12, 24)   # the full covariance, and on the slowest 12 and 24 modes


def ekf_times(n: int, samples: int, covariance_modes: int = 0) -> tuple[list, int]:
    """[ms] per sample of the Cosserat EKF on the silicone arm at N = n (its update, and the
    estimates of the sample period's two control steps), and the model's sub-steps per period."""
    rod = {**SILICONE, "n_nodes": n}
    period, stepping = 0.005, {"substeps": "auto", "actuator_tau": 0.0}
    truth = model_simulator(rod, period, stepping)
    sensor = MocapSensor(MocapSettings(), truth.rod.grid.s_nodes)
    ekf = CosseratEKF(CosseratEKFSettings(covariance_modes=covariance_modes), model_simulator(rod, period, stepping),
                      sensor.s)
    times, spent = [], 0.0
    for k in range(2 * samples):
        t = k * period
        sensor.sample(t, truth.state.p)
        t0 = time.perf_counter()
        for x in sensor.ready(t):
            ekf.update(x.t, x.p, x.visible, x.noise)
        ekf.estimate(t)
        m_c = np.full(n - 1, 2e-3 * math.sin(math.pi * t))   # [N m] 0.5 Hz
        ekf.apply(k, m_c)
        spent += time.perf_counter() - t0
        if k % 2 == 1:
            times.append(spent * 1e3)
            spent = 0.0
        truth.step(m_c)
    return times, truth.substeps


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
    for n, samples in EKF_SAMPLES.items():
        for modes in COVARIANCE_MODES:
            times = []
            for _ in range(max(1, repeats // 2)):
                run_times, substeps = ekf_times(n, samples, modes)
                times += run_times
            times = np.array(times)
            method = "cosserat_ekf" + (f", covariance_modes {modes}" if modes else "")
            rows.append({"method": method, "N": n, "median_ms": float(np.median(times)),
                         "p99_ms": float(np.percentile(times, 99))})
            print(f"  {method} N={n} ({substeps} sub-steps per 5 ms): {rows[-1]['median_ms']:.3f} ms median, "
                  f"{rows[-1]['p99_ms']:.3f} ms p99 per sample", flush=True)
    save("Estimator cost per sample", rows, [("method", "estimator"), ("N", "N"),
                                             ("median_ms", "ms per sample, median"), ("p99_ms", "p99")],
         notes=f"One update (the iterated EKF's on {MARKERS} markers, 4 curvature modes and a stretch) and one "
               f"estimate on the grid, {SAMPLES} samples of an arm bending at 0.5 Hz per run, {repeats} runs. "
               "cosserat_ekf: per 10 ms sample, its update and the estimates of two 5 ms control steps (the model "
               "stepped through them), on the hanging silicone arm (E = 1 MPa, r = 1 cm, L = 0.5 m) driven at "
               f"0.5 Hz, {', '.join(f'{v} samples at N = {k}' for k, v in EKF_SAMPLES.items())} per run, "
               f"{max(1, repeats // 2)} runs; the covariance's linearisation (expm of 6 (N - 1) square) every 1 s "
               "is in the p99. covariance_modes r: the covariance on the slowest r modes (2 r + 6 square, the "
               "mean the full model's). The target is 2 ms at N = 51.")
