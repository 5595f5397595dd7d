"""Task-space targets p*(s, t) with their first and second time derivatives.

The paper gives no formula for its "initially bent" desired shape. Two families:
  StaticShapeTarget  a fixed shape p*(s) (p*_t = p*_tt = 0), e.g. the equilibrium of the model
                     rod under a uniform m_c = K_2 u*, which is a constant-curvature arc when g = 0
                     and is exactly reachable by the rod (it includes the stretch gravity causes).
  ArcSweepTarget     an unstretched arc whose curvature varies in time,
                     u(t) = u0 + u1 sin(2 pi f t): p*(s) = int_0^s (-sin(u r), cos(u r)) dr.
and two made of the arm's own chambers, reachable by construction:
  pressure_pattern   the arm's equilibrium under a seeded random pressure pattern (static);
  pressure_program   the arm's own response (the simulator's, from its initial state, through
                     the actuator's lag) to a seeded smooth random pressure program whose content
                     reaches up to `frequency` (ResponseTarget; dynamic).
All arrays are (N, 2) in (y, z) on the node grid.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from soft_arm_common.errors import InputError, ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_model.chambers import SegmentProjection
from soft_arm_model.chambers import chamber_fields as fields_of_pressures
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import RodParams
from soft_arm_model.statics import StaticSolveError, solve_static

# The plausible envelope of a target (what a target node may publish and a controller accepts):
# every node within REACH rod lengths of the base (no arm of ours doubles its length), speeds within
# SPEED lengths per second and accelerations within ACCELERATION lengths per second squared, and an
# arc that turns by at most MAX_TURN over the rod (beyond one full turn a planar arm meets itself).
REACH, SPEED, ACCELERATION, MAX_TURN = 2.0, 50.0, 1.0e4, 2.0 * math.pi

TARGET = Section("target", (
    Param("type", "static_shape", doc="static_shape, arc_sweep, pressure_shape (the arm's equilibrium under a "
          "chamber pressure pattern), pressure_sweep (between two such shapes), pressure_pattern (the equilibrium "
          "under a seeded random pattern) or pressure_program (the arm's response to a seeded random program)",
          choices=("static_shape", "arc_sweep", "pressure_shape", "pressure_sweep", "pressure_pattern",
                   "pressure_program"), dynamic=True),
    Param("curvature", 2.0, "1/m", "static_shape: equilibrium of the model rod under m_c = K_2 * curvature",
          dynamic=True),
    Param("u0", 2.0, "1/m", "arc_sweep: mean curvature", dynamic=True),
    Param("u1", 1.0, "1/m", "arc_sweep: curvature amplitude", dynamic=True),
    Param("frequency", 0.2, "Hz", "arc_sweep: u(t) = u0 + u1 sin(2 pi frequency t); pressure_sweep: the sweep's; "
          "pressure_program: the highest frequency of the program", dynamic=True, low=0.0),
    Param("fraction", 0.5, "-", "pressure_shape, pressure_sweep: chamber pressure as a fraction of allocation.p_max; "
          "pressure_pattern, pressure_program: pressures within fraction * [p_min, p_max]", dynamic=True,
          low=0.0, high=1.0),
    Param("seed", 0, "-", "pressure_pattern, pressure_program: the seed of the random pattern or program",
          dynamic=True, integer=True, low=0),
    Param("duration", 30.0, "s", "pressure_program: the program's length (the target holds still after it)",
          dynamic=True, low=0.0, low_open=True),
    Param("chamber", 0, "-", "pressure_*: the pressurised chamber of every segment (shape A)", dynamic=True,
          integer=True, low=0),
    Param("chamber_b", 1, "-", "pressure_sweep: the chamber of shape B", dynamic=True, integer=True, low=0),
), "The task-space target p*(s, t)")
TARGET_FIELDS = {"static_shape": ("type", "curvature"), "arc_sweep": ("type", "u0", "u1", "frequency"),
                 "pressure_shape": ("type", "fraction", "chamber"),
                 "pressure_sweep": ("type", "fraction", "chamber", "chamber_b", "frequency"),
                 "pressure_pattern": ("type", "fraction", "seed"),
                 "pressure_program": ("type", "fraction", "seed", "frequency", "duration")}
PROGRAM_COMPONENTS = 5   # pressure_program: sinusoids per chamber, at frequency * k / 5, k = 1..5
PROGRAM_RAMP = 2.0       # [s] pressure_program: the program fades in from vented chambers over this time


@dataclass(frozen=True)
class TargetSample:
    p: np.ndarray      # [m]      (N, 2)
    p_t: np.ndarray    # [m/s]    (N, 2)
    p_tt: np.ndarray   # [m/s^2]  (N, 2)


class Target:
    """A task-space target p*(s, t): called with t [s], it gives the TargetSample at t. Built from a
    scenario with from_scenario (the true arm's rod, and its chambers for the pressure_* types)."""

    def __call__(self, t: float) -> TargetSample:
        raise NotImplementedError

    @staticmethod
    def from_sections(target: dict | None, rod: RodParams, allocation: dict | None, response=None) -> Target:
        """The target of a scenario's target: section on the arm `rod`, with the chambers of its
        allocation: section (validated whether or not allocation is on; the pressure_* types need
        one). response: see build_target (pressure_program)."""
        from .allocation import geometry_from_section

        geometry = None if not allocation else geometry_from_section(allocation, rod.length)
        return build_target(target, rod, geometry, response)

    @classmethod
    def from_scenario(cls, scenario) -> Target:
        """The target a loaded scenario (soft_arm_bringup.scenario.Scenario) describes; a
        pressure_program is the response of the scenario's simulator (its sim: and initial:)."""
        d = scenario.sections
        response = None
        if (d.get("target") or {}).get("type") == "pressure_program":
            from soft_arm_sim.response import OpenLoopResponse  # the one target the simulator makes

            response = OpenLoopResponse(scenario.sim, scenario.initial)
        return cls.from_sections(d.get("target"), scenario.sim.rod, d.get("allocation"), response)


class StaticShapeTarget(Target):
    def __init__(self, p: np.ndarray):
        self.p = np.asarray(p, dtype=float).copy()
        self._zero = np.zeros_like(self.p)

    def __call__(self, t: float) -> TargetSample:
        return TargetSample(self.p, self._zero, self._zero)


class ArcSweepTarget(Target):
    """Arc of curvature u(t) = u0 + u1 sin(2 pi f t) [1/m], arc length parametrised (unstretched)."""

    def __init__(self, s_nodes: np.ndarray, u0: float, u1: float = 0.0, frequency: float = 0.0, order: int = 24):
        self.s = np.asarray(s_nodes, dtype=float)
        self.u0, self.u1, self.f = float(u0), float(u1), float(frequency)
        x, w = np.polynomial.legendre.leggauss(order)
        # Gauss points on [0, s_j] for every node: r = s_j (x + 1)/2, weight s_j w / 2.
        self._r = 0.5 * self.s[:, None] * (x[None, :] + 1.0)
        self._w = 0.5 * self.s[:, None] * w[None, :]

    def curvature(self, t: float):
        ph = 2.0 * math.pi * self.f * t
        u = self.u0 + self.u1 * math.sin(ph)
        u_t = self.u1 * 2.0 * math.pi * self.f * math.cos(ph)
        u_tt = -self.u1 * (2.0 * math.pi * self.f) ** 2 * math.sin(ph)
        return u, u_t, u_tt

    def __call__(self, t: float) -> TargetSample:
        u, u_t, u_tt = self.curvature(t)
        phi = u * self._r
        c, s = np.cos(phi), np.sin(phi)
        r, w = self._r, self._w
        p = np.stack([(-s * w).sum(1), (c * w).sum(1)], axis=1)
        dp = np.stack([(-r * c * w).sum(1), (-r * s * w).sum(1)], axis=1)         # dp/du
        d2p = np.stack([(r * r * s * w).sum(1), (-r * r * c * w).sum(1)], axis=1)  # d2p/du2
        return TargetSample(p, dp * u_t, d2p * u_t**2 + dp * u_tt)


def _needs_chambers(geometry) -> None:
    if geometry is None:
        raise ParameterError("target.type = pressure_*: needs the chambers (an allocation: section)")


def chamber_fields(params: RodParams, geometry, pressures: np.ndarray, with_n_c: bool = True):
    """The realised m_c (..., N-1) [N m] and n_c (..., N-1, 2) [N] of chamber pressures
    (..., n_seg, alpha) [Pa] on this rod's grid (soft_arm_model.chambers.chamber_fields)."""
    cells = SegmentProjection(Grid(params.length, params.n_nodes), geometry.boundaries)
    return fields_of_pressures(cells, geometry, pressures, with_n_c)


def pressure_equilibrium(params: RodParams, geometry, pressures: np.ndarray, with_n_c: bool) -> np.ndarray:
    """p (N, 2) [m]: the arm's static equilibrium under chamber pressures (n_seg, alpha) [Pa]."""
    m_c, n_c = chamber_fields(params, geometry, pressures, with_n_c)
    return solve_static(params, m_c=m_c, n_c=n_c if n_c.any() else None).p


def pressure_shape(params: RodParams, geometry, fraction: float, chamber: int) -> np.ndarray:
    """p (N, 2) [m]: the arm's static equilibrium with `chamber` of every segment at fraction *
    p_max (the others vented), the realised m_c applied as the simulator applies it, and n_c
    wherever the rod gets it (allocation.n_c_mode account and design; not cancel, the paper's
    antagonistic pairs)."""
    _needs_chambers(geometry)
    alpha = len(geometry.offsets)
    if not 0 <= chamber < alpha:
        raise ParameterError(f"target.chamber = {chamber!r}: must be a chamber index < {alpha}")
    pressures = np.zeros((geometry.n_segments, alpha))
    pressures[:, chamber] = fraction * geometry.p_max
    return pressure_equilibrium(params, geometry, pressures, geometry.n_c_mode != "cancel")


def pressure_pattern(geometry, fraction: float, seed: int) -> np.ndarray:
    """Pressures (n_seg, alpha) [Pa], each drawn uniformly in fraction * [p_min, p_max] (seeded)."""
    _needs_chambers(geometry)
    rng = np.random.default_rng(seed)
    return rng.uniform(fraction * geometry.p_min, fraction * geometry.p_max,
                       (geometry.n_segments, len(geometry.offsets)))


def pressure_program(geometry, fraction: float, seed: int, frequency: float, duration: float,
                     dt: float) -> np.ndarray:
    """Pressures (T, n_seg, alpha) [Pa] at t_k = k dt, k = 0..T-1 over [0, duration]: per chamber
    a sum of PROGRAM_COMPONENTS sinusoids at frequency * k / PROGRAM_COMPONENTS [Hz] with seeded
    random amplitudes and phases, scaled to span fraction * [p_min, p_max] over the program, and
    faded in from zero (vented, the arm's initial state) by (1 - cos(pi t / PROGRAM_RAMP)) / 2.
    Smooth, band-limited to `frequency` (the fade's own content is below 0.25 Hz), within bounds."""
    _needs_chambers(geometry)
    if not frequency > 0:
        raise ParameterError(f"target.frequency = {frequency!r}: a pressure_program needs frequency > 0 [Hz]")
    rng = np.random.default_rng(seed)
    shape = (geometry.n_segments, len(geometry.offsets))
    freqs = frequency * np.arange(1, PROGRAM_COMPONENTS + 1) / PROGRAM_COMPONENTS
    amp = rng.standard_normal((*shape, PROGRAM_COMPONENTS))
    phase = rng.uniform(0.0, 2.0 * math.pi, (*shape, PROGRAM_COMPONENTS))
    t = dt * np.arange(round(duration / dt) + 1)
    x = np.einsum("sck,tsck->tsc", amp, np.sin(2.0 * math.pi * freqs * t[:, None, None, None] + phase))
    lo, hi = x.min(axis=0), x.max(axis=0)
    unit = (x - lo) / np.where(hi > lo, hi - lo, 1.0)                      # [0, 1] over the program
    p_lo, p_hi = fraction * geometry.p_min, fraction * geometry.p_max
    fade = np.where(t < PROGRAM_RAMP, 0.5 * (1.0 - np.cos(math.pi * np.minimum(t, PROGRAM_RAMP) / PROGRAM_RAMP)),
                    1.0)
    return fade[:, None, None] * (p_lo + (p_hi - p_lo) * unit)


class ResponseTarget(Target):
    """The arm's sampled motion as a target: p (T, N, 2) [m] and p_t [m/s] at t_k = k dt [s], p_tt
    [m/s^2] by second-order differences of p_t. Between samples linear; after the last, the last
    shape at rest."""

    def __init__(self, dt: float, p: np.ndarray, p_t: np.ndarray):
        self.dt, self.p, self.p_t = float(dt), np.asarray(p, float), np.asarray(p_t, float)
        self.p_tt = np.gradient(self.p_t, self.dt, axis=0, edge_order=2) if len(p) > 2 else np.zeros_like(self.p)
        self._zero = np.zeros_like(self.p[0])

    def __call__(self, t: float) -> TargetSample:
        x = max(t, 0.0) / self.dt
        k = round(x)
        last = len(self.p) - 1
        if k > last or (k == last and x > last):
            return TargetSample(self.p[-1], self._zero, self._zero)
        if abs(x - k) <= 1e-9 * max(1.0, x):   # on a sample (the control steps)
            return TargetSample(self.p[k], self.p_t[k], self.p_tt[k])
        k0 = int(math.floor(x))
        w = x - k0
        p, p_t, p_tt = ((1.0 - w) * a[k0] + w * a[k0 + 1] for a in (self.p, self.p_t, self.p_tt))
        return TargetSample(p, p_t, p_tt)


class BlendTarget(Target):
    """p*(t) = p_a + (p_b - p_a) (1 - cos(2 pi f t)) / 2: a smooth sweep between two shapes."""

    def __init__(self, p_a: np.ndarray, p_b: np.ndarray, frequency: float):
        self.p_a, self.d, self.w = np.asarray(p_a, float), np.asarray(p_b, float) - p_a, 2.0 * math.pi * frequency

    def __call__(self, t: float) -> TargetSample:
        c, s = math.cos(self.w * t), math.sin(self.w * t)
        return TargetSample(self.p_a + 0.5 * (1.0 - c) * self.d, 0.5 * self.w * s * self.d,
                            0.5 * self.w**2 * c * self.d)


def check_envelope(sample: TargetSample, length: float, where: str = "Target") -> None:
    """InputError naming the field and the value unless sample (p*, p*_t, p*_tt (N, 2)) lies in the
    plausible envelope (REACH, SPEED, ACCELERATION) of a rod of this length [m]."""
    for name, arr, bound, unit in (("p", sample.p, REACH * length, "m"), ("p_t", sample.p_t, SPEED * length, "m/s"),
                                   ("p_tt", sample.p_tt, ACCELERATION * length, "m/s^2")):
        size = np.hypot(arr[:, 0], arr[:, 1])
        bad = np.flatnonzero(~(size <= bound))   # nan included
        if bad.size:
            j = int(bad[0])
            raise InputError(f"{where}.{name}[{j}] = ({arr[j, 0]:.6g}, {arr[j, 1]:.6g}) {unit}: outside the envelope "
                             f"(|{name}| <= {bound:.6g} {unit} for a rod of l = {length:g} m; targets.py)")


def _check_turn(label: str, u: float, length: float) -> None:
    """ParameterError unless the curvature u [1/m] turns an arc of this length by at most MAX_TURN."""
    if not (abs(u) * length <= MAX_TURN):
        raise ParameterError(f"{label} = {u!r}: must be finite with |{label}| <= {MAX_TURN / length:.6g} 1/m "
                             f"(one full turn over l = {length:g} m)")


def check_target_section(section: dict | None) -> dict:
    """A scenario's `target:` section against its schema: only the fields of its type (a field of
    another type is refused by name), each against its rule; returns all of TARGET's values."""
    d = dict(section or {})
    kind = d.get("type", "static_shape")
    TARGET["type"].check(kind, "target.type")
    unknown = set(d) - set(TARGET_FIELDS[kind])
    if unknown:
        raise ParameterError(f"target: unknown field(s) {sorted(map(str, unknown))} for type {kind}; "
                             f"known: {sorted(TARGET_FIELDS[kind])}")
    return TARGET.check(TARGET.merge(d))


def build_target(section: dict | None, params: RodParams, geometry=None, response=None) -> Target:
    """A scenario's `target:` section (the fields of its type only) as a target p*(t); the
    pressure_* types need the chamber geometry (allocation.geometry_from_section), and
    pressure_program the arm's response: an object with the control period `dt` [s], called with
    m_c (K, N-1) [N m], n_c (K, N-1, 2) [N] and the pressures (K, n_seg, alpha) [Pa] that make them
    for K control steps, that returns the arm's p and p_t (K + 1, N, 2) at the steps
    (soft_arm_sim.response.OpenLoopResponse)."""
    d = dict(section or {"type": "static_shape", "curvature": 2.0})
    v = check_target_section(d)
    kind = v["type"]
    target = _build(kind, v, params, geometry, response)
    period = 1.0 / v["frequency"] if "frequency" in TARGET_FIELDS[kind] and v["frequency"] > 0 else 0.0
    check = (0.0,) if period == 0.0 else period * np.arange(8) / 8   # a sweep: over one period
    if isinstance(target, ResponseTarget):   # every sample of the motion
        check = target.dt * np.arange(len(target.p))
    for t in check:
        try:
            check_envelope(target(t), params.length, f"target at t = {t:g} s: p*")
        except InputError as e:
            raise ParameterError(f"{e} ({', '.join(f'target.{k} = {v[k]!r}' for k in TARGET_FIELDS[kind][1:])})"
                                 ) from None
    return target


def _build(kind: str, v: dict, params: RodParams, geometry, response=None):
    if kind == "pressure_pattern":
        pressures = pressure_pattern(geometry, v["fraction"], v["seed"])
        try:
            return StaticShapeTarget(pressure_equilibrium(params, geometry, pressures, True))
        except StaticSolveError as e:
            raise ParameterError(f"target.seed = {v['seed']!r}: no equilibrium of the arm under its pressure "
                                 f"pattern ({e})") from None
    if kind == "pressure_program":
        if response is None:
            raise ParameterError("target.type = pressure_program: the arm's response needs the simulator "
                                 "(Target.from_scenario; the in-process run and the studies make it)")
        pressures = pressure_program(geometry, v["fraction"], v["seed"], v["frequency"], v["duration"], response.dt)
        m_c, n_c = chamber_fields(params, geometry, pressures[:-1])
        p, p_t = response(m_c, n_c, pressures[:-1])
        return ResponseTarget(response.dt, p, p_t)
    if kind == "static_shape":
        _check_turn("target.curvature", v["curvature"], params.length)
        try:
            shape = solve_static(params, m_c=np.full(params.n_nodes - 1, params.k2 * v["curvature"]))
        except StaticSolveError as e:
            raise ParameterError(f"target.curvature = {v['curvature']!r}: no equilibrium of the rod under "
                                 f"m_c = K_2 * curvature ({e})") from None
        return StaticShapeTarget(shape.p)
    if kind == "pressure_shape":
        return StaticShapeTarget(pressure_shape(params, geometry, v["fraction"], v["chamber"]))
    if kind == "pressure_sweep":
        return BlendTarget(pressure_shape(params, geometry, v["fraction"], v["chamber"]),
                           pressure_shape(params, geometry, v["fraction"], v["chamber_b"]), v["frequency"])
    _check_turn("|target.u0| + |target.u1|", abs(v["u0"]) + abs(v["u1"]), params.length)
    return ArcSweepTarget(Grid(params.length, params.n_nodes).s_nodes, v["u0"], v["u1"], v["frequency"])


def target_of_type(values: dict) -> dict:
    """The fields of values (all of TARGET's) that its type uses."""
    return {k: values[k] for k in TARGET_FIELDS.get(values["type"], values)}
