"""The paper's figures as PNG: Fig. tracking (snapshots, black desired / blue actual) and
Fig. error (solid ||p~||_L2, dashed ||p~_t||_L2), plus controls and comparisons."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def _save(fig, path: Path) -> Path:
    """Lay the figure out, write it as PNG (110 dpi) and close it."""
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def tracking(path: Path, t, p, p_star, times=(0.0, 0.5, 2.0, None), title: str = "") -> Path:
    """Snapshots of p(s, t) (blue) and p*(s, t) (black) at the given times (None: the last)."""
    fig, axes = plt.subplots(1, len(times), figsize=(2.6 * len(times), 3.6), sharex=True, sharey=True)
    for ax, tk in zip(np.atleast_1d(axes), times, strict=True):
        k = len(t) - 1 if tk is None else int(np.argmin(np.abs(t - tk)))
        ax.plot(p_star[k, :, 0], p_star[k, :, 1], "k-o", ms=2.5, lw=1.5, label="desired p*")
        ax.plot(p[k, :, 0], p[k, :, 1], "b-o", ms=2.5, lw=1.5, label="actual p")
        ax.set_title(f"t = {t[k]:.2f} s", fontsize=9)
        ax.set_xlabel("y [m]")
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
    np.atleast_1d(axes)[0].set_ylabel("z [m]")
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="best")
    fig.suptitle(title or "Fig. tracking: position tracking (black desired, blue actual)", fontsize=10)
    return _save(fig, path)


def errors(path: Path, series: dict, title: str = "") -> Path:
    """series: label -> (t, ||p~||_L2, ||p~_t||_L2). Solid position error, dashed velocity error."""
    fig, ax = plt.subplots(figsize=(6.4, 3.8))
    top = max(max(np.max(pe), np.max(ve)) for _, pe, ve in series.values())
    floor = 1e-9 * top  # a rod at rest has ||p~_t|| = 0 exactly at t = 0
    for i, (label, (t, pe, ve)) in enumerate(series.items()):
        c = f"C{i}"
        ax.semilogy(t, np.maximum(pe, floor), "-", color=c, label=f"||p~||_L2 {label}")
        ax.semilogy(t, np.maximum(ve, floor), "--", color=c, label=f"||p~_t||_L2 {label}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("[m^1.5], [m^1.5/s]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=7)
    ax.set_title(title or "Fig. error: tracking errors (solid ||p~||, dashed ||p~_t||)", fontsize=10)
    return _save(fig, path)


def controls(path: Path, t, s_m, m_c, residual, solve_time, pressures=None) -> Path:
    rows = 3 if pressures is None else 4
    fig, ax = plt.subplots(rows, 1, figsize=(6.4, 2.2 * rows), sharex=True)
    for j in np.linspace(0, m_c.shape[1] - 1, min(5, m_c.shape[1])).astype(int):
        ax[0].plot(t, m_c[:, j], label=f"s = {s_m[j]:.3f} m")
    ax[0].set_ylabel("m_c [N m]")
    ax[0].legend(fontsize=6)
    ax[1].semilogy(t, np.maximum(residual, 1e-16))
    ax[1].set_ylabel("outer residual [-]")
    ax[2].semilogy(t, np.maximum(solve_time, 1e-7) * 1e3)
    ax[2].set_ylabel("solve time [ms]")
    if pressures is not None:
        ax[3].plot(t, pressures / 1e3)
        ax[3].set_ylabel("pressure [kPa]")
    ax[-1].set_xlabel("t [s]")
    for a in ax:
        a.grid(alpha=0.3)
    return _save(fig, path)


def estimation(path: Path, t, p, est_p, mocap_t, mocap_p, times=None, title: str = "") -> Path:
    """Step 18's figure: the true (blue), estimated (orange, dashed) and measured (black dots,
    the sample nearest each time) shapes at four times, and the estimation error over time (the
    RMS of p over the nodes and the tip's, in mm)."""
    times = times or tuple(np.linspace(t[0], t[-1], 4))
    fig = plt.figure(figsize=(2.6 * len(times), 6.2))
    grid = fig.add_gridspec(2, len(times))
    y0, y1 = float(np.min(p[..., 0])), float(np.max(p[..., 0]))
    pad = max(0.1 * (y1 - y0), 0.05 * float(np.ptp(p[..., 1])))   # one y range for every panel
    for i, tk in enumerate(times):
        ax = fig.add_subplot(grid[0, i])
        k = int(np.argmin(np.abs(t - tk)))
        j = int(np.argmin(np.abs(mocap_t - t[k]))) if mocap_t is not None and len(mocap_t) else None
        ax.plot(p[k, :, 0], p[k, :, 1], "b-", lw=1.5, label="true p")
        ax.plot(est_p[k, :, 0], est_p[k, :, 1], "--", color="C1", lw=1.5, label="estimated")
        if j is not None:
            ax.plot(mocap_p[j, :, 0], mocap_p[j, :, 1], "k.", ms=6, label=f"markers ({mocap_t[j]:.2f} s)")
        ax.set_title(f"t = {t[k]:.2f} s", fontsize=9)
        ax.set_xlabel("y [m]")
        ax.set_xlim(y0 - pad, y1 + pad)
        ax.set_aspect("equal")
        ax.grid(alpha=0.3)
        if i == 0:
            ax.set_ylabel("z [m]")
            ax.legend(fontsize=6, loc="best")
    ax = fig.add_subplot(grid[1, :])
    err = 1e3 * np.sqrt(np.mean(np.sum((est_p - p) ** 2, axis=2), axis=1))
    tip = 1e3 * np.linalg.norm(est_p[:, -1] - p[:, -1], axis=1)
    ax.plot(t, err, label="RMS of p over the nodes")
    ax.plot(t, tip, label="tip")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("estimation error [mm]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.suptitle(title or "Estimation: true, estimated and measured shapes, and the error", fontsize=10)
    return _save(fig, path)
