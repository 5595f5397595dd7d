"""The controller's two stages, as every user runs them (the nodes, Controller in process, and
replay --regression):

    OuterStage   state, target          -> outer-loop solve (theta*, K_v) + theta* derivative filter
    InnerStage   state, outer command   -> eq. (m_c) -> chamber allocation -> actuation

and their settings from a scenario's `controller:` section (the schema sections of gains.py).
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_model.rod_params import ROD, RodParams, rod_from_dict

from .allocation import AllocationResult, Allocator, ChamberGeometry, allocate, allocation_geometry
from .derivative_filter import DerivativeFilter
from .gains import FILTER, INNER, LAWS, OUTER, FilterParams, InnerLoopGains, OuterLoopGains
from .inner_loop import InnerLoop
from .outer_axial import AxialOuterLoop
from .outer_loop import STATUS_HELD, STATUS_OK, OuterLoop, OuterLoopResult
from .outer_loop_baseline import BaselineOuterLoop
from .physical import ADAPT_STATE, PHYSICAL, PhysicalGains, PhysicalInnerLoop, PhysicalOuterLoop
from .targets import TargetSample

# Actuation status (soft_arm_msgs/Actuation STATUS_*).
ACTUATION_OK, ACTUATION_SATURATED = 0, 1
AXIAL_NEEDS_DESIGN = ("controller.outer.solver = 'axial' designs an axial force n_c: with chambers, set "
                      "allocation.n_c_mode: design, so that the pressures realise it (or use ideal actuation)")

PHYSICAL_AXIAL_NEEDS_DESIGN = ("controller.physical.axial = true designs an axial force n_c*: with chambers, set "
                               "allocation.n_c_mode: design, so that the pressures realise it (or use ideal "
                               "actuation)")


def realises_n_c(geometry: ChamberGeometry | None) -> bool:
    """Whether the actuation can apply a designed n_c: ideal, or chambers in n_c_mode "design"."""
    return geometry is None or geometry.n_c_mode == "design"


@dataclass(frozen=True)
class ControllerSettings:
    outer: OuterLoopGains = OuterLoopGains()
    inner: InnerLoopGains = InnerLoopGains()
    filter: FilterParams = FilterParams()
    solver: str = "sweep"
    baseline_max_nfev: int = 30
    midpoint: bool = True
    law: str = "paper"                      # "paper" (eq. (m_c) and the design equation) or "physical"
    physical: PhysicalGains = PhysicalGains()
    global_start: str = "previous"          # solver "global": "previous" (a continuation) or "sweep"


SECTION_KEYS = ("law", "outer", "inner", "filter", "physical", "model")
# controller.model: the controller's own rod, any field of rod: (its errors say controller.model.<field>)
MODEL = replace(ROD, name="controller.model", doc="The controller's own rod model (overrides of rod:)")


def controller_settings(section: dict | None) -> ControllerSettings:
    """A scenario's `controller:` section: law, and {outer, inner, filter, physical} as the schema
    sections of gains.py and physical.py (`model` is the controller's own rod: controller_rod)."""
    section = {} if section is None else section
    if not isinstance(section, dict):
        raise ParameterError(f"controller: must be a mapping with {', '.join(SECTION_KEYS)}, got {section!r}")
    unknown = set(section) - set(SECTION_KEYS)
    if unknown:
        raise ParameterError(f"controller: unknown field(s) {sorted(unknown)}; known: {sorted(SECTION_KEYS)}")
    law = LAWS.check(LAWS.merge({"law": section.get("law", "paper")}))["law"]
    outer = OUTER.check(OUTER.merge(section.get("outer"), "controller.outer"))
    inner = INNER.check(INNER.merge(section.get("inner"), "controller.inner"))
    filt = FILTER.merge(section.get("filter"), "controller.filter")
    physical = PHYSICAL.check(PHYSICAL.merge(section.get("physical"), "controller.physical"))
    solver, nfev, midpoint = outer.pop("solver"), outer.pop("baseline_max_nfev"), inner.pop("midpoint")
    global_start = outer.pop("global_start")
    return ControllerSettings(OuterLoopGains(**outer), InnerLoopGains(**inner), FilterParams(**filt), solver, nfev,
                              midpoint, law, PhysicalGains(**physical), global_start)


def controller_rod(rod_section: dict | None, controller_section: dict | None) -> dict:
    """The controller's rod model: the scenario's rod with the controller's `model:` overrides
    (e.g. a Young's modulus 20 % low), so that model mismatch can be studied. `model.scale`
    gives a field as a factor of the arm's own value, whatever the arm: {youngs_modulus: 0.8,
    density: 1.1} is a model 20 % soft and 10 % heavy (a field is given one way or the other)."""
    model = (controller_section or {}).get("model") or {}
    if not isinstance(model, dict):
        raise ParameterError(f"controller.model: must be a mapping of rod fields, got {model!r}")
    model = dict(model)
    scale = model.pop("scale", None)
    MODEL.refuse_unknown(model)
    out = {**(rod_section or {}), **model}
    if scale is None:
        return out
    if not isinstance(scale, dict) or not scale:
        raise ParameterError(f"controller.model.scale: must be a mapping of rod fields to factors, got {scale!r}")
    MODEL.refuse_unknown(scale, "controller.model.scale")
    arm = ROD.merge(rod_section)
    for key, factor in scale.items():
        where = f"controller.model.scale.{key}"
        if key in model:
            raise ParameterError(f"{where}: controller.model.{key} is given too; give the field or its factor")
        if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not math.isfinite(factor) \
                or factor <= 0:
            raise ParameterError(f"{where} = {factor!r}: must be a finite number > 0 (the model's over the arm's)")
        if isinstance(arm[key], bool) or not isinstance(arm[key], (int, float)):
            raise ParameterError(f"{where}: rod.{key} = {arm[key]!r} is not a number to scale")
        out[key] = factor * arm[key]
    return out


def check_controller_section(section: dict | None) -> None:
    """A scenario's `controller:` section against its schema: every subsection's keys and values,
    and the model's fields (rod fields), refused by name (ParameterError)."""
    controller_settings(section)
    MODEL.check(MODEL.merge(controller_rod({}, section)))


@dataclass
class OuterCommand:
    """What the outer-loop node publishes: the solve and the filtered theta* triple (result is None
    for a command read back from a message, which carries only the triple)."""

    result: OuterLoopResult | None
    theta_star: np.ndarray      # [rad] (N-1,)
    theta_star_t: np.ndarray    # [rad/s] (N-1,)
    theta_star_tt: np.ndarray   # [rad/s^2] (N-1,)
    n_c_star: np.ndarray | None = None   # [N] (N-1,) designed axial force (solver "axial"), else None


class OuterStage:
    """Outer-loop solve plus the theta* derivative filter (the outer-loop node's core)."""

    def __init__(self, params: RodParams, dt: float, gains=OuterLoopGains(), filt=FilterParams(),
                 solver: str = "sweep", baseline_max_nfev: int = 30, law: str = "paper",
                 physical: PhysicalGains = PhysicalGains(), global_start: str = "previous"):
        OUTER["solver"].check(solver, "controller.outer.solver")
        OUTER["global_start"].check(global_start, "controller.outer.global_start")
        self.law = law
        self.physical = PhysicalOuterLoop(params, physical.ramp, physical.axial, physical.ramp_rates) \
            if law in ("physical", "pcc") \
            else None
        if solver in ("sweep", "global"):
            self.solver = OuterLoop(params, gains, global_solve=solver == "global", global_start=global_start)
        elif solver == "axial":
            self.solver = AxialOuterLoop(params, gains)
        else:
            self.solver = BaselineOuterLoop(params, gains, max_nfev=baseline_max_nfev)
        self.filter = DerivativeFilter(params.n_nodes - 1, dt, filt.bandwidth)
        self._last: OuterCommand | None = None

    @classmethod
    def from_settings(cls, params: RodParams, dt: float, settings: ControllerSettings) -> OuterStage:
        return cls(params, dt, settings.outer, settings.filter, settings.solver, settings.baseline_max_nfev,
                   settings.law, settings.physical, settings.global_start)

    def retune(self, settings: ControllerSettings) -> None:
        """A run-time change of the dynamic parameters (the node's post-set, and replay
        --regression at the change's stamp): the outer gains apply from the next step."""
        self.solver.gains = settings.outer

    def step(self, state, target: TargetSample) -> OuterCommand:
        """state: p, v (N, 2), theta (N-1,) (a RodKinematics); target at the same time."""
        if self.physical is not None:
            return self._physical_step(state, target)
        try:
            res = self.solver.solve(state.p, state.v, target, theta=state.theta)
            ok = (np.all(np.isfinite(res.theta_star)) and np.all(np.isfinite(res.k_v))
                  and (res.n_c_star is None or np.all(np.isfinite(res.n_c_star))))
        except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:
            res, ok = None, False
            err = str(e)
        if not ok:
            if self._last is None:
                raise RuntimeError("outer loop failed on its first step")
            held = self._last.result
            res = OuterLoopResult(held.theta_star, held.k_v, held.residual, held.residual_abs, held.residual_rel,
                                  0, 0.0, STATUS_HELD, held.solver,
                                  message=f"solver failed ({err if res is None else 'non-finite output'}); held",
                                  n_c_star=held.n_c_star)
        th, th_t, th_tt = self.filter.update(res.theta_star)
        self._last = OuterCommand(res, res.theta_star, th_t, th_tt, res.n_c_star)
        return self._last

    def _physical_step(self, state, target: TargetSample) -> OuterCommand:
        t0 = time.perf_counter()
        th, th_t, th_tt = self.physical.command(state, target)
        n = th.size + 1
        n_c_star = self.physical.n_c_star(state, target, th) if self.physical.axial else None
        res = OuterLoopResult(th, np.zeros((n, 2)), np.zeros((n, 2)), 0.0, 0.0, 0, time.perf_counter() - t0,
                              STATUS_OK, "physical", "K_v is not used by the physical law", n_c_star=n_c_star)
        self._last = OuterCommand(res, th, th_t, th_tt, n_c_star)
        return self._last


@dataclass
class Actuation:
    """What the inner-loop node publishes: designed and realised inputs of one control step."""

    m_c_design: np.ndarray              # [N m] (N-1,) eq. (m_c) on the hinges
    m_c: np.ndarray                     # [N m] (N-1,) realised (= m_c_design without allocation)
    n_c: np.ndarray | None              # [N] (N-1, 2) realised local force, None without allocation
    allocation: AllocationResult | None
    status: int = ACTUATION_OK
    message: str = ""
    compute_time: float = 0.0           # [s] wall time of the stage


UNMET = 1e-3   # [-] of a segment's authority: a designed m or n the chambers miss by more is unmet (anti-windup)


class InnerStage:
    """Inner loop, eq. (m_c), then chamber allocation when a geometry is given (the inner-loop
    node's core)."""

    def __init__(self, params: RodParams, dt: float, gains=InnerLoopGains(), midpoint: bool = True,
                 geometry: ChamberGeometry | None = None, law: str = "paper",
                 physical: PhysicalGains = PhysicalGains()):
        if law in ("physical", "pcc"):
            if geometry is not None and physical.segments != geometry.n_segments:
                physical = PhysicalGains(**{**physical.__dict__, "segments": geometry.n_segments})
            self.inner = PhysicalInnerLoop(params, physical, dt, pcc=law == "pcc")
        else:
            self.inner = InnerLoop(params, gains, dt, midpoint)
        self.allocator = None if geometry is None else Allocator(geometry, self.inner.grid,
                                                                 (params.k2, float(params.k1[1])))
        self.takes_n_c = realises_n_c(geometry)   # whether a command's n_c* can be applied

    @classmethod
    def from_settings(cls, params: RodParams, dt: float, settings: ControllerSettings,
                      geometry: ChamberGeometry | None = None) -> InnerStage:
        return cls(params, dt, settings.inner, settings.midpoint, geometry, settings.law, settings.physical)

    def keep_learnt(self, old: InnerStage | None) -> InnerStage:
        """This stage in place of `old` after a run-time change (the node's post-set, and replay
        --regression at the change's stamp): the integral keeps what it learnt."""
        for name in ("integral", "integral_axial", "integral_input"):
            if (old is not None and hasattr(old.inner, name) and hasattr(self.inner, name)
                    and getattr(old.inner, name).shape == getattr(self.inner, name).shape):
                setattr(self.inner, name, getattr(old.inner, name))
        for name in ADAPT_STATE:   # adapt's estimate and its data, where both stages adapt
            if old is not None and hasattr(old.inner, name) and hasattr(self.inner, name) \
                    and old.inner.grid.n_nodes == self.inner.grid.n_nodes \
                    and old.inner.gains.segments == self.inner.gains.segments:
                setattr(self.inner, name, getattr(old.inner, name))
        for name in ("rest_m", "rest_n"):   # rest_offset's, taken at the run's first state, not at the change
            if (old is not None and getattr(old.inner, name, None) is not None and hasattr(self.inner, name)
                    and old.inner.grid.n_nodes == self.inner.grid.n_nodes):
                setattr(self.inner, name, getattr(old.inner, name))
        return self

    def step(self, state, cmd) -> Actuation:
        """state: p, v (N, 2), theta, omega (N-1,); cmd: theta_star, theta_star_t, theta_star_tt (N-1,)."""
        t0 = time.perf_counter()
        axial = cmd.n_c_star   # (the allocator refuses it by name in a mode that cannot realise it)
        extra = {}
        if axial is not None and isinstance(self.inner, PhysicalInnerLoop):
            axial = self.inner.n_c(state.p, cmd.theta_star, axial)   # n_c* less the stretch integral
        elif axial is not None:
            extra = {"n_c": axial}
        m_c = self.inner.m_c(state.p, state.theta, state.omega, cmd.theta_star, cmd.theta_star_t,
                             cmd.theta_star_tt, v=state.v, **extra)
        physical = isinstance(self.inner, PhysicalInnerLoop)
        if self.allocator is None:
            if physical:
                self.inner.realised(m_c)
            n_c = None
            if axial is not None:
                n_c = np.zeros((axial.size, 2))
                n_c[:, 1] = axial
            return Actuation(m_c, m_c, n_c, None, compute_time=time.perf_counter() - t0)
        a = allocate(self.allocator, m_c, axial)
        if physical:
            self.inner.realised(a.m_c)
        if physical and self.inner.gains.holds_unmet:
            self.inner.hold_unmet(*self.allocator.unmet, *(UNMET * x for x in self.allocator.authority))
        out = Actuation(m_c, a.m_c, a.n_c, a)
        if a.saturated.any():
            out.status = ACTUATION_SATURATED
            out.message = f"{int(np.count_nonzero(a.saturated))} chamber(s) at a pressure bound"
        out.compute_time = time.perf_counter() - t0
        return out


class Controller:
    """The two stages in process, one control step at a time. Built from a scenario with
    from_scenario: the controller's own rod (controller_rod) and its chambers on that rod."""

    def __init__(self, params: RodParams, dt: float, settings: ControllerSettings = ControllerSettings(),
                 geometry: ChamberGeometry | None = None):
        if settings.solver == "axial" and settings.law == "paper" and not realises_n_c(geometry):
            raise ParameterError(AXIAL_NEEDS_DESIGN)
        if settings.physical.axial and settings.law in ("physical", "pcc") and not realises_n_c(geometry):
            raise ParameterError(PHYSICAL_AXIAL_NEEDS_DESIGN)
        self.model = params   # the controller's own rod
        self.settings = settings
        self.outer = OuterStage.from_settings(params, dt, settings)
        self.inner = InnerStage.from_settings(params, dt, settings, geometry)

    def step(self, state, target: TargetSample) -> tuple[OuterCommand, Actuation]:
        cmd = self.outer.step(state, target)
        return cmd, self.inner.step(state, cmd)

    @classmethod
    def from_sections(cls, rod: dict | None, controller: dict | None, allocation: dict | None,
                      control_period: float) -> Controller:
        """The controller of a scenario's rod:, controller: and allocation: sections (or of the
        nodes' parameters, as replay reads them from a bag): its model is the rod with controller.model
        applied, and its chambers are laid out on the model's length (the controller knows no other)."""
        model = rod_from_dict(controller_rod(rod, controller))
        geometry = allocation_geometry(allocation, model.length)
        return cls(model, control_period, controller_settings(controller), geometry)

    @classmethod
    def from_scenario(cls, scenario) -> Controller:
        """The controller a loaded scenario (soft_arm_bringup.scenario.Scenario) describes."""
        d = scenario.sections
        return cls.from_sections(d.get("rod"), d.get("controller"), d.get("allocation"), scenario.sim.control_period)
