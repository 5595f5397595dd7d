"""Fluidic chamber allocation: chamber pressures that best realise a designed m_c(s).

Geometry (paper eq. (actuator model), soft_arm_model/chambers.py): n_seg segments of alpha
chambers each; a segment's pressures P_i [Pa] make n_c = sum_i P_i A_i [N] and
m_c = sum_i P_i A_i r_i [N m], constant over the segment. The antagonistic pairs of the paper
(r_j = -r_i, P_j = -P_i, n_c = 0) and pressure-only chambers (P >= 0, n_c != 0) are two
configurations of the same model.

Allocation (per control step). In the L2 norm over s the best piecewise-constant moment is the
segment mean of the designed m_c, so each segment solves the small bounded least-squares problem
    min_P (M P - mbar)^2 + w_n (N P - nbar)^2 + w_p |P|^2 + eps |P - P_prev|^2,   P_min <= P <= P_max,
with w_n = cancel_weight when n_c is to be cancelled (nbar = 0) or to realise the outer loop's
designed axial force (mode "design", solver axial: nbar is the segment mean of n_c*), else 0
(mode "account": n_c is accounted for, the simulator applies it), w_p = pressure_weight (default
0) times the scale |M|^2, which prefers the lowest pressures (no co-contraction of pressure-only
chambers, whose n_c would stretch the arm), and a tiny eps that picks, among equally good
pressures, the ones nearest the last
step's (the warm start). The QP is solved exactly by enumerating the active sets (3^alpha), all
segments at once.
"""
from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_model.chambers import CHAMBER_PARAMS, ChamberGeometry, SegmentProjection, geometry_of
from soft_arm_model.grid import Grid

UNMET_AT_MIN = 1e-3   # [-] design_weight at_p_min: a moment missed by more of the segment's authority is unmet
UNMET_FULL = 5e-2     # [-] ... and one missed by this much of it or more is allocated by displacement alone


class Allocator:
    """Per-step allocation on a rod grid. Realised fields are cell averages of the piecewise-constant
    segment values: m_c on the hinges' cells, n_c on the elements, which is how the simulator applies
    them (a jump between segments acts as a point moment on the element it falls in)."""

    def __init__(self, geometry: ChamberGeometry, grid: Grid, stiffness: tuple[float, float] | None = None):
        """stiffness: (K_2 [N m^2], K_a [N]) of the controller's rod, for design_weight displacement."""
        self.geometry, self.grid, self.stiffness = geometry, grid, stiffness
        cells = SegmentProjection(grid, geometry.boundaries)
        self.w_hinge, self.w_elem = cells.spread, cells.elem_spread           # (N-1, n_seg)
        self.proj, self.proj_elem = cells.mean, cells.elem_mean              # (n_seg, N-1)
        self._prepare_active_sets()
        self.p_prev = np.zeros((geometry.n_segments, len(geometry.offsets)))
        zero = np.zeros(geometry.n_segments)
        self.unmet = (zero, zero)   # (n_seg,) [N m], [N]: the last step's designed less realised segment m, n

    def _prepare_active_sets(self):
        g = self.geometry
        alpha = len(g.offsets)
        scale = float(np.abs(g.moment_arm).max()) ** 2
        self.eps = 1e-10 * scale
        self.w_p = g.pressure_weight * scale
        # (w_n, A (2, alpha), A^T A + (w_p + eps) I) with n_c weighed (cancel, or design with a
        # designed n_c) and without (account, or design when the law designs none: the rod gets
        # the n_c the moments make, as in account)
        self.weights = {weighed: self._weighed(w_n, alpha) for weighed, w_n in
                        ((True, self.design_weight() if g.n_c_mode == "design" else g.cancel_weight), (False, 0.0))}
        self.w_n, self.a_rows, self.hess = self.weights[g.n_c_mode != "account"]
        if g.n_c_mode == "design" and g.design_weight == "at_p_min":   # the displacement weight's, for its segments
            self.at_min_weights = self._weighed(self._displacement_weight(), alpha)
        self.combos = np.array(list(itertools.product((0, 1, 2), repeat=alpha)))  # 0 free, 1 at min, 2 at max

    def design_weight(self) -> float:
        """[m^2] the weight of the n_c - n_c* error against the m_c one in design mode: cancel_weight,
        or (displacement) (2 K_2 / (K_a L))^2, the ratio of the tip displacements an axial force
        (n L / K_a) and a moment over the arm (m L^2 / (2 K_2)) of the same size make, squared."""
        g = self.geometry
        if g.design_weight in ("cancel", "at_p_min"):
            return g.cancel_weight
        return self._displacement_weight()

    def _displacement_weight(self) -> float:
        g = self.geometry
        if self.stiffness is None:
            raise ParameterError("allocation.design_weight = 'displacement': needs the controller's rod (K_2, K_a)")
        k2, k_a = self.stiffness
        return (2.0 * k2 / (k_a * g.length)) ** 2

    def _weighed(self, w_n: float, alpha: int):
        g = self.geometry
        a = np.stack([g.moment_arm, math.sqrt(w_n) * g.force_area])           # (2, alpha)
        return w_n, a, a.T @ a + (self.w_p + self.eps) * np.eye(alpha)

    def allocate(self, m_design: np.ndarray, n_design: np.ndarray | None = None):
        """Pressures (n_seg, alpha) [Pa] and realised m_c (N-1 hinges), n_c (N-1 elements, axial);
        n_design (N-1,) [N]: the axial force to realise (mode "design"; None: zero in cancel, what
        the moments make in account, and in design, where the law then designs none)."""
        g = self.geometry
        if n_design is not None and g.n_c_mode != "design":
            raise ParameterError(f"allocation.n_c_mode = {g.n_c_mode!r}: a designed n_c (solver axial) needs "
                                 "n_c_mode: design")
        if g.n_c_mode == "design":   # a law that designs no n_c: allocated as in account
            self.w_n, self.a_rows, self.hess = self.weights[n_design is not None]
        m_bar = self.proj @ m_design                                            # (n_seg,)
        n_bar = np.zeros_like(m_bar) if n_design is None else self.proj_elem @ n_design
        pressures = self._solve(m_bar, n_bar)
        if n_design is not None and g.n_c_mode == "design" and g.design_weight == "at_p_min":
            pressures = self._keep_moment_at_p_min(pressures, m_bar, n_bar)
        self.p_prev = pressures
        m_seg, n_seg = g.segment_values(pressures)
        self.unmet = (m_bar - m_seg, n_bar - n_seg)
        return pressures, self.w_hinge @ m_seg, self.w_elem @ n_seg

    def _keep_moment_at_p_min(self, pressures, m_bar, n_bar):
        """design_weight at_p_min: on the segments whose cancel allocation has a chamber at p_min and
        misses the moment, the displacement weight's pressures blended in, by the share
        (unmet / authority - UNMET_AT_MIN) / (UNMET_FULL - UNMET_AT_MIN) clipped to [0, 1] (the
        bending wins there). The blend keeps the pressures continuous in the asked moment and
        within their bounds (both allocations are); a switch at one threshold made the loop chatter
        across it on a moving target (seed 16 arm 12's program to 0.5 Hz: 11.3 % RMS, 8.36 % with
        the blend, 8.44 % under cancel)."""
        g = self.geometry
        m_seg, _ = g.segment_values(pressures)
        unmet = np.abs(m_bar - m_seg) / self.authority[0]
        at_min = np.any(self.saturation(pressures) == 1, axis=1)
        share = np.where(at_min, np.clip((unmet - UNMET_AT_MIN) / (UNMET_FULL - UNMET_AT_MIN), 0.0, 1.0), 0.0)
        if not share.any():
            return pressures
        other = self._solve(m_bar, n_bar, self.at_min_weights)
        share = share[:, None]
        return (1.0 - share) * pressures + share * other   # exactly either where the share is 0 or 1

    @property
    def authority(self) -> tuple[float, float]:
        """(|m| [N m], |n| [N]): the largest moment and axial force one segment's chambers make."""
        g = self.geometry
        p = max(abs(g.p_min), abs(g.p_max))
        return float(np.abs(g.moment_arm).sum()) * p, float(np.abs(g.force_area).sum()) * p

    def _solve(self, m_bar, n_bar, weights=None):
        """weights: (w_n, A, hessian) of _weighed (default this step's: self.w_n, a_rows, hess)."""
        w_n, a_rows, hess = (self.w_n, self.a_rows, self.hess) if weights is None else weights
        g = self.geometry
        n_seg, alpha = m_bar.size, len(g.offsets)
        combos = self.combos
        k = combos.shape[0]
        # Right-hand side of the normal equations: A^T [mbar, sqrt(w_n) nbar] + eps P_prev.
        n_term = a_rows[1][None, :] * (math.sqrt(w_n) * n_bar)[:, None]
        rhs = a_rows[0][None, :] * m_bar[:, None] + n_term + self.eps * self.p_prev   # (n_seg, alpha)
        fixed_val = np.where(combos == 1, g.p_min, g.p_max)                         # (k, alpha)
        free = combos == 0
        # For each combo: rows of fixed variables become identity rows pinned to their bound.
        h = np.broadcast_to(hess, (k, alpha, alpha)).copy()
        h = np.where(free[:, :, None], h, np.eye(alpha)[None])
        fixed_part = np.where(free, 0.0, fixed_val)                                 # (k, alpha)
        coupling = np.einsum("ij,kj->ki", hess, fixed_part)                   # (k, alpha)
        b = rhs[:, None, :] - coupling[None] * free[None]                          # (n_seg, k, alpha)
        b = np.where(free[None], b, fixed_part[None])
        hb = np.broadcast_to(h, (n_seg, k, alpha, alpha))
        try:
            p = np.linalg.solve(hb, b[..., None])[..., 0]
        except np.linalg.LinAlgError:
            # Numerically singular reduced systems (n_c cancellation weighs far more than the moment,
            # e.g. a chamber on the centreline): the minimum-norm solution of each.
            p = (np.linalg.pinv(hb) @ b[..., None])[..., 0]
        tol = 1e-9 * max(abs(g.p_min), abs(g.p_max))
        feasible = np.all((p >= g.p_min - tol) & (p <= g.p_max + tol), axis=2)     # (n_seg, k)
        m = p @ g.moment_arm
        n_c = p @ g.force_area
        cost = ((m - m_bar[:, None]) ** 2 + w_n * (n_c - n_bar[:, None]) ** 2
                + self.eps * np.sum((p - self.p_prev[:, None]) ** 2, axis=2))
        if self.w_p:
            cost = cost + self.w_p * np.sum(p**2, axis=2)
        cost = np.where(feasible, cost, np.inf)
        best = np.argmin(cost, axis=1)
        return np.clip(p[np.arange(n_seg), best], g.p_min, g.p_max)

    def saturation(self, pressures: np.ndarray) -> np.ndarray:
        """Per chamber: 0 free, 1 at P_min, 2 at P_max (uint8, n_seg x alpha)."""
        g = self.geometry
        tol = 1e-9 * max(abs(g.p_min), abs(g.p_max))
        out = np.zeros(pressures.shape, dtype=np.uint8)
        out[pressures <= g.p_min + tol] = 1
        out[pressures >= g.p_max - tol] = 2
        return out

    def residual(self, m_design: np.ndarray, m_real: np.ndarray):
        """(||m - m_design||_L2 [N m^1.5], relative to ||m_design||_L2) over the hinge cells."""
        d = self.grid.hinge_lengths
        err = float(np.sqrt(np.sum(d * (m_real - m_design) ** 2)))
        ref = float(np.sqrt(np.sum(d * m_design**2)))
        return err, err / ref if ref > 0 else 0.0


ALLOCATION = Section("allocation", (
    Param("enabled", False, doc="allocate m_c to chamber pressures (a scenario's allocation: section turns it on)",
          dynamic=True),
    *CHAMBER_PARAMS.values(),   # the chambers' rules: soft_arm_model/chambers.py
), "Fluidic chamber allocation (eq. actuator model)")


def geometry_from_section(section: dict, length: float) -> ChamberGeometry:
    """The chambers of a scenario's `allocation:` section (or of the allocation.* parameters) for
    a rod of this length, validated whether or not allocation is on (allocation_on)."""
    return geometry_of(ALLOCATION.merge(section), length)


def allocation_on(section: dict | None) -> bool:
    """Whether the controller allocates m_c to the chambers: a scenario's allocation: section turns
    it on unless it says `enabled: false`; the allocation.* parameters say it with `enabled`."""
    return bool(section) and bool(ALLOCATION.merge({"enabled": True, **section})["enabled"])


def allocation_geometry(section: dict | None, length: float) -> ChamberGeometry | None:
    """The chambers the controller allocates to, or None (ideal m_c) when allocation is off."""
    if not section:
        return None
    geometry = geometry_from_section(section, length)
    return geometry if allocation_on(section) else None


@dataclass
class AllocationResult:
    pressures: np.ndarray     # [Pa] (n_seg, alpha)
    m_c: np.ndarray           # [N m] realised, hinges (N-1,)
    n_c: np.ndarray           # [N] realised local force, elements (N-1, 2): (b_2, b_3)
    saturated: np.ndarray     # uint8 (n_seg, alpha)
    residual_abs: float       # [N m^1.5] ||m_c - m_design||_L2 over s
    residual_rel: float       # [-] relative to ||m_design||_L2


def allocate(allocator: Allocator, m_design: np.ndarray, n_design: np.ndarray | None = None) -> AllocationResult:
    p, m_real, n_axial = allocator.allocate(m_design, n_design)
    n_c = np.zeros((m_real.size, 2))
    n_c[:, 1] = n_axial
    res, rel = allocator.residual(m_design, m_real)
    return AllocationResult(p, m_real, n_c, allocator.saturation(p), res, rel)
