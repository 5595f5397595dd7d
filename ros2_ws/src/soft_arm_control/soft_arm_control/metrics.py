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
    out = {"p_err_0": float(pe[0]), "p_err_final": float(pe[-1]), "p_err_ratio": float(pe[-1] / pe[0]),
           "v_err_peak": float(ve.max()), "v_err_final": float(ve[-1])}
    if t is not None and t[-1] - t[0] >= 10.0 - 1e-9:
        k10 = int(np.searchsorted(t, t[0] + 10.0 - 1e-9))
        out["p_err_ratio_10s"] = float(pe[k10] / pe[0])
        out["p_err_ratio_max_last_10s"] = float(pe[t >= t[-1] - 10.0 - 1e-9].max() / pe[0])
    return out


def outer_loop(residual_rel, solve_time, status) -> dict:
    """Design-equation residual (relative) and solve time [s], median and p99; steps not OK."""
    return {"residual_median": float(np.median(residual_rel)),
            "residual_p99": float(np.percentile(residual_rel, 99)),
            "solve_time_median": float(np.median(solve_time)), "solve_time_p99": float(np.percentile(solve_time, 99)),
            "outer_not_ok": int(np.count_nonzero(status))}


def allocation(pressures, saturated, residual_rel) -> dict:
    """Pressure range [Pa] and RMS, the share of saturated chamber-steps, median allocation residual."""
    return {"pressure_min": float(pressures.min()), "pressure_max": float(pressures.max()),
            "pressure_rms": float(np.sqrt(np.mean(pressures**2))),
            "saturated_share": float(saturated.astype(bool).mean()),
            "alloc_residual_median": float(np.median(residual_rel))}
