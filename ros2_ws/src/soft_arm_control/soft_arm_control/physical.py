"""The controller for physical arms (`controller.law: physical`), in the paper's inner-outer
structure, designed to work through a zero-order hold at 50 to 200 Hz and a lagging actuator.
Derivation, stability argument, the study and what failed: docs/physical_control.md.

Outer loop: theta*(s, t) is the target's own rotation, the angle of its tangent p*_s
(theta* = atan2(-p*_s,y, p*_s,z) on every element), with theta*_t and theta*_tt from p*_t and
p*_tt, reached from the arm's first measured shape along a minimum-jerk ramp. It is continuous in
the state (it does not depend on it), unlike the paper's design equation, whose theta* jumps when
p~_t changes sign. K_v is not used by this law (reported as 0).

Inner loop, quasi-static:
    m_c = K_2 u(theta*) - M_g(theta*) - W k_i I,     dI/dt = G e,   e = shape(phi) - shape(theta*)
  - K_2 u* - M_g holds the shape theta* at rest against gravity. M_g,i = sum_{e >= i} ds (a_e x N_e)
    is the moment of the weight distal to hinge i: the internal force N_e = sum_{j > e} m_j g comes
    from the momentum balance integrated from the free tip (singular perturbation: shear and
    extension are fast and stiff, so their forces are taken quasi-static, never from measured
    strains times K_1); a_e are the unit tangents of theta*.
  - The integral removes what a wrong model leaves: G (task_gain) is the least-squares inverse of
    the model's linearised static compliance from segment moments to the centreline's shape, and
    phi the measured tangent rotation, which the fast shear-rotation mode hardly moves. W spreads
    the n_seg segment values onto the hinges, as the chambers act.
Nothing cancels the rod's passive stiffness or gravity: the law adds a slow loop to a passive arm.

Axial force (`axial: true`, Step 17 item 1): a pair of chambers makes m_c *and* n_c per segment,
and a target made by pressures carries a stretch that only n_c makes. The outer loop then designs
    n_c* = K_a (lambda* - 1) - b_3(theta*) . N_g,     lambda* = |p*_s|
(the element force of eq. (total internal force) at the target, at rest, unsheared: K_a (q_3 - 1)
- n_c = b_3 . N_e with N_e = N_g, the distal weight), along the same ramp as theta*, and the
inner loop adds an integral of the stretch error, per segment,
    n_c = n_c* - k_i_axial K_a W I_a,   dI_a/dt = mean_seg(|p_s| - lambda*),
which removes what the model's K_a and weight get wrong (the axial mode is fast and stiff, so
its static compliance 1/K_a is local). The chambers realise the pair in allocation.n_c_mode
design (or the actuation is ideal).
The sheared hold (`shear_hold`, Step 17 items 5 and 7): K_2 u(theta*) - M_g is the hold of an
unsheared, unstretched rod. A rod's section turns from its tangent by the shear angle, and at
the base of a sideways arm the first element carries the whole weight across it, over half an
element: K_2 u there misses K_2 (shear angle) / (ds / 2). The sheared hold is the exact one of the
model (soft_arm_model.statics.hold_inputs, closed form) at the centreline of theta*'s tangents
with the target's stretch lambda* (n_c*'s): its m_c replaces the hold's (the dynamic feedforward
keeps its inertia and damping terms), its n_c replaces n_c*, and the integrals keep their
references. With the exact model and no integral it holds population arms sideways to 1e-4 %
where the unsheared hold leaves 27 and 47 % (docs/physical_control.md).
Damping from feedback (`damping_ratio` zeta > 0, Step 17 item 3): the same quasi-static inverse
G acts on the rate of the shape error, filtered to the model's slowest modes,
    m_c -= W (2 zeta / omega_1) G P_slow (d/dt shape_of(phi) - d/dt shape_of(theta*)),
P_slow the projection onto the unstretched shapes of the model rod's damping_modes slowest modes
of free vibration about its equilibrium, omega_1 the slowest one's frequency (slow_modes). G P_slow
turns a slow mode's rate into the moment that would hold that displacement (its modal stiffness
omega^2 M), so the gain adds up to zeta omega_1^2 / omega to that mode's decay rate, zeta omega_1
to the slowest (less where G, a least-squares inverse over the segments, misses the mode, and the
valves lag: on silicone_hanging at c = 0.05 1/s the pre-flight predicts 0.020 -> 0.92 1/s for
zeta = 0.3, against zeta omega_1 = 1.77). The filter keeps the fast modes, which the hold and the
valves' lag turn against a rate feedback, out of it: unfiltered (damping_modes 0) zeta = 0.024
already makes the model's 61 Hz mode grow at 1.0 1/s; filtered, zeta = 1.2 is stable (4.7 1/s).
The integral's filter (`integral_filter` tau_f > 0, Step 17 item 7): dI/dt = f, tau_f df/dt = G e - f
(exact for e held over the control period). At a mode of angular frequency omega the integral's
moment lags the displacement by 90 degrees, a negative damping of about k_i / omega^2; the filter
cuts it by 1 / (1 + (omega tau_f)^2), so that a mode the material damps little and the damping's
filter does not reach no longer bounds k_i (population arm 65: 0.0686 -> 1.55 1/s from the
pre-flight, at most 1 / (2 tau_f): preflight.integral_cap). Its lag enters the integral's own
loop where k_i nears 1 / tau_f; the pre-flight carries f as a state, so its margin and k_i rule
see both.
Optional k_p, k_d (a PD on the smoothed segment curvature, in units of K_2) are kept for the
study; they destabilise the arm through the hold (docs/physical_control.md) and default to 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import lru_cache

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import check_fields, from_dataclass, spec
from soft_arm_model.chambers import SegmentProjection, equal_segments
from soft_arm_model.grid import Grid, curvature
from soft_arm_model.rod import Rod, local_strain
from soft_arm_model.rod_params import RodParams
from soft_arm_model.statics import distal_weight, hold_inputs, solve_static

from .targets import TargetSample

# The law's designs (controller.physical.design): scenario field -> the value it takes where the
# scenario gives none. adaptive_at_p_min (the default) is adaptive whose allocation keeps the moment
# where a chamber is vented and the moment goes unmet (allocation.design_weight at_p_min);
# adaptive is step17 with the feedforward's scales estimated online (adapt, 2 s); step17 is the
# law the Step 17 population study first judged (docs/population.md, docs/physical_control.md);
# step10 is the fields' own defaults, the law as Step 10 shipped it. Some settings hold only where
# they can: rest_offset where the arm starts at rest with no input, the allocation's where there
# are chambers (design_settings).
STEP17 = {"controller.physical.axial": True, "allocation.n_c_mode": "design",
          "controller.physical.feedforward": "dynamic", "controller.physical.ramp_rates": False,
          "controller.physical.damping_ratio": 0.3, "controller.physical.shear_hold": True,
          "controller.physical.rest_offset": True, "controller.physical.integral_filter": 0.3,
          "preflight.design_k_i": True, "preflight.k_i_rule": "disturbance", "preflight.design_damping": True,
          "preflight.design_lead": True}
ADAPTIVE = {**STEP17, "controller.physical.adapt": 2.0}
DESIGNS = {"adaptive_at_p_min": {**ADAPTIVE, "allocation.design_weight": "at_p_min"}, "adaptive": ADAPTIVE,
           "step17": STEP17, "step10": {}}
DEFAULT_DESIGN = "adaptive_at_p_min"


@dataclass(frozen=True)
class PhysicalGains:
    """Gains of the physical law, as multiples of the rod's bending stiffness K_2."""

    k_i: float = field(default=0.5, metadata=spec("1/s", "rate of the quasi-static integral: the segment curvature "
                                                  "error it removes per second, as a fraction", dynamic=True, low=0.0))
    integral_filter: float = field(default=0.0, metadata=spec("s", "tau_f: time constant of a first-order "
                                                              "low-pass on the integral's input G e (0: none). The "
                                                              "integral feeds a mode of angular frequency omega back "
                                                              "as a negative damping of about k_i / omega^2; the "
                                                              "filter cuts that by 1 / (1 + (omega tau_f)^2) where "
                                                              "the material damps a mode little",
                                                              low=0.0, high=10.0))
    damping_ratio: float = field(default=0.0, metadata=spec("-", "zeta: damping the feedback adds to the model's "
                                                            "slowest mode (of free vibration about its equilibrium "
                                                            "under gravity, omega_1), through a gain 2 zeta / omega_1 "
                                                            "[s] on the rate of the shape error's slow modes (0: none)",
                                                            dynamic=True, low=0.0, high=2.0))
    damping_modes: int = field(default=2, metadata=spec("-", "the damping sees the shape error's rate projected onto "
                                                        "the model's slowest modes, at most this many, those the "
                                                        "command lags by at most 45 degrees through the hold and the "
                                                        "valves (0: unfiltered)",
                                                        integer=True, low=0))
    k_p: float = field(default=0.0, metadata=spec("-", "added curvature stiffness / K_2 on the smoothed error "
                                                  "(0: see docs/physical_control.md)", dynamic=True, low=0.0))
    k_d: float = field(default=0.0, metadata=spec("s", "curvature damping / K_2 on the smoothed error (0: see "
                                                  "docs/physical_control.md)", dynamic=True, low=0.0))
    segments: int = field(default=8, metadata=spec("-", "segments the feedback acts on (the chambers' when "
                                                   "allocation is on)", integer=True, low=1))
    ramp: float = field(default=2.0, metadata=spec("s", "theta* moves from the arm's first measured shape to the "
                                                   "target along a minimum-jerk ramp of this length (0: a step)",
                                                   low=0.0))
    ramp_rates: bool = field(default=True, metadata=spec("-", "theta*_t and theta*_tt carry the ramp's own rates "
                                                          "(the derivatives of theta*); false: the ramp is quasi-"
                                                          "static, the rates are the target's own, blended, so that "
                                                          "a dynamic feedforward does not drive the ramp's inertia "
                                                          "(which a pressure-only pair cannot make)"))
    modes: int = field(default=3, metadata=spec("-", "polynomial degree + 1 of the smoothed curvature error "
                                                "(a spatial low-pass: the feedback sees the slow bending modes)",
                                                integer=True, low=1))
    axial: bool = field(default=False, metadata=spec("-", "design the axial force n_c* too (the target's stretch), "
                                                     "with an integral of the stretch error: needs allocation."
                                                     "n_c_mode design, or ideal actuation"))
    k_i_axial: float = field(default=0.5, metadata=spec("1/s", "axial: rate of the stretch integral, the segment "
                                                        "stretch error it removes per second, as a fraction",
                                                        dynamic=True, low=0.0))
    feedforward: str = field(default="static", metadata=spec("-", "static: the moment that holds theta* at rest "
                                                             "(its weight); dynamic: the moment that moves the rod "
                                                             "along theta*(t), its inertia and damping with the "
                                                             "weight (inverse dynamics, PhysicalInnerLoop.moment)",
                                                             choices=("static", "dynamic")))
    valve_tau: float = field(default=0.0, metadata=spec("s", "the valves' first-order time constant as the "
                                                        "controller models it (sim.actuator_tau on a simulated "
                                                        "arm): the feedforward is led to make up for it (0: not)",
                                                        low=0.0, high=1.0))
    valve_dead_time: float = field(default=0.0, metadata=spec("s", "the valves' dead time as the controller models "
                                                              "it (sim.actuator_dead_time): the feedforward is that "
                                                              "of theta* this far ahead (0: not)", low=0.0, high=1.0))
    shear_hold: bool = field(default=False, metadata=spec("-", "the hold carries the model's shear and stretch: "
                                                          "m_c and n_c that hold the centreline with theta*'s "
                                                          "tangents and the target's stretch at rest, exactly "
                                                          "(soft_arm_model.statics.hold_inputs); false: the "
                                                          "unsheared, unstretched hold K_2 u(theta*) - M_g (Step "
                                                          "10's, and Step 17's as it first shipped)"))
    rest_offset: bool = field(default=False, metadata=spec("-", "the arm starts at rest with its chambers vented: "
                                                           "the model's hold of that first shape (m_c and n_c, "
                                                           "which the arm itself needs none of) is the model's "
                                                           "error there, and is taken off every command, so that "
                                                           "the feedforward's error grows with the motion from "
                                                           "rest, not with the weight (a sideways arm's moment is "
                                                           "mostly its weight's)"))
    design: str = field(default=DEFAULT_DESIGN, metadata=spec("-", "the law's settings where the scenario gives "
                                                        "none (DESIGNS, applied once when the scenario loads): "
                                                        "adaptive_at_p_min, adaptive with the allocation's "
                                                        "displacement weight blended in where a chamber is "
                                                        "vented and the moment unmet (allocation.design_weight "
                                                        "at_p_min); adaptive, step17 with the feedforward's scales (E, "
                                                        "rho) estimated online (adapt 2 s); "
                                                        "step17, the design first judged on the population (Step 17: "
                                                        "m_c and n_c*, the dynamic feedforward from rest led "
                                                        "to the valves, damping, the sheared hold, k_i from "
                                                        "the model with a filtered integral); step10, the law "
                                                        "as Step 10 shipped it (the fields' own defaults)",
                                                        choices=tuple(DESIGNS)))
    adapt: float = field(default=0.0, metadata=spec("s", "memory of an online least-squares estimate of the "
                                                    "model's two scales, (E_arm / E_model, rho_arm / rho_model), "
                                                    "from the moment the chambers realised (through the valves' "
                                                    "lag as modelled) and the measured shape's hold; the "
                                                    "feedforward's elastic and weight parts are scaled by it, and "
                                                    "what the integral held of the change moves into it (0: off)",
                                                    low=0.0))
    anti_windup: str = field(default="auto", metadata=spec("-", "with chambers: a segment's integral does not "
                                                           "grow a moment (or axial force) that its chambers "
                                                           "already fail to make (conditional integration). "
                                                           "auto: with the axial design (the Step 17 law), not "
                                                           "without it (Step 10's law as it shipped); always; never",
                                                           choices=("auto", "always", "never")))

    @property
    def holds_unmet(self) -> bool:
        """Whether the anti-windup acts: anti_windup always, or auto with the axial design."""
        return self.anti_windup == "always" or (self.anti_windup == "auto" and self.axial)

    def __post_init__(self):
        check_fields(self)


def design_settings(sections: dict, chambers: bool, at_rest: bool) -> dict:
    """The settings (dotted scenario field -> value) that controller.physical.design adds to a
    scenario of the physical law: its DESIGNS entry less what the scenario gives, rest_offset
    only where the arm starts at rest with no input (at_rest), the allocation's settings only with
    chambers.
    The design's n_c* (axial, where the scenario does not set it) on chambers whose n_c_mode the
    scenario sets to another mode is refused by name (an axial the scenario sets itself is the
    controller's to refuse, PHYSICAL_AXIAL_NEEDS_DESIGN)."""
    physical = (sections.get("controller") or {}).get("physical") or {}
    design = physical.get("design", DEFAULT_DESIGN)
    if design not in DESIGNS:
        raise ParameterError(f"controller.physical.design = {design!r}: must be one of {', '.join(DESIGNS)}")
    out = {}
    for key, value in DESIGNS[design].items():
        section, *path = key.split(".")
        given = sections.get(section) or {}
        for part in path[:-1]:
            given = given.get(part) or {}
        if path[-1] in given or (key.endswith(".rest_offset") and not at_rest) \
                or (section == "allocation" and not chambers):
            continue
        out[key] = value
    mode = (sections.get("allocation") or {}).get("n_c_mode")
    if chambers and mode not in (None, "design") and out.get("controller.physical.axial"):
        raise ParameterError(f"allocation.n_c_mode = {mode!r}: controller.physical.design {design!r} designs n_c* "
                             f"(controller.physical.axial), which the chambers realise in n_c_mode: design; set "
                             f"allocation.n_c_mode: design, controller.physical.axial: false, or "
                             f"controller.physical.design: step10")
    return out


DAMPING_PHASE = np.pi / 4   # [rad] the damping's filter keeps the modes the command lags by at most this
ADAPT_FILTER = 0.1   # [s] adapt: the estimate's equation (realised moment = the model's scaled hold) low-passed over
ADAPT_BOUNDS = (0.5, 2.0)   # adapt: each scale is kept within these
ADAPT_STATE = ("scale", "adapt_gram", "adapt_rhs", "adapt_y", "adapt_r", "applied", "applied_queue", "measured0",
               "applied0", "last_phi_t", "rest_parts")   # adapt's estimate and data (kept across a retune)
ADAPT_RIDGE = 1e-2   # adapt: the estimate's pull to (1, 1), as a fraction of each scale's weight in the data
ADAPT_PRIOR = 1e-2   # [rad] adapt: and as much as a motion of this bend's moment, K_2 / L x this, over the memory

PHYSICAL = from_dataclass(PhysicalGains, "controller.physical", doc="The physical law (physical.py)")


def tangent_rotation(p: np.ndarray, p_t: np.ndarray, p_tt: np.ndarray | None, ds: float):
    """The rotation phi (N-1,) [rad] of the centreline's tangent on each element, b_3 = (-sin phi,
    cos phi) along p_s, with phi_t [rad/s] and (if p_tt is given) phi_tt [rad/s^2]. On a rod phi
    differs from theta by the shear angle, which carries the fast shear-rotation mode; phi follows
    the slow bending of the centreline."""
    d = (p[1:] - p[:-1]) / ds
    dt = (p_t[1:] - p_t[:-1]) / ds
    y, z, y_t, z_t = -d[:, 0], d[:, 1], -dt[:, 0], dt[:, 1]
    r2 = y * y + z * z
    num = z * y_t - y * z_t          # d/dt atan2(y, z) = (z y_t - y z_t) / r^2
    phi, phi_t = np.arctan2(y, z), num / r2
    if p_tt is None:
        return phi, phi_t, None
    dtt = (p_tt[1:] - p_tt[:-1]) / ds
    num_t = z * -dtt[:, 0] - y * dtt[:, 1]
    r2_t = 2.0 * (y * y_t + z * z_t)
    return phi, phi_t, (num_t * r2 - num * r2_t) / (r2 * r2)


def element_stretch(p: np.ndarray, ds: float) -> np.ndarray:
    """lambda (N-1,) [-]: |p_s| on each element, the stretch of the centreline (shear-free)."""
    d = (p[1:] - p[:-1]) / ds
    return np.hypot(d[:, 0], d[:, 1])


def _along_b3(theta: np.ndarray, force: np.ndarray) -> np.ndarray:
    """b_3(theta) . F (N-1,) for global forces F (N-1, 2): its local axial part (rod.local_strain)."""
    return local_strain(force, np.cos(theta), np.sin(theta))[:, 1]


def axial_force(stretch: np.ndarray, theta: np.ndarray, n_gravity: np.ndarray, k_a: float) -> np.ndarray:
    """n_c (N-1,) [N] along b_3 that holds the element stretches lambda (N-1,) at rest with the
    rotations theta (N-1,) [rad]: K_a (lambda - 1) - b_3(theta) . N_g (eq. (total internal force))."""
    return k_a * (stretch - 1.0) - _along_b3(theta, n_gravity)


def stretch_of(n_c: np.ndarray, theta: np.ndarray, n_gravity: np.ndarray, k_a: float) -> np.ndarray:
    """lambda (N-1,): the stretch that n_c (N-1,) [N] holds at rest, the inverse of axial_force."""
    return 1.0 + (n_c + _along_b3(theta, n_gravity)) / k_a


def target_rotation(target: TargetSample, ds: float):
    """theta* (N-1,) [rad], theta*_t, theta*_tt: the rotation of the target's tangent."""
    return tangent_rotation(target.p, target.p_t, target.p_tt, ds)


class PhysicalOuterLoop:
    """theta* (N-1,) [rad] with its first two time derivatives: the target's rotation, reached from
    the arm's first measured shape along a minimum-jerk ramp of `ramp` [s], so that the start does
    not ring the lightly damped slow modes. Continuous in the state and in time."""

    def __init__(self, params: RodParams, ramp: float = 2.0, axial: bool = False, ramp_rates: bool = True):
        self.params, self.ramp, self.axial, self.ramp_rates = params, ramp, axial, ramp_rates
        self.grid = Grid(params.length, params.n_nodes)
        self.n_gravity = distal_weight(params, self.grid) if axial else None
        self.start = None   # (t0 [s], theta (N-1,), stretch (N-1,)) of the first state

    def _ramp(self, t: float):
        """(s, s_t, s_tt) of the minimum-jerk ramp at t [s], or None once it is over."""
        t0 = self.start[0]
        if self.ramp <= 0 or t - t0 >= self.ramp:
            return None
        x = (t - t0) / self.ramp
        return (10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4) / self.ramp,
                (60 * x - 180 * x**2 + 120 * x**3) / self.ramp**2)

    def command(self, state, target: TargetSample):
        th, th_t, th_tt = target_rotation(target, self.grid.ds)
        if self.start is None:
            self.start = (state.t, tangent_rotation(state.p, state.v, None, self.grid.ds)[0],
                          element_stretch(state.p, self.grid.ds))
        ramp = self._ramp(state.t)
        if ramp is None:
            return th, th_t, th_tt
        s, s_t, s_tt = ramp
        th0 = self.start[1]
        d = th - th0
        if not self.ramp_rates:
            return th0 + s * d, s * th_t, s * th_tt
        return th0 + s * d, s_t * d + s * th_t, s_tt * d + 2 * s_t * th_t + s * th_tt

    def n_c_star(self, state, target: TargetSample, theta_star: np.ndarray) -> np.ndarray:
        """n_c* (N-1,) [N] along b_3 (axial: true): the force that holds the target's stretch at
        rest under theta* (axial_force), the stretch moved from the first state's along the ramp."""
        stretch = element_stretch(target.p, self.grid.ds)
        ramp = self._ramp(state.t)
        if ramp is not None:
            stretch = self.start[2] + ramp[0] * (stretch - self.start[2])
        return axial_force(stretch, theta_star, self.n_gravity, float(self.params.k1[1]))


class PhysicalInnerLoop:
    """m_c [N m] on the hinges (N-1,) from the state and theta*; keeps the integral of the error.

    pcc=True is the baseline a user would try first (piecewise constant curvature): feedforward of
    the target's curvature K_2 u* and a PD (k_p, k_d) on the raw segment curvatures, no gravity
    compensation, no integral."""

    def __init__(self, params: RodParams, gains: PhysicalGains = PhysicalGains(), dt: float = 0.005,
                 pcc: bool = False):
        if pcc:
            gains = PhysicalGains(k_i=0.0, k_p=gains.k_p, k_d=gains.k_d, segments=gains.segments,
                                  modes=gains.segments, axial=gains.axial, k_i_axial=0.0)
        self.params, self.gains, self.dt, self.pcc = params, gains, dt, pcc
        self.grid = Grid(params.length, params.n_nodes)
        self.ds = self.grid.ds
        self.n_gravity = distal_weight(params, self.grid)   # N_g (N-1, 2) [N]
        self.proj = SegmentProjection(self.grid, equal_segments(params.length, gains.segments), gains.modes)
        self.integral = np.zeros(gains.segments)   # [N m s] int G e dt on the segments
        self.integral_axial = np.zeros(gains.segments)   # [s] int mean_seg(|p_s| - lambda*) dt
        self.integral_input = np.zeros(gains.segments)   # [N m] G e low-passed over integral_filter
        self.steps = (np.zeros(gains.segments), np.zeros(gains.segments))   # this step's increments of both
        self.gain = None if pcc else task_gain(params, gains.segments)   # G (n_seg, 2N) [N m / m]
        rod = Rod(params)
        self.node_mass, self.element_inertia = rod.node_mass, rod.element_inertia   # (N,) [kg], (N-1,) [kg m^2]
        self.last_theta_tt = self.last_n_c = None   # lead: the last step's theta*_tt, n_c* (N-1,)
        self.stretch_star = None   # lambda* (N-1,) of this step's n_c* (shear_hold; None: unstretched)
        self.rest_m = self.rest_n = None   # rest_offset: the first command's m_c, n_c (N-1,) [N m], [N]
        if gains.adapt:   # the scales' estimate (adapt), its data and the realised moment as the valves pass it
            self.scale = np.ones(2)   # (E_arm / E_model, rho_arm / rho_model)
            self.seg_mean = SegmentProjection(self.grid, equal_segments(params.length, gains.segments)).mean
            self.adapt_gram, self.adapt_rhs = np.zeros((2, 2)), np.zeros(2)
            self.adapt_y = self.adapt_r = None   # low-passed segment values (n_seg,), (n_seg, 2)
            self.applied = np.zeros(params.n_nodes - 1)   # [N m] the realised m_c past the valves' lag
            self.applied_queue = [np.zeros(params.n_nodes - 1)] * int(round(gains.valve_dead_time / dt))
            self.measured0 = self.applied0 = self.last_phi_t = self.rest_parts = None

    def shape_of(self, theta_star: np.ndarray) -> np.ndarray:
        """Node positions (N, 2) [m] of an unstretched, unsheared rod with rotations theta*."""
        a = np.stack([-np.sin(theta_star), np.cos(theta_star)], axis=1)
        return np.concatenate([np.zeros((1, 2)), np.cumsum(self.ds * a, axis=0)])

    def shape_rate(self, theta: np.ndarray, theta_t: np.ndarray) -> np.ndarray:
        """d/dt shape_of(theta) (N, 2) [m/s] for rotations theta (N-1,) [rad] moving at theta_t
        [rad/s]: cumsum ds (-cos theta, -sin theta) theta_t, node 0 fixed."""
        return np.concatenate([np.zeros((1, 2)), np.cumsum(
            self.ds * np.stack([-np.cos(theta) * theta_t, -np.sin(theta) * theta_t], axis=1), axis=0)])

    def gravity_moment(self, p: np.ndarray) -> np.ndarray:
        """M_g (N-1,) [N m]: the internal moment at each hinge that holds the distal weight."""
        a = (p[1:] - p[:-1]) / self.ds
        tau = self.ds * (a[:, 0] * self.n_gravity[:, 1] - a[:, 1] * self.n_gravity[:, 0])
        return np.cumsum(tau[::-1])[::-1]

    def sheared_hold(self, theta: np.ndarray):
        """(dm (N-1,) [N m], n_c (N-1,) [N]) of shear_hold: the exact hold (hold_inputs) of the
        centreline with tangent rotations theta (N-1,) [rad] and this step's target stretch
        lambda* (stretch_star), dm less the unsheared, unstretched K_2 u(theta) - M_g. On a
        sideways arm most of dm is at the base hinge, whose section turns from the tangent by the
        shear angle of the whole weight."""
        lam = np.ones_like(theta) if self.stretch_star is None else self.stretch_star
        a = lam[:, None] * np.stack([-np.sin(theta), np.cos(theta)], axis=1)
        held = hold_inputs(self.params, np.concatenate([np.zeros((1, 2)), np.cumsum(self.ds * a, axis=0)]))
        unsheared = self.params.k2 * curvature(theta, self.grid.hinge_lengths) - self.gravity_moment(
            self.shape_of(theta))
        return held.m_c - unsheared, held.n_c

    def distal_load(self, theta, theta_t, theta_tt) -> np.ndarray:
        """N (N-1, 2) [N], global: the force the nodes beyond each element put on it while the
        unstretched rod (shape_of) moves along theta (N-1,) [rad], theta_t [rad/s], theta_tt
        [rad/s^2]: sum_{j > e} m_j (g - p_tt_j - c_lin p_t_j), the momentum balance (eq. (linear
        momentum)) integrated from the free tip. At rest it is distal_weight's N_g."""
        c, s, ds = np.cos(theta), np.sin(theta), self.ds
        v = np.cumsum(ds * np.stack([-c * theta_t, -s * theta_t], axis=1), axis=0)   # nodes 1..N-1
        acc = np.cumsum(ds * np.stack([-c * theta_tt + s * theta_t**2, -s * theta_tt - c * theta_t**2], axis=1),
                        axis=0)
        c_lin = self.params.damping.viscous_linear
        f = self.node_mass[1:, None] * (np.asarray(self.params.gravity)[None, :] - acc - c_lin * v)
        return np.cumsum(f[::-1], axis=0)[::-1]

    def moment(self, theta, theta_t, theta_tt) -> np.ndarray:
        """M (N-1,) [N m]: the internal moment at each hinge that moves the unstretched rod along
        theta*(t) (N-1,) [rad] with theta*_t, theta*_tt: the moment of the distal load
        (distal_load) less the distal elements' rate of angular momentum and angular damping,
        rho J ds (theta_tt + c_ang theta_t) (eq. (angular momentum)), summed from the free tip.
        At rest it is gravity_moment(shape_of(theta))."""
        a = np.stack([-np.sin(theta), np.cos(theta)], axis=1)
        load = self.distal_load(theta, theta_t, theta_tt)
        c_ang = self.params.damping.viscous_angular
        tau = self.ds * (a[:, 0] * load[:, 1] - a[:, 1] * load[:, 0]) - self.element_inertia * (
            theta_tt + c_ang * theta_t)
        return np.cumsum(tau[::-1])[::-1]

    def _ahead(self, x: float, theta, theta_t, theta_tt, jerk):
        """The theta* triple x [s] ahead, by Taylor to the jerk."""
        return (theta + x * theta_t + x**2 / 2 * theta_tt + x**3 / 6 * jerk,
                theta_t + x * theta_tt + x**2 / 2 * jerk, theta_tt + x * jerk)

    def _hold(self, theta, theta_t, theta_tt) -> np.ndarray:
        """m_c (N-1,) [N m] that makes the rod follow theta*(t) alone: K_2 u* + eta K_2 u*_t - M
        (feedforward dynamic) or K_2 u* - M_g (static)."""
        hl, k2 = self.grid.hinge_lengths, self.params.k2
        if self.gains.feedforward == "static":
            m_c = k2 * curvature(theta, hl) - self.gravity_moment(self.shape_of(theta))
        else:
            eta = self.params.damping.kelvin_voigt
            m_c = k2 * (curvature(theta, hl) + eta * curvature(theta_t, hl)) - self.moment(theta, theta_t, theta_tt)
        return m_c + self.sheared_hold(theta)[0] if self.gains.shear_hold else m_c

    def hold_parts(self, theta, theta_t, theta_tt) -> np.ndarray:
        """(2, N-1) [N m]: _hold's two parts, the elastic one (K_2 u*, with eta K_2 u*_t in the
        dynamic feedforward), which scales with E, and the rest (-M or -M_g, and the sheared hold's
        moment), which scales with rho: the regressors of adapt."""
        hl, k2 = self.grid.hinge_lengths, self.params.k2
        if self.gains.feedforward == "static":
            parts = np.stack([k2 * curvature(theta, hl), -self.gravity_moment(self.shape_of(theta))])
        else:
            eta = self.params.damping.kelvin_voigt
            parts = np.stack([k2 * (curvature(theta, hl) + eta * curvature(theta_t, hl)),
                              -self.moment(theta, theta_t, theta_tt)])
        if self.gains.shear_hold:
            parts[1] += self.sheared_hold(theta)[0]
        return parts

    def realised(self, m_c: np.ndarray) -> None:
        """adapt: this step's realised m_c (N-1,) [N m] (the chambers', or the ideal command), passed
        through the valves as the controller models them (dead time, first-order lag) to the moment
        the arm feels at the next step's measurement."""
        if not self.gains.adapt:
            return
        g = self.gains
        if self.applied_queue:
            self.applied_queue.append(np.asarray(m_c, dtype=float).copy())
            m_c = self.applied_queue.pop(0)
        a = 1.0 - np.exp(-self.dt / g.valve_tau) if g.valve_tau else 1.0
        self.applied = self.applied + a * (m_c - self.applied)

    def _adapt(self, phi: np.ndarray, phi_t: np.ndarray, parts: np.ndarray) -> None:
        """adapt: one step of the scales' estimate. The arm at the measured (phi, phi_t, phi_tt)
        under the realised moment m satisfies m - m_0 = s_E (E(phi) - E_0) + s_rho (R(phi) - R_0)
        (hold_parts, less their values at the first measured shape, at rest), per segment,
        low-passed over ADAPT_FILTER; least squares with the memory adapt [s], pulled to (1, 1) by
        ADAPT_RIDGE of each scale's own weight and by a prior as heavy as ADAPT_PRIOR's moment over
        the memory (so that the first steps, before the arm moves, leave the model as it is). Of
        the feedforward's change c with the scales (parts, from rest; segment values), what the
        integral's moment already holds moves out of the integral (move_held)."""
        g, dt = self.gains, self.dt
        phi_tt = np.zeros_like(phi) if self.last_phi_t is None else (phi_t - self.last_phi_t) / dt
        self.last_phi_t = phi_t
        measured = self.hold_parts(phi, phi_t, phi_tt)
        if self.measured0 is None:
            self.measured0, self.applied0 = self.hold_parts(phi, np.zeros_like(phi), np.zeros_like(phi)), \
                self.applied.copy()
        y = self.seg_mean @ (self.applied - self.applied0)
        r = (self.seg_mean @ (measured - self.measured0).T)
        a = 1.0 - np.exp(-dt / ADAPT_FILTER)
        self.adapt_y = y * a if self.adapt_y is None else self.adapt_y + a * (y - self.adapt_y)
        self.adapt_r = r * a if self.adapt_r is None else self.adapt_r + a * (r - self.adapt_r)
        forget = np.exp(-dt / g.adapt)
        self.adapt_gram = forget * self.adapt_gram + dt * self.adapt_r.T @ self.adapt_r
        self.adapt_rhs = forget * self.adapt_rhs + dt * self.adapt_r.T @ self.adapt_y
        weight = np.diag(self.adapt_gram)
        ridge = np.diag(ADAPT_RIDGE * weight + g.adapt * (ADAPT_PRIOR * self.params.k2 / self.params.length) ** 2)
        if not np.all(weight + np.diag(ridge) > 0.0):   # no data and no prior (ADAPT_PRIOR 0): nothing to solve
            return
        scale = np.clip(np.linalg.solve(self.adapt_gram + ridge, self.adapt_rhs + ridge @ np.ones(2)), *ADAPT_BOUNDS)
        if g.k_i:
            self.move_held(self.seg_mean @ ((scale - self.scale) @ parts))
        self.scale = scale

    def move_held(self, c: np.ndarray) -> None:
        """adapt: the feedforward grows by c (n_seg,) [N m] on the segments; what the integral's
        moment (-k_i I, as m_c adds it) holds of c, its projection on c within [0, 1] of c, leaves
        the integral, so that the command counts it once; the rest of c is new to the command."""
        cc = float(c @ c)
        if cc > 0.0:
            held = float(np.clip(-(self.gains.k_i * self.integral) @ c / cc, 0.0, 1.0))
            self.integral = self.integral + held * c / self.gains.k_i

    def feedforward_moment(self, theta, theta_t, theta_tt, hold=None) -> np.ndarray:
        """m_c (N-1,) [N m], the command whose realisation through the valves (dead time d =
        valve_dead_time, first-order lag tau = valve_tau) makes the rod follow theta* alone: the
        inverse of the lag at theta* d ahead, F(t + d) + tau F'(t + d), F = _hold (theta* ahead by
        Taylor, the jerk from the last step's theta*_tt; F' by a central difference over one
        control period)."""
        d, tau = self.gains.valve_dead_time, self.gains.valve_tau
        hold = self._hold if hold is None else hold
        if not d and not tau:
            return hold(theta, theta_t, theta_tt)
        jerk = np.zeros_like(theta) if self.last_theta_tt is None else (theta_tt - self.last_theta_tt) / self.dt
        here = hold(*self._ahead(d, theta, theta_t, theta_tt, jerk))
        if not tau:
            return here
        h = self.dt
        rate = (hold(*self._ahead(d + h, theta, theta_t, theta_tt, jerk))
                - hold(*self._ahead(d - h, theta, theta_t, theta_tt, jerk))) / (2 * h)
        return here + tau * rate

    def phase_lag(self, omega: np.ndarray) -> np.ndarray:
        """[rad] at omega [rad/s]: the command's lag through the hold (half a control period), the
        valves' dead time and their first-order lag, as the controller models them (valve_tau,
        valve_dead_time): omega (dt / 2 + d) + atan(omega tau)."""
        g = self.gains
        return omega * (0.5 * self.dt + g.valve_dead_time) + np.arctan(omega * g.valve_tau)

    def rate_gain(self) -> tuple[float, np.ndarray | None]:
        """(2 zeta / omega_1 [s], P_slow (2N, 2N) or None: unfiltered) of the damping: the filter
        keeps the slowest damping_modes modes whose phase_lag is at most DAMPING_PHASE (a rate
        feedback lagged by phi damps by cos phi, and turns against a mode past pi / 2); no damping
        (0) when even the slowest lags more."""
        g = self.gains
        omega, _ = slow_modes(self.params, g.segments, max(g.damping_modes, 1))
        if self.phase_lag(omega[0]) > DAMPING_PHASE:
            return 0.0, None
        gain = 2.0 * g.damping_ratio / float(omega[0])
        if not g.damping_modes:
            return gain, None
        kept = int(np.count_nonzero(self.phase_lag(omega) <= DAMPING_PHASE))
        return gain, slow_modes(self.params, g.segments, kept)[1]

    def forget_rates(self) -> None:
        """Drop the last step's theta*_tt and n_c* (the valves' lead differentiates them): the next
        step is not the one after it (a jump in time, as the pre-flight's from the ramp's start to
        the held target)."""
        self.last_theta_tt = self.last_n_c = None

    def m_c(self, p, theta, omega, theta_star, theta_star_t, theta_star_tt=None, v=None) -> np.ndarray:
        """m_c (N-1,) [N m] for the measured p, v (N, 2) and the theta* triple (N-1,). The rotations
        theta, omega are not used: the feedback measures the bending of the centreline (the tangent
        rotation of p and v), which the fast shear-rotation mode hardly moves."""
        g, k2, hl = self.gains, self.params.k2, self.grid.hinge_lengths
        phi, phi_t, _ = tangent_rotation(p, np.zeros_like(p) if v is None else v, None, self.ds)
        u_star = curvature(theta_star, hl)
        error = curvature(phi, hl) - u_star
        shape_star = None if self.pcc else self.shape_of(theta_star)
        feedback = np.zeros(g.segments)
        if g.k_i:
            # Quasi-static integral: the segment moments that would remove the shape error at rest
            # (G e, least squares), accumulated at the rate k_i.
            shape_error = self.shape_of(phi) - shape_star
            if g.integral_filter:   # exact for an input held over the step
                a = np.exp(-self.dt / g.integral_filter)
                self.integral_input = a * self.integral_input + (1.0 - a) * (self.gain @ shape_error.ravel())
                step = self.dt * self.integral_input
            else:
                step = self.dt * (self.gain @ shape_error.ravel())
            self.integral = self.integral + step
            self.steps = (step, self.steps[1])
            feedback = g.k_i * self.integral
        if g.damping_ratio:
            # Damping through the same quasi-static inverse: G maps the error in the rate of the
            # unstretched shape, d/dt shape_of(phi) - d/dt shape_of(theta*), filtered to the slow modes
            gain, modal = self.rate_gain()
            if gain:
                rate = (self.shape_rate(phi, phi_t) - self.shape_rate(theta_star, theta_star_t)).ravel()
                feedback = feedback + gain * (self.gain @ (rate if modal is None else modal @ rate))
        if g.k_p or g.k_d:
            e_t = curvature(phi_t, hl) - curvature(theta_star_t, hl)
            feedback = feedback + k2 * (self.proj.mean @ (g.k_p * error + g.k_d * e_t))
        if self.pcc:
            return k2 * u_star - self.proj.spread @ feedback
        if self.gains.feedforward == "static" and not (self.gains.valve_tau or self.gains.valve_dead_time
                                                       or g.adapt):
            if self.gains.rest_offset:
                return self._from_rest(self._hold(theta_star, None, None), "rest_m") - self.proj.spread @ feedback
            m_c = k2 * u_star - self.proj.spread @ feedback - self.gravity_moment(shape_star)
            return m_c + self.sheared_hold(theta_star)[0] if self.gains.shear_hold else m_c
        tt = np.zeros_like(theta_star) if theta_star_tt is None else theta_star_tt
        if g.adapt:   # the scaled feedforward (its parts from rest); the integral's share moved before it acts
            parts = self._from_rest(self.feedforward_moment(theta_star, theta_star_t, tt, self.hold_parts),
                                    "rest_parts")
            before = self.integral
            self._adapt(phi, phi_t, parts)
            if g.k_i:
                feedback = feedback + g.k_i * (self.integral - before)
            ff = self.scale @ parts
        else:
            ff = self._from_rest(self.feedforward_moment(theta_star, theta_star_t, tt), "rest_m")
        m_c = ff - self.proj.spread @ feedback
        self.last_theta_tt = tt
        return m_c

    def _from_rest(self, ff: np.ndarray, slot: str) -> np.ndarray:
        """A feedforward (m_c: slot "rest_m", or n_c: "rest_n"; (N-1,)) less its first value
        (rest_offset; else as it is): theta* and the stretch start at the first measured shape,
        at rest, so that value is the model's hold of a shape the arm holds with no input."""
        if not self.gains.rest_offset:
            return ff
        if getattr(self, slot) is None:
            setattr(self, slot, ff.copy())
        return ff - getattr(self, slot)

    def n_c(self, p: np.ndarray, theta_star: np.ndarray, n_c_star: np.ndarray) -> np.ndarray:
        """n_c (N-1,) [N] along b_3 for the measured p (N, 2) and the outer loop's n_c* (N-1,): n_c*
        (with shear_hold, the sheared hold's n_c of the same stretch) less the integral of the
        segments' stretch error (axial: true). The target stretch lambda* is n_c*'s own
        (stretch_of, on this model), so the command carries it whole."""
        k_a = float(self.params.k1[1])
        lead, ahead = n_c_star, self.gains.valve_dead_time + self.gains.valve_tau
        if self.gains.shear_hold:   # the exact hold of theta* with the stretch n_c* holds unsheared
            self.stretch_star = stretch_of(n_c_star, theta_star, self.n_gravity, k_a)
            lead = self.sheared_hold(theta_star)[1]
        if ahead > 0.0:   # the valves' inverse to first order: n_c* + (d + tau) n_c*_t, the rate over a step
            last, now = self.last_n_c, lead
            lead = now if last is None else now + ahead * (now - last) / self.dt
            self.last_n_c = now
        lead = self._from_rest(lead, "rest_n")
        if not self.gains.k_i_axial:
            return lead
        error = element_stretch(p, self.ds) - stretch_of(n_c_star, theta_star, self.n_gravity, k_a)
        step = self.dt * (self.proj.elem_mean @ error)
        self.integral_axial = self.integral_axial + step
        self.steps = (self.steps[0], step)
        return lead - self.gains.k_i_axial * k_a * (self.proj.elem_spread @ self.integral_axial)

    def hold_unmet(self, unmet_m: np.ndarray, unmet_n: np.ndarray, tol_m: float, tol_n: float) -> None:
        """Anti-windup (conditional integration): undo this step's increment of a segment's
        integral where the chambers did not make the segment's designed moment (unmet_m (n_seg,)
        [N m], designed less realised, beyond tol_m) and the increment asks for more of it; the
        same for the stretch integral and the axial force (unmet_n [N], tol_n). The moment command
        moves by -k_i x step, the axial one by -k_i_axial K_a x step."""
        step_m, step_a = self.steps
        if self.gains.k_i:
            wind = (np.abs(unmet_m) > tol_m) & (-step_m * unmet_m > 0)
            self.integral = self.integral - np.where(wind, step_m, 0.0)
        if self.gains.k_i_axial:
            wind = (np.abs(unmet_n) > tol_n) & (-step_a * unmet_n > 0)
            self.integral_axial = self.integral_axial - np.where(wind, step_a, 0.0)
        zero = np.zeros_like(step_m)
        self.steps = (zero, zero)


def _shape_map(grid: Grid, eq, dx: np.ndarray) -> np.ndarray:
    """d shape_of(phi) (N, 2, k) [m] of state changes dx (3(N-1), k) about the equilibrium eq:
    the tangent rotation phi of the centreline, linearised, and the unstretched shape of it."""
    n = grid.n_nodes
    k = dx.shape[1]
    dp = np.concatenate([np.zeros((1, 2, k)), dx[:2 * (n - 1)].reshape(n - 1, 2, k)])
    a = (eq.p[1:] - eq.p[:-1]) / grid.ds               # phi = atan2(-a_y, a_z), linearised
    da = (dp[1:] - dp[:-1]) / grid.ds
    dphi = (-da[:, 0] * a[:, 1, None] + da[:, 1] * a[:, 0, None]) / (a[:, 0, None] ** 2 + a[:, 1, None] ** 2)
    phi = np.arctan2(-a[:, 0], a[:, 1])
    # d shape_of(phi) = cumsum ds (-cos phi, -sin phi) dphi, node 0 fixed.
    return np.concatenate([np.zeros((1, 2, k)), np.cumsum(
        grid.ds * np.stack([-np.cos(phi)[:, None] * dphi, -np.sin(phi)[:, None] * dphi], axis=1), axis=0)])


@lru_cache(maxsize=16)
def _linearised(params: RodParams, n_segments: int):
    """(rod, its equilibrium under gravity, grid, J_x, J_m): the residual of the rod at rest
    (accelerations times masses, (3(N-1),)) linearised in the state (p, theta) and in the segment
    moments, by forward differences."""
    rod, n = Rod(params), params.n_nodes
    eq = solve_static(params)
    grid = Grid(params.length, n)
    spread = SegmentProjection(grid, equal_segments(params.length, n_segments)).spread

    def residual(x, m_seg):
        st = eq.copy()
        st.p[1:] += x[:2 * (n - 1)].reshape(n - 1, 2)
        st.theta = st.theta + x[2 * (n - 1):]
        ap, at = rod.accelerations(st, spread @ m_seg)
        return np.concatenate([ap[1:].ravel() * rod.node_mass[1:].repeat(2), at * rod.element_inertia])

    nx, nseg = 3 * (n - 1), spread.shape[1]
    x0, m0 = np.zeros(nx), np.zeros(nseg)
    r0 = residual(x0, m0)
    h = 1e-7 * params.length
    jx = np.stack([(residual(x0 + h * e, m0) - r0) / h for e in np.eye(nx)], axis=1)
    hm = 1e-3 * params.k2
    jm = np.stack([(residual(x0, m0 + hm * e) - r0) / hm for e in np.eye(nseg)], axis=1)
    return rod, eq, grid, jx, jm


@lru_cache(maxsize=16)
def task_gain(params: RodParams, n_segments: int) -> np.ndarray:
    """G (n_seg, 2N): the segment moments [N m] that best remove (least squares in L2 over s) a
    small task-space error of the centreline's shape at rest, linearised about the model rod's
    equilibrium under gravity (a quasi-static inverse: tension stiffens a hanging arm far beyond
    K_2, and only n_seg moments are actuated). The error is that of the unstretched shapes of
    the tangent rotations (shape_of), so that stretch and shear do not enter it."""
    _, eq, grid, jx, jm = _linearised(params, n_segments)
    n, nseg = params.n_nodes, jm.shape[1]
    dx = -np.linalg.solve(jx, jm)                      # d(state) / d(m_seg)
    dshape = _shape_map(grid, eq, dx)
    w = np.sqrt(np.repeat(grid.node_weights, 2))[:, None]
    return np.linalg.pinv(w * dshape.reshape(2 * n, nseg)) * w.T


@lru_cache(maxsize=16)
def slow_modes(params: RodParams, n_segments: int, n_modes: int) -> tuple[np.ndarray, np.ndarray]:
    """(omega (n_modes,) [rad/s], P (2N, 2N)): the model rod's slowest modes of free
    vibration about its equilibrium under gravity (J_x phi = -omega^2 M phi, undamped), and the
    least-squares projection (L2 over s) of a centreline shape (rate) onto the unstretched shapes
    of n_modes >= 1 of them: the damping's modal filter, so that it sees the slow
    bending and not the fast modes that the hold and the valves' lag turn against it. Modes with
    omega^2 <= 0 (a rest that is a saddle: the static solve of a very soft model, sideways, can
    find one) are left out; a ParameterError when no mode is left."""
    rod, eq, grid, jx, _ = _linearised(params, n_segments)
    n = params.n_nodes
    mass = np.concatenate([rod.node_mass[1:].repeat(2), rod.element_inertia])
    # -M^-1 J_x: not symmetric (the discrete internal forces of a bent rod are not a potential's
    # exact gradient), its eigenvalues omega^2 real to rounding for a stable rest
    lam, vec = np.linalg.eig(-jx / mass[:, None])
    order = np.argsort(lam.real)
    lam, vec = lam.real[order], vec[:, order].real
    stable = lam > 0.0   # a very soft model's static solve may find a saddle: its divergent modes are skipped
    if not stable.any():
        raise ParameterError("controller.physical.damping_ratio: the model rod at rest has no stable mode to damp "
                             f"(omega^2 from {lam[0]:.3g} to {lam[-1]:.3g} 1/s^2)")
    lam, vec = lam[stable], vec[:, stable]
    k = n_modes
    shapes = _shape_map(grid, eq, vec[:, :k]).reshape(2 * n, k)
    w = np.sqrt(np.repeat(grid.node_weights, 2))[:, None]
    return np.sqrt(lam[:k]), shapes @ np.linalg.pinv(w * shapes) * w.T
