"""Fluidic chambers on the rod (paper eq. (actuator model)), and the segments they act on.

The rod is cut into n_seg segments; every segment has the same alpha chambers, chamber i at offset
r_i [m] along the local b_2 axis with area A_i [m^2]. With gauge pressures P_i [Pa] a segment
produces, in the local frame,
    n_c = sum_i P_i A_i             (axial, b_3)        [N]
    m_c = sum_i P_i A_i r_i         (about x: r^ e_3)   [N m]
constant over the segment (ChamberGeometry.segment_values). SegmentProjection maps grid fields
onto piecewise-constant segment values and back, on the cells the simulator applies them on: the
chamber allocation (soft_arm_control/allocation.py) and the physical law (physical.py) share it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param

from .grid import Grid

ATM = 101_325.0  # [Pa]
N_C_MODES = ("cancel", "account", "design")
DESIGN_WEIGHTS = ("cancel", "displacement", "at_p_min")
# The rules of the chamber fields, one home: ChamberGeometry checks them, and the scenario's
# allocation: section (soft_arm_control/allocation.py ALLOCATION) declares these same Params.
CHAMBER_PARAMS = {p.name: p for p in (
    Param("n_segments", 8, doc="actuated segments along the rod", dynamic=True, integer=True, low=1),
    Param("offsets", (0.01, -0.01), "m", "r_i: chamber offsets along the local b_2 axis (alpha entries)",
          dynamic=True, low=-1.0, high=1.0, note="(at most 6 chambers, one off the centreline)"),
    Param("areas", (1e-4, 1e-4), "m^2", "A_i: chamber areas (alpha entries)", dynamic=True, low=0.0,
          low_open=True),
    Param("p_min", -0.9 * ATM, "Pa", "lower gauge pressure bound", dynamic=True, low=-ATM,
          note="(vacuum is bounded by -1 atm; below p_max)"),
    Param("p_max", 100e3, "Pa", "upper gauge pressure bound", dynamic=True, low=-ATM, high=1e8),
    Param("boundaries", (-1.0,), "m", "segment boundaries, n_segments + 1 values from 0 to l; [-1] or []: equal",
          dynamic=True),
    Param("n_c_mode", "cancel", doc="cancel: antagonistic pairs cancel n_c; account: the rod gets n_c; design: n_c "
          "realises the outer loop's n_c* (controller.outer.solver: axial, or controller.physical.axial); under a law "
          "that designs none, as in account",
          choices=N_C_MODES, dynamic=True),
    Param("cancel_weight", 1e4, "m^2", "cancel and design modes: weight of the n_c error (n_c, or n_c - n_c*) "
          "against the m_c one", dynamic=True, low=0.0),
    Param("pressure_weight", 0.0, "-", "weight of |P|^2 relative to |M|^2: > 0 prefers the lowest pressures (no "
          "co-contraction)", dynamic=True, low=0.0),
    Param("design_weight", "cancel", doc="design mode: the weight of the n_c - n_c* error against the m_c one. "
          "cancel: cancel_weight (as Step 17's law first had it: where a pair cannot make both, the moment "
          "gives); displacement: (2 K_2 / (K_a L))^2 of the controller's rod, each error weighed by the tip "
          "displacement it makes (a moment over the arm moves the tip m L^2 / (2 K_2), an axial force stretches "
          "it n L / K_a), so that where a pair cannot make both, the bending wins; at_p_min: cancel, with "
          "displacement's pressures blended in on a segment whose cancel allocation leaves a chamber at p_min "
          "and the moment unmet, by the share unmet (0 at 0.1 %, 1 from 5 % of the segment's authority: "
          "a target that vents a chamber keeps its bending; one short of p_max keeps n_c*)",
          choices=DESIGN_WEIGHTS, dynamic=True),
)}


@dataclass(frozen=True)
class ChamberGeometry:
    """n_segments equal segments over [0, length] (or explicit `boundaries`), chambers per segment."""

    length: float
    n_segments: int
    offsets: tuple             # r_i [m], alpha entries
    areas: tuple               # A_i [m^2], alpha entries
    p_min: float = -0.9 * ATM  # [Pa] gauge
    p_max: float = 100e3       # [Pa] gauge
    boundaries: tuple | None = None   # [m] n_segments + 1 increasing values from 0 to length
    n_c_mode: str = "cancel"   # "cancel", "account" or "design"
    # weight of the n_c error against the m_c one in "cancel" and "design" [m^2]: (N P - nbar)^2
    # [N^2] against (M P - mbar)^2 [N^2 m^2]
    cancel_weight: float = 1e4
    pressure_weight: float = 0.0  # weight of |P|^2, relative to |M|^2 [-]: > 0 avoids co-contraction
    design_weight: str = "cancel"   # "design": the n_c - n_c* error's weight, cancel_weight or "displacement"

    def __post_init__(self):
        def bad(name, value, rule):
            raise ParameterError(f"allocation.{name} = {value!r}: {rule}")
        if not (isinstance(self.length, (int, float)) and self.length > 0):
            bad("length", self.length, "must be > 0")
        offsets, areas = tuple(float(x) for x in self.offsets), tuple(float(x) for x in self.areas)
        object.__setattr__(self, "offsets", offsets)
        object.__setattr__(self, "areas", areas)
        for name in ("n_segments", "offsets", "areas", "p_min", "p_max", "n_c_mode", "cancel_weight",
                     "pressure_weight", "design_weight"):
            CHAMBER_PARAMS[name].check(getattr(self, name), f"allocation.{name}")
        if len(offsets) == 0 or len(offsets) != len(areas):
            bad("areas", self.areas, f"needs one area per chamber offset ({len(offsets)} offsets)")
        if len(offsets) > 6:
            bad("offsets", self.offsets, "at most 6 chambers per segment")
        if all(r == 0 for r in offsets):
            bad("offsets", self.offsets, "at least one chamber must be off the centreline to make a moment")
        if self.p_min >= self.p_max:
            bad("p_min", self.p_min, f"must be < p_max = {self.p_max!r}")
        if self.boundaries is None:
            object.__setattr__(self, "boundaries", equal_segments(self.length, self.n_segments))
        b = tuple(float(x) for x in self.boundaries)
        object.__setattr__(self, "boundaries", b)
        if len(b) != self.n_segments + 1:
            bad("boundaries", b, f"needs n_segments + 1 = {self.n_segments + 1} values")
        if abs(b[0]) > 1e-12 or abs(b[-1] - self.length) > 1e-9 * self.length:
            bad("boundaries", b, f"must run from 0 to the rod length {self.length}")
        if any(b1 <= b0 for b0, b1 in zip(b, b[1:], strict=False)):
            bad("boundaries", b, "segments must not overlap: boundaries must increase strictly")

    @property
    def moment_arm(self) -> np.ndarray:
        """M (alpha,): m_c per unit pressure [m^3]."""
        return np.asarray(self.areas) * np.asarray(self.offsets)

    @property
    def force_area(self) -> np.ndarray:
        """N (alpha,): n_c per unit pressure [m^2]."""
        return np.asarray(self.areas)

    def segment_values(self, pressures: np.ndarray):
        """(m_seg, n_seg) [N m], [N] per segment for pressures (n_seg, alpha) [Pa]."""
        return pressures @ self.moment_arm, pressures @ self.force_area

    def overlap(self, edges: np.ndarray) -> np.ndarray:
        """W (cells, n_seg): fraction of each cell [edges[k], edges[k+1]] that lies in each segment."""
        return overlap(self.boundaries, edges)


# The fields that say where the chambers are and what they bear (the rest of allocation: says how
# the controller allocates to them): what the simulator's valves (soft_arm_sim.actuator.SlewLimit)
# and a pressure_* target (soft_arm_control.targets) are made of.
GEOMETRY_FIELDS = ("n_segments", "offsets", "areas", "p_min", "p_max", "boundaries", "n_c_mode")


def geometry_of(values: dict, length: float) -> ChamberGeometry:
    """The chambers of merged allocation values on a rod of this length [m]: the GEOMETRY_FIELDS
    but n_c_mode are needed, n_c_mode, cancel_weight, pressure_weight and design_weight taken when given (else
    ChamberGeometry's defaults), others ignored; boundaries [-1] or [] mean equal segments."""
    boundaries = None if tuple(values["boundaries"]) in ((), (-1.0,)) else values["boundaries"]
    extra = {k: values[k] for k in ("n_c_mode", "cancel_weight", "pressure_weight", "design_weight") if k in values}
    return ChamberGeometry(length=length, n_segments=values["n_segments"], offsets=values["offsets"],
                           areas=values["areas"], p_min=values["p_min"], p_max=values["p_max"],
                           boundaries=boundaries, **extra)


def chamber_fields(cells: SegmentProjection, geometry: ChamberGeometry, pressures: np.ndarray,
                   with_n_c: bool = True):
    """The realised m_c (..., N-1) [N m] on the hinges and n_c (..., N-1, 2) [N] (local, axial in
    column 1) of chamber pressures (..., n_seg, alpha) [Pa] on the cells of `cells`: cell averages
    of the segment values (ChamberGeometry.segment_values), as the allocation realises them and the
    simulator applies them."""
    m_seg, n_seg = geometry.segment_values(pressures)
    n_c = np.zeros((*m_seg.shape[:-1], cells.spread.shape[0], 2))
    if m_seg.ndim == 1:   # one pattern: as Allocator.allocate computes it (bitwise the same fields)
        if with_n_c:
            n_c[:, 1] = cells.elem_spread @ n_seg
        return cells.spread @ m_seg, n_c
    if with_n_c:
        n_c[..., 1] = n_seg @ cells.elem_spread.T
    return m_seg @ cells.spread.T, n_c


def overlap(boundaries, edges: np.ndarray) -> np.ndarray:
    """W (cells, n_seg): fraction of each cell [edges[k], edges[k+1]] [m] that lies in each segment
    [boundaries[i], boundaries[i+1]] [m]."""
    b = np.asarray(boundaries)
    lo = np.maximum(edges[:-1, None], b[None, :-1])
    hi = np.minimum(edges[1:, None], b[None, 1:])
    return np.clip(hi - lo, 0.0, None) / (edges[1:] - edges[:-1])[:, None]


def equal_segments(length: float, n_segments: int) -> tuple:
    """n_segments + 1 boundaries [m] of equal segments over [0, length]."""
    return tuple(float(x) for x in np.linspace(0.0, length, n_segments + 1))


class SegmentProjection:
    """Piecewise-constant segment values on a rod grid. Hinge fields (m_c, curvature) live on the
    hinges' cells [s_i - ds/2, s_i + ds/2] (hinge 0: [0, ds/2]), element fields (n_c) on the
    elements; a jump between segments acts on the cell it falls in.

        spread       (N-1, n_seg)  segment values -> hinge field (cell averages)
        mean         (n_seg, N-1)  hinge field -> segment values: the L2 projection (cell-length
                                   weights), exact for a realisable field, the segment mean otherwise
        elem_spread  (N-1, n_seg)  segment values -> element field
        elem_mean    (n_seg, N-1)  element field -> segment values (the same projection)

    With `modes`, `mean` smooths the segment values too: least squares onto Legendre polynomials of
    degree < modes in s (a spatial low-pass, physical.py)."""

    def __init__(self, grid: Grid, boundaries, modes: int | None = None):
        b = tuple(float(x) for x in boundaries)
        n_seg = len(b) - 1
        s_h = grid.s_hinges
        hinge_edges = np.concatenate([[0.0], s_h[1:] - 0.5 * grid.ds, [s_h[-1] + 0.5 * grid.ds]])
        self.spread = overlap(b, hinge_edges)                                 # (N-1, n_seg)
        self.elem_spread = overlap(b, grid.s_nodes)                           # (N-1, n_seg)
        # m_seg = (W^T D W)^-1 W^T D m, D the cell lengths.
        cell = np.diff(hinge_edges)
        wd = self.spread.T * cell[None, :]
        gram = wd @ self.spread
        if np.linalg.matrix_rank(gram) < n_seg:
            raise ParameterError(f"allocation.n_segments = {n_seg}: more segments than the grid "
                                 f"resolves (N = {grid.n_nodes}); some segment holds no hinge cell")
        self.mean = np.linalg.solve(gram, wd)
        wd_e = self.elem_spread.T * grid.ds   # every segment holds elements
        self.elem_mean = np.linalg.solve(wd_e @ self.elem_spread, wd_e)
        if modes is not None and modes < n_seg:
            x = (np.asarray(b[:-1]) + np.asarray(b[1:])) / grid.length - 1.0      # segment centres in [-1, 1]
            v = np.polynomial.legendre.legvander(x, modes - 1)
            self.mean = v @ np.linalg.pinv(v) @ self.mean
