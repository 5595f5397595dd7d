"""Run metrics, one definition for the in-process closed loop and the bag analysis. ROS-free.

Norms are L2 over s with the grid's node weights (soft_arm_model.grid.Grid.node_weights):
||x(., t)||_L2 = sqrt(sum_j w_j |x_j(t)|^2), in m^1.5 for positions and m^1.5/s for velocities.
"""
from __future__ import annotations

import numpy as np


def l2(weights: np.ndarray, x: np.ndarray) -> np.ndarray:
    """||x(., t)||_L2 over s (T,) for node fields x (T, N, 2); weights (N,) [m]."""
    return np.sqrt(np.einsum("n,tnk->t", weights, x**2))


def tracking(weights, p, p_star, v, v_star, t=None) -> dict:
    """||p~||_L2 at the start and the end, their ratio, and the peak and final ||p~_t||_L2. With the
    times t (T,) [s]: also the ratio at 10 s and the largest ratio over the last 10 s of the run
    (the acceptance figures of docs/physical_control.md)."""
    pe, ve = l2(weights, p - p_star), l2(weights, v - v_star)
    # A target that starts on the arm (a pressure_program) has ||p~||(0) = 0: its ratios are NaN.
    def ratio(x):
        return float(x / pe[0]) if pe[0] > 0 else float("nan")
    out = {"p_err_0": float(pe[0]), "p_err_final": float(pe[-1]), "p_err_ratio": ratio(pe[-1]),
           "v_err_peak": float(ve.max()), "v_err_final": float(ve[-1])}
    if t is not None and t[-1] - t[0] >= 10.0 - 1e-9:
        k10 = int(np.searchsorted(t, t[0] + 10.0 - 1e-9))
        out["p_err_ratio_10s"] = ratio(pe[k10])
        out["p_err_ratio_max_last_10s"] = ratio(pe[t >= t[-1] - 10.0 - 1e-9].max())
    return out


def motion(weights, p, p_star, t, after: float = 2.0) -> dict:
    """Tracking of a moving target over t >= after [s]: p_err_rms_rel, the RMS of ||p~||_L2 over
    the motion's amplitude max_t ||p*(t) - mean_t p*||_L2 (both over those times; NaN for a still
    target), and the amplitude itself [m^1.5] (Step 16's dynamic criterion)."""
    keep = t >= t[0] + after - 1e-9
    if not keep.any():
        return {"p_err_rms_rel": float("nan"), "motion_amplitude": 0.0}
    pe = l2(weights, p[keep] - p_star[keep])
    mean = p_star[keep].mean(axis=0)
    amplitude = float(l2(weights, p_star[keep] - mean).max())
    still = amplitude <= 1e-9 * float(l2(weights, mean[None])[0])   # a still target (rounding only)
    rms = float(np.sqrt(np.mean(pe**2)))
    if still:
        return {"p_err_rms_rel": float("nan"), "motion_amplitude": 0.0}
    return {"p_err_rms_rel": rms / amplitude, "motion_amplitude": amplitude}


def late(p_err, t, start: float = 10.0) -> dict:
    """||p~||_L2 (T,) [m^1.5] over t >= start [s] (over the last sample only, for a run that ended
    before start, e.g. one that blew up): its RMS and its maximum (Step 10's study table)."""
    tail = p_err[t >= min(start, t[-1])]
    return {"p_err_rms_after_10s": float(np.sqrt(np.mean(tail**2))), "p_err_max_after_10s": float(tail.max())}


def growth(summary: dict) -> float:
    """The largest ||p~|| over the last 10 s of the run against ||p~||(10 s) (tracking's two
    ratios; NaN when the run is shorter than 10 s): above 1, the error grew after 10 s."""
    a, b = summary.get("p_err_ratio_max_last_10s"), summary.get("p_err_ratio_10s")
    return float(a / b) if a is not None and b is not None and b > 0 else float("nan")


def outer_loop(residual_rel, solve_time, status) -> dict:
    """Design-equation residual (relative) and solve time [s], median and p99; steps not OK."""
    return {"residual_median": float(np.median(residual_rel)),
            "residual_p99": float(np.percentile(residual_rel, 99)),
            "solve_time_median": float(np.median(solve_time)), "solve_time_p99": float(np.percentile(solve_time, 99)),
            "outer_not_ok": int(np.count_nonzero(status))}


def pressure_use(pressures, p_min: float, p_max: float, t, after: float = 2.0) -> dict:
    """Chamber pressures (T, n_seg, alpha) [Pa] against their bounds: the range used, as fractions
    of the bounds (pressure_low = min P / p_min when p_min < 0, pressure_high = max P / p_max), the
    effort (the RMS of each pressure over its bound: P / p_max, or P / |p_min| below zero), and
    at_p_max_share, the share of chamber-steps over t >= after [s] at p_max (within 1e-9 of its
    scale): a target that needs more than the chambers give pins them there."""
    keep = t >= t[0] + after - 1e-9
    pk = pressures[keep] if keep.any() else pressures
    tol = 1e-9 * max(abs(p_min), abs(p_max))
    scale = np.where(pressures >= 0, p_max if p_max > 0 else 1.0, abs(p_min) if p_min < 0 else 1.0)
    return {"pressure_effort": float(np.sqrt(np.mean((pressures / scale) ** 2))),
            "pressure_min": float(pressures.min()), "pressure_max": float(pressures.max()),
            "pressure_low": float(pressures.min() / p_min) if p_min < 0 else 0.0,
            "pressure_high": float(pressures.max() / p_max) if p_max > 0 else 0.0,
            "at_p_max_share": float(np.mean(pk >= p_max - tol))}


def allocation(pressures, saturated, residual_rel) -> dict:
    """Pressure range [Pa] and RMS, the share of saturated chamber-steps, median allocation residual."""
    return {"pressure_min": float(pressures.min()), "pressure_max": float(pressures.max()),
            "pressure_rms": float(np.sqrt(np.mean(pressures**2))),
            "saturated_share": float(saturated.astype(bool).mean()),
            "alloc_residual_median": float(np.median(residual_rel))}


def estimation(p, est_p, theta, est_theta) -> dict:
    """The estimator against the true state (Step 18), over the steps (T,) and the nodes: the RMS
    of p (T, N, 2) [m] in mm, of theta (T, N - 1) [rad] in mrad, and the tip's error's median and
    p95 in mm."""
    e = np.asarray(est_p) - np.asarray(p)
    tip = np.linalg.norm(e[:, -1], axis=1)
    return {"estimation_p_rms_mm": float(1e3 * np.sqrt(np.mean(np.sum(e**2, axis=2)))),
            "estimation_theta_rms_mrad": float(1e3 * np.sqrt(np.mean((np.asarray(est_theta)
                                                                      - np.asarray(theta)) ** 2))),
            "estimation_tip_median_mm": float(1e3 * np.median(tip)),
            "estimation_tip_p95_mm": float(1e3 * np.percentile(tip, 95))}
