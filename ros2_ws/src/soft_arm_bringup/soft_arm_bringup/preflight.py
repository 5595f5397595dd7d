"""The pre-flight stability margin of the physical law (Step 17 item 2): the spectral radius of the
discrete-time closed loop on the controller's own model, before any node starts.

    python -m soft_arm_bringup.preflight SCENARIO.yaml [--set section.key=value] [--design]

One control period of the loop is a map x_{k+1} = F(x_k) on everything that carries memory:
  - the rod, p[1:], v[1:] (N-1, 2) and theta, omega (N-1,): the controller's model rod
    (controller.model), stepped as the simulator steps it (its sub-steps, Verlet);
  - the actuator lag's applied m_c (N-1,) and axial n_c (N-1,) (sim.actuator_tau, integrated exactly
    over each sub-step), the commands in flight through the valve dead time
    (sim.actuator_dead_time) and the zero-order hold of the command over the period;
  - the law's integrals (segments,), with the anti-windup that holds them where the chambers
    fall short; the allocation's previous pressures (its regulariser) are held at the start's
    (LoopMap.unpack).
The target is held at its value at the end of the ramp. The fixed point x* = F(x*) is found by a
chord-Newton iteration on F from the model at rest under the law's first command (LoopMap.start);
J = dF/dx at x* comes from central differences, one column per state, each a whole control
period of the model loop.
Its spectral radius rho gives the slowest mode's rate sigma = ln(rho) / dt [1/s]: the margin is
the decay rate -sigma, thin below preflight.min_decay, unstable at rho >= 1 (states that keep
their value, an exact eigenvalue 1, are constants, not modes: inert). The fixed point's miss of the target,
||p(x*) - p*|| / ||p(0) - p*||, is the static floor the law leaves on its model (max_offset).
design_k_i gives the integral's rate from the open loop's margin, and with preflight.k_i_rule
disturbance from the closed loop's J the rate that best removes a constant segment moment
(disturbance_scan).

Left out, as they are inactive about a fixed point: the safety envelope's clip (its rate limit
compares with the previous command), the ramp of theta* (over by then) and the lag of the shear
force, which the chambers never command (it decays on its own, an eigenvalue exp(-dt / tau)).
"""
from __future__ import annotations

import argparse
import math
import sys
import time
from dataclasses import dataclass, replace

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_control.controller import Controller, controller_rod
from soft_arm_control.physical import PHYSICAL
from soft_arm_control.targets import Target, TargetSample
from soft_arm_model.rod_params import rod_from_dict
from soft_arm_model.statics import StaticSolveError, solve_static
from soft_arm_sim.stepper import BlowUpError, Simulator

PREFLIGHT = Section("preflight", (
    Param("margin", "warn", doc="the launcher's pre-flight on the physical law's closed-loop margin: warn when it "
          "is thin or unstable, refuse (exit 2), or off", choices=("warn", "refuse", "off")),
    Param("min_decay", 0.05, "1/s", "the slowest mode must decay at least this fast (a time constant of "
          "1 / min_decay); slower is a thin margin", low=0.0),
    Param("max_offset", 0.01, "-", "the loop's fixed point on the model may miss the target by at most this "
          "fraction of the initial error ||p~||_L2(0) (a static floor)", low=0.0),
    Param("design_k_i", False, doc="before the run, set controller.physical.k_i from the controller's model "
          "(design_k_i: 2/3 of the open loop's slowest decay, to 3 significant digits), in the launcher and in "
          "process alike; where the model gives no rate the scenario's k_i is kept, with a warning"),
    Param("k_i_rule", "decay", doc="design_k_i's rule. decay: 2/3 of the open loop's slowest decay (the rule for "
          "the slowest mode; the slowest decay may be a mode the integral hardly reaches). disturbance: from there, "
          "the rate that best removes a constant moment on any one segment (what a wrong model leaves) over "
          "[settle_time, 3 settle_time], on the closed loop's linearisation (disturbance_scan)",
          choices=("decay", "disturbance")),
    Param("settle_time", 10.0, "s", "the disturbance rule weighs a segment disturbance's error from this time "
          "after it to 3 times it", low=0.0, low_open=True),
    Param("design_damping", False, doc="with design_k_i: where the passive arm under the feedforward does not "
          "decay on the model with controller.physical.damping_ratio (its modal filter, taken about the rest under "
          "gravity, can let a fast mode of the bent arm through), halve the ratio, to a quarter, then to 0, and run "
          "the first that decays"),
    Param("design_lead", False, doc="before the run, set controller.physical.valve_tau and valve_dead_time to "
          "the valves the pre-flight models (sim.actuator_tau, sim.actuator_dead_time), so that the feedforward "
          "leads them; in the launcher and in process alike"),
), "The pre-flight stability margin of the physical law (preflight.py)")

LAWS = ("physical",)   # the laws whose whole state the map carries


@dataclass
class Margin:
    """The discrete closed loop's spectral radius on the model, and its slowest mode."""

    rho: float            # [-] max |lambda| of J
    dt: float             # [s] control period
    frequency: float      # [Hz] of the slowest mode, |arg lambda| / (2 pi dt)
    n_states: int         # the map's dimension
    residual: float       # [-] max |F(x*) - x*| / scale at the fixed point (LoopMap.scales)
    wall_time: float      # [s]
    eigenvalues: np.ndarray   # the largest few, by modulus
    offset: float = 0.0   # [-] ||p(x*) - p*||_L2 / ||p(0) - p*||_L2: the static floor the model predicts
    bounds: str = ""      # the chambers at a pressure bound at x* ("" none; vented chambers at p_min = 0 not)
    neutral: int = 0      # eigenvalues within NEUTRAL of 1, left out of rho (neutral)

    @property
    def growth_rate(self) -> float:
        """sigma = ln(rho) / dt [1/s]: > 0 grows, < 0 decays."""
        return math.log(self.rho) / self.dt

    @property
    def decay(self) -> float:
        """The margin, -sigma [1/s]."""
        return -self.growth_rate

    def text(self) -> str:
        verdict = "UNSTABLE" if self.rho >= 1 else f"time constant {1 / self.decay:.3g} s"
        return (f"spectral radius {self.rho:.6f} per {self.dt * 1e3:g} ms: the slowest mode "
                f"({self.frequency:.3g} Hz) {'grows' if self.rho >= 1 else 'decays'} at {abs(self.growth_rate):.4g} "
                f"1/s ({verdict}); the fixed point misses the target by {100 * self.offset:.3g} % of the initial "
                f"error{'; ' + self.bounds if self.bounds else ''}; {self.n_states} states"
                f"{f' ({self.neutral} neutral: integrals without authority)' if self.neutral else ''}, residual "
                f"{self.residual:.1e}, {self.wall_time:.1f} s")


class LoopMap:
    """F: one control period of the physical law's closed loop on the controller's model rod, on a
    flat state vector x (pack / unpack), the target held still at its value at the ramp's end."""

    def __init__(self, scenario):
        d = scenario.sections
        law = (d.get("controller") or {}).get("law", "paper")
        if law not in LAWS:
            raise ParameterError(f"preflight: controller.law = {law!r}: the margin is computed for {', '.join(LAWS)}")
        cfg = scenario.sim
        self.model = rod_from_dict(controller_rod(d.get("rod"), d.get("controller")))
        self.dt = cfg.control_period
        # the scenario's simulator (its stepping, lag, dead time and initial state) on the model rod
        self.sim = Simulator.from_config(replace(cfg, rod=self.model), scenario.initial)
        self.p0 = self.sim.state.p.copy()   # the initial shape: the offset's reference
        # the loop with the model's scales known (adapt off): on its own rod the estimate is (1, 1),
        # and its state would make F depend on more than x
        self.ctl = Controller.from_scenario(scenario if not physical_settings(scenario)["adapt"] else
                                            _with(scenario, {"controller.physical.adapt": 0.0}))
        target = Target.from_scenario(scenario)
        self.target_time = self.ctl.settings.physical.ramp
        held = target(self.target_time)   # the target held still: p* at the end of the ramp
        self.held = TargetSample(held.p, np.zeros_like(held.p), np.zeros_like(held.p))
        self.first = target(0.0)
        self.inner = self.ctl.inner.inner   # a PhysicalInnerLoop (law physical, checked above)
        lag = self.sim.actuator
        # (name, getter of the array to read and write in place, its step scale); the integrals
        # are replaced each step, so their getters read the attribute
        k2, length = float(self.model.k2), self.model.length
        m_scale = k2 / length    # [N m] a moment that bends the rod by about 1 rad
        st = self.sim.state   # stepped in place
        self.parts = [("p", lambda: st.p[1:], length), ("v", lambda: st.v[1:], length / self.dt),
                      ("theta", lambda: st.theta, 1.0), ("omega", lambda: st.omega, 1.0 / self.dt)]
        gains = self.inner.gains
        if gains.k_i:   # (an integral that does not run is a constant, an eigenvalue 1 of no consequence)
            self.parts.append(("integral", lambda: self.inner.integral, m_scale))   # [N m s]
            if gains.integral_filter:
                self.parts.append(("integral_input", lambda: self.inner.integral_input, m_scale))   # [N m]
        if self.ctl.outer.physical.axial and gains.k_i_axial:
            self.parts.append(("integral_axial", lambda: self.inner.integral_axial, 1.0))
        if lag is not None:
            self.parts += [("lag.m_c", lambda: lag.m_c, m_scale), ("lag.n_c", lambda: lag.n_c[:, 1], k2 / length**2)]
        delay = self.sim.dead_time
        if delay is not None:   # the commands in flight (the oldest slot is dropped by the next push)
            self.parts += [("dead_time.m_c", lambda: delay.m_c[:-1], m_scale),
                           ("dead_time.n_c", lambda: delay.n_c[:-1, :, 1], k2 / length**2)]
            if lag is None:
                self.parts += [("applied.m_c", lambda: self.sim.delayed_applied[0], m_scale),
                               ("applied.n_c", lambda: self.sim.delayed_applied[1][:, 1], k2 / length**2)]
        self.p_prev = None   # the allocation's regulariser, held (see unpack)

    def describe(self, x: np.ndarray) -> tuple[float, str]:
        """At x: ||p - p*||_L2 over the initial state's (the held target), and the chambers at a
        pressure bound under the command there ("" none; at p_min = 0, vented, is not a bound)."""
        from soft_arm_control.metrics import l2

        self.unpack(x)
        w = self.sim.rod.grid.node_weights
        offset = float(l2(w, (self.sim.state.p - self.held.p)[None])[0] / l2(w, (self.p0 - self.held.p)[None])[0])
        alloc = self.ctl.inner.allocator
        if alloc is None:
            return offset, ""
        self(x)
        sat = alloc.saturation(alloc.p_prev)
        at = [f"segment {i} chamber {j} at {'p_max' if sat[i, j] == 2 else 'p_min'}"
              for i, j in zip(*np.nonzero(at_bound(alloc)), strict=True)]
        return offset, (f"{len(at)} chamber(s) at a bound: " + ", ".join(at[:4]) + (", ..." if len(at) > 4 else "")
                        if at else "")

    def pack(self) -> np.ndarray:
        return np.concatenate([get().ravel() for _, get, _ in self.parts])

    def scales(self) -> np.ndarray:
        return np.concatenate([np.full(get().size, s) for _, get, s in self.parts])

    def unpack(self, x: np.ndarray) -> None:
        """x into the loop. The allocation's previous pressures (its regulariser, 1e-10 of its
        cost) are held at the start's, so that F is a function of x alone: carried as a state,
        their near-null co-contraction direction (|lambda| within 1e-9 of 1) would pose as the
        slowest mode."""
        if self.p_prev is not None:
            self.ctl.inner.allocator.p_prev = self.p_prev.copy()
        i = 0
        for _, get, _ in self.parts:
            a = get()
            a[...] = x[i:i + a.size].reshape(a.shape)
            i += a.size
        self.sim.state_modified()

    def advance(self, t: float, target: TargetSample) -> None:
        """One control period of the loop from the current state at time t [s]."""
        st = self.sim.state
        st.t = t
        _, act = self.ctl.step(st, target)
        self.sim.step(act.m_c, act.n_c)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        self.unpack(x)
        self.advance(self.target_time + 10.0, self.held)   # (after the ramp)
        return self.pack()

    def start(self) -> np.ndarray:
        """x_0 near the fixed point: the model rod at rest under the law's first command at the
        target (its feedforward, the integrals at zero), the lag and allocation at that command."""
        self.advance(0.0, self.first)   # the outer loop's first state (its ramp's start)
        self.inner.forget_rates()       # then a jump in time: no rate of n_c* across it
        self.sim.state.t = self.target_time + 10.0
        _, act = self.ctl.step(self.sim.state, self.held)
        n_c = act.n_c
        rest = solve_static(self.model, m_c=act.m_c, n_c=n_c, initial=self.sim.state)
        st = self.sim.state
        st.p[...], st.theta[...], st.v[...], st.omega[...] = rest.p, rest.theta, 0.0, 0.0
        n_full = np.zeros((act.m_c.size, 2)) if n_c is None else n_c
        if self.sim.actuator is not None:
            self.sim.actuator.m_c[...], self.sim.actuator.n_c[...] = act.m_c, n_full
        if self.sim.dead_time is not None:
            self.sim.dead_time.m_c[...], self.sim.dead_time.n_c[...] = act.m_c, n_full
            self.sim.delayed_applied = (act.m_c.copy(), n_full.copy())
        for name in ("integral", "integral_axial", "integral_input"):
            setattr(self.inner, name, np.zeros_like(getattr(self.inner, name)))
        if self.ctl.inner.allocator is not None:
            self.p_prev = self.ctl.inner.allocator.p_prev.copy()
        self.sim.state_modified()
        return self.pack()

    def names(self) -> list[str]:
        return [name for name, _, _ in self.parts]

    def slice(self, name: str) -> slice:
        """Where the part `name` lies in x."""
        i = 0
        for part, get, _ in self.parts:
            if part == name:
                return slice(i, i + get().size)
            i += get().size
        raise KeyError(name)

def at_bound(alloc) -> np.ndarray:
    """The chambers (n_seg, alpha) bool at a pressure bound under the allocation's last pressures:
    at p_max, or at p_min where it is below 0 (a chamber vented at p_min = 0 is not a bound)."""
    sat = alloc.saturation(alloc.p_prev)
    return (sat == 2) | ((sat == 1) & (alloc.geometry.p_min < 0))


def jacobian(f: LoopMap, x: np.ndarray, h: float = 1e-6) -> np.ndarray:
    """dF/dx at x by central differences, step h times each state's scale."""
    scales = f.scales()
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h * scales[i]
        cols.append((f(x + e) - f(x - e)) / (2 * e[i]))
    return np.stack(cols, axis=1)


class NoFixedPoint(RuntimeError):
    """The model loop has no fixed point near its start (e.g. a chamber held at a bound: the
    integral winds up), so it has no margin to give."""


TOLERANCE = 1e-8   # max |F(x) - x| / scale at the fixed point (the allocation's active sets leave ~3e-9)
ACCEPTED = 1e-7    # a chord-Newton stall below this is a fixed point: the commands held through the dead time
                   # are states, and carry the allocation's rounding (2e-8 of their scale on silicone_vacuum)


class NoAuthority(RuntimeError):
    """disturbance_scan: no segment's integral acts on the loop at its fixed point."""


def fixed_point(f: LoopMap, x: np.ndarray, j: np.ndarray, iterations: int) -> tuple[np.ndarray, float]:
    """(x, residual): chord Newton on F(x) = x with J (taken near x), each step halved until the
    residual (max |F(x) - x| / scale) falls, until it is below TOLERANCE or stalls."""
    scales = f.scales()
    inv = np.linalg.pinv(j - np.eye(x.size))   # (a state no one reads nor moves is an exact 1: see inert)

    def residual(y):
        try:
            with np.errstate(over="ignore", invalid="ignore"):
                r = f(y) - y
                res = float(np.max(np.abs(r / scales)))
        except BlowUpError:
            return None, math.inf
        return r, res if math.isfinite(res) else math.inf

    r, res = residual(x)
    for _ in range(iterations):
        if res < TOLERANCE:
            break
        step, alpha = inv @ r, 1.0
        while alpha > 1e-3:
            r_new, res_new = residual(x - alpha * step)
            if res_new < res:
                x, r, res = x - alpha * step, r_new, res_new
                break
            alpha /= 2
        else:
            break
    return x, res


def inert(j: np.ndarray, tol: float = 1e-9) -> np.ndarray:
    """The states (bool mask) that keep their value whatever the others do: row i of J is e_i
    (e.g. the stretch integral of a segment whose elements the chambers do not reach, or an
    integral the anti-windup holds at a pressure bound). They are constants of the loop: with
    J = [[A, b], [0, 1]] the modes are A's, and their eigenvalue 1 is not one. tol is above the
    central differences' rounding (~1e-10 on an entry of order 1); a real mode that close to 1
    would have a time constant of 1e9 control periods."""
    return np.abs(j - np.eye(j.shape[0])).max(axis=1) < tol


NEUTRAL = 1e-9   # |lambda - 1| below this is a time constant beyond 1e9 control periods: not a mode


def neutral(lam: np.ndarray) -> tuple[np.ndarray, int]:
    """(the eigenvalues less the neutral ones, how many were neutral). A neutral eigenvalue,
    |lambda - 1| < NEUTRAL, is an integral whose segment's chambers have (next to) no authority
    over the arm at x* (e.g. a pressure-only pair whose axial design holds both chambers at 0):
    it stores the history of a decaying error and neither grows nor decays."""
    still = np.abs(lam - 1.0) < NEUTRAL
    return lam[~still], int(still.sum())


def loop_point(f: LoopMap, newton: int = 30) -> tuple[np.ndarray, float]:
    """(x*, residual): the loop's fixed point, F(x*) = x*. J is taken at the start x_0 for a
    chord-Newton solve, again where that stalls (the allocation is piecewise linear: a chamber at a
    bound changes J). NoFixedPoint where none is near."""
    x = f.start()
    for _ in range(2):   # the second with J where the first stalled
        x, residual = fixed_point(f, x, jacobian(f, x), newton)
        if residual < TOLERANCE or not math.isfinite(residual) or residual > 1e-3:
            break
    if residual >= ACCEPTED:
        bounds = ""
        if math.isfinite(residual):
            offset, bounds = f.describe(x)
            bounds = f" ({bounds}; {100 * offset:.3g} % of the initial error left)" if bounds else ""
        raise NoFixedPoint(f"the loop on the controller's model has no fixed point near its start (residual "
                           f"{residual:.2g} after chord-Newton): a chamber at a pressure bound, or a target out of the "
                           f"model's reach, leaves the integral winding up{bounds}")
    return x, residual


def modes(j: np.ndarray) -> tuple[np.ndarray, int]:
    """(the eigenvalues of the loop's J that are modes, largest |lambda| first; how many neutral):
    the inert states and the neutral eigenvalues left out."""
    keep = ~inert(j)
    lam, still = neutral(np.linalg.eigvals(j[np.ix_(keep, keep)]))
    return lam[np.argsort(-np.abs(lam))], still


def loop_margin(scenario, newton: int = 30) -> Margin:
    """The margin of the scenario's physical law on its controller's model (module docstring):
    J at the fixed point (loop_point)."""
    t0 = time.perf_counter()
    f = LoopMap(scenario)
    x, residual = loop_point(f, newton)
    j = jacobian(f, x)
    lam, still = modes(j)
    offset, bounds = f.describe(x)
    return Margin(float(abs(lam[0])), f.dt, hertz(lam[0], f.dt), x.size, residual, time.perf_counter() - t0,
                  lam[:8], offset, bounds, still)


SCAN = 2.0 ** (np.arange(13) / 2.0)   # the disturbance rule's rates: 1 to 64 x the decay rule's
LATE = 16                             # samples of (T, 3T]
GOAL = 0.01          # the share of a disturbance's deflection left over [T, 3T] that is enough: the static
                     # criterion's 1 % for a model error as large as the initial error
GAIN_MARGIN = 2.0    # the rate chosen is at most the scan's slowest unstable one over this
SCAN_GAIN = 0.5      # a scan about the open loop's fixed point must at least halve the decay rule's error


@dataclass
class KiScan:
    """The disturbance rule (disturbance_scan): the rates tried and, at each, the closed loop's
    spectral radius and the worst segment disturbance's error over [T, 3T]. Shapes (k,)."""

    k_i: np.ndarray       # [1/s]
    rho: np.ndarray       # [-] (modes only: inert and neutral states left out)
    worst: np.ndarray     # [-] max over segments and times of ||p(t)||_L2 / ||p_open||_L2
    settle_time: float    # [s] T
    about: str = ""       # "" about the closed loop's fixed point; else where it was linearised, and why
    k_max: float = math.inf   # [1/s] the fastest rate the integral's filter allows (integral_cap)

    @property
    def allowed(self) -> np.ndarray:
        """The rates (bool mask) the rule may choose: stable, within a gain margin of GAIN_MARGIN
        below the slowest unstable rate of the scan (the arm is not its model), and at most k_max."""
        stable = self.rho < 1.0
        unstable = self.k_i[~stable]
        stable = stable & (self.k_i <= self.k_max)
        return stable & (self.k_i <= unstable.min() / GAIN_MARGIN) if unstable.size else stable

    @property
    def best(self) -> int:
        """The index of the rate chosen: among the allowed rates the slowest that leaves at most
        GOAL of a disturbance, else the one that leaves least; the decay rule's (0) if none is. A
        scan about the open loop's fixed point (`about`) that leaves no less than SCAN_GAIN of
        the decay rule's error at any rate tells nothing: the decay rule's rate is kept (seed 16's
        sideways arm 87 left 107 % at every rate, took the fastest, 2.07 1/s, and grew 1.31 x over
        its last 10 s)."""
        allowed = self.allowed
        if not allowed.any():
            return 0
        meets = allowed & (self.worst <= GOAL)
        if meets.any():
            return int(np.argmax(meets))
        i = int(np.argmin(np.where(allowed, self.worst, np.inf)))
        return 0 if self.about and self.worst[i] > SCAN_GAIN * self.worst[0] else i

    def text(self, rule_k_i: float) -> str:
        i, first = self.best, int(np.argmin(np.abs(self.k_i - rule_k_i)))
        t = self.settle_time
        return (f"k_i = {self.k_i[i]:.3g} 1/s leaves {100 * self.worst[i]:.3g} % of a segment disturbance's static "
                f"deflection over [{t:g}, {3 * t:g}] s (at 2/3 x the open loop's slowest decay, {rule_k_i:.3g} 1/s: "
                f"{100 * self.worst[first]:.3g} %; {int(np.count_nonzero(self.rho < 1.0))} of {self.k_i.size} rates "
                f"up to {self.k_i[-1]:.3g} 1/s stable{'; ' + self.about if self.about else ''})")


@dataclass
class KiDesign:
    """k_i from the model (design_k_i): the open loop's margin, the rate chosen, the loop at it."""

    open_loop: Margin     # k_i = 0: the passive arm under the feedforward, with the hold and the lag
    k_i: float            # [1/s] the rate chosen (0 if the open loop does not decay)
    closed_loop: Margin | None   # at k_i (None when k_i is 0, or not asked for)
    rule_k_i: float = 0.0        # [1/s] 2/3 of the open loop's slowest decay rate
    scan: KiScan | None = None   # the disturbance rule's (preflight.k_i_rule disturbance)
    note: str = ""               # why the disturbance rule kept rule_k_i

    def text(self) -> str:
        if self.k_i <= 0:
            return (f"the passive arm under the feedforward does not decay on the model ({self.open_loop.text()}): "
                    f"no integral rate stabilises it")
        out = f"2/3 x the open loop's slowest decay {self.open_loop.decay:.4g} 1/s = {self.rule_k_i:.4g} 1/s"
        if self.scan is not None:
            out += f"; the disturbance rule: {self.scan.text(self.rule_k_i)}"
        elif self.note:
            out += f" (kept: {self.note})"
        return out + (f"; the closed loop at {self.k_i:.4g} 1/s: {self.closed_loop.text()}" if self.closed_loop
                      else "")


def _powers(j: np.ndarray, n: int) -> tuple[np.ndarray, np.ndarray]:
    """(J^n, sum_{m < n} J^m) by doubling."""
    eye = np.eye(j.shape[0])
    power, total = eye, np.zeros_like(j)       # the result so far: J^0, the empty sum
    base, base_sum = j, eye                    # J^(2^b), sum_{m < 2^b} J^m
    while n:
        if n & 1:
            power, total = power @ base, total + power @ base_sum
        n >>= 1
        if n:
            base, base_sum = base @ base, base_sum + base @ base_sum
    return power, total


def disturbance_scan(scenario, rule_k_i: float, settle_time: float, newton: int = 30) -> KiScan:
    """The integral's rate that removes what a wrong model leaves (KiScan.best), on the closed loop's
    linearisation at rule_k_i (x*, J_1): a constant moment on segment j enters as the integral
    does, b_j = dF/d(k_i I_j), and k_i only scales the integral's columns of the other states'
    rows, so J(k) is J_1 with that block times k / rule_k_i (exact: the fixed point's shape does
    not move with k). From rest at x*, the disturbance's error is x_n = sum_{m < n} J^m b_j; its
    worst ||p||_L2 over n dt in [T, 3T] and over the segments (those whose integral acts at x*: one
    held at a bound deflects nothing), over the same disturbance's static
    deflection without the integral (||p_open||, J_1's other states alone), for k = rule_k_i x
    SCAN. Where the closed loop at rule_k_i has no fixed point on the model, J_1 is taken about the
    open loop's (open_loop_point)."""
    f = LoopMap(with_k_i(scenario, rule_k_i))
    free, about = None, ""
    try:
        x, _ = loop_point(f, newton)
    except NoFixedPoint:
        x, free, about = open_loop_point(scenario, f, newton)
    j1 = jacobian(f, x)
    integral = f.slice("integral")
    rest = np.ones(x.size, dtype=bool)
    rest[integral] = False
    b = np.where(rest[:, None], j1[:, integral] / rule_k_i, 0.0)   # (n, n_seg)
    p_rows = np.zeros(x.size, dtype=bool)
    p_rows[f.slice("p")] = True
    w = np.repeat(f.sim.rod.grid.node_weights[1:], 2)[:, None]

    def norm(xs):   # ||p||_L2 of each column
        return np.sqrt((w * xs[p_rows] ** 2).sum(axis=0))

    a = j1[np.ix_(rest, rest)]
    open_static = np.zeros_like(b)
    open_static[rest] = np.linalg.lstsq(np.eye(a.shape[0]) - a, b[rest], rcond=None)[0]
    scale = norm(open_static)
    # A segment whose integral has no authority at x* (its chambers at a bound: the anti-windup
    # holds it, its column of J is 0) deflects nothing; it is left out, not divided by 0.
    seen = scale > 1e-12 * scale.max(initial=0.0)
    if free is not None:
        seen &= free
    if not seen.any():
        raise NoAuthority("no segment's moment moves the model's arm at the loop's fixed point (every "
                          "segment's chambers at a bound): no disturbance to scan")
    b, scale = b[:, seen], scale[seen]
    steps = max(1, round(settle_time / f.dt))
    h = max(1, round(2 * steps / LATE))
    ks, rho, worst = rule_k_i * SCAN, [], []
    for k in ks:
        jk = j1.copy()
        jk[np.ix_(rest, np.flatnonzero(~rest))] *= k / rule_k_i
        lam, _ = modes(jk)
        rho.append(float(abs(lam[0])) if lam.size else 0.0)
        _, total = _powers(jk, steps)
        late_power, late_sum = _powers(jk, h)
        xs, err = total @ b, 0.0
        for _ in range(LATE + 1):
            err = max(err, float(np.max(norm(xs) / scale)))
            xs = late_power @ xs + late_sum @ b
        worst.append(err)
    return KiScan(ks, np.array(rho), np.array(worst), settle_time, about, integral_cap(f.inner.gains.integral_filter))


def integral_cap(tau_f: float) -> float:
    """The fastest rate [1/s] the disturbance rule may give an integral whose input is low-passed
    over tau_f [s] (controller.physical.integral_filter; inf without it): 1 / (2 tau_f). On a
    quasi-static arm of unit gain the pair closes tau_f s^2 + s + k_i, damped at 1 / (2 sqrt(k_i
    tau_f)): 0.71 at the cap, 0.63 on an arm 25 % softer than its model. Above it the filter's lag
    enters the integral's own loop, which the model's spectral radius alone does not bound (the
    arm is not its model): seed 16's arms 60, 73 and 96 took 5.3-7.7 1/s at tau_f 0.3 s, all stable
    on the model, and the arms grew or rang (a program at 230 %)."""
    return 1.0 / (2.0 * tau_f) if tau_f > 0 else math.inf


def open_loop_point(scenario, f: LoopMap, newton: int = 30) -> tuple[np.ndarray, np.ndarray, str]:
    """(x, free, about): a point to linearise f (the loop at the rule's rate) about where it has no
    fixed point on the model: the open loop's (k_i = 0), with f's integrals at zero. With the
    feedforward from rest, the model is its own rest and is asked the target's whole moment, while
    the arm is asked only the change from its rest: the model's loop can hold chambers at a bound
    that the arm never reaches (seed 16's sideways arm 19: the model's base segment at p_max, the
    arm's pressures within -16 and +13 kPa of its -30 / +24 kPa; the decay rule's 0.0241 1/s left it
    2.96 % at 10 s, 0.4 1/s settles it to 0.06 %). free (n_segments,) bool: the segments with no
    chamber at a bound there (as describe counts them), the only ones scanned; a segment at a bound
    is held by the anti-windup, and on one side only. NoFixedPoint where the open loop has none
    either."""
    f0 = LoopMap(with_k_i(scenario, 0.0))
    x0, _ = loop_point(f0, newton)
    x = f.start()
    for name in f0.names():
        x[f.slice(name)] = x0[f0.slice(name)]
    f0(x0)
    alloc = f0.ctl.inner.allocator
    integral = f.slice("integral")
    free = np.ones(integral.stop - integral.start, dtype=bool) if alloc is None else ~at_bound(alloc).any(axis=1)
    held = np.flatnonzero(~free)
    return x, free, ("linearised about the open loop's fixed point, the closed loop's having none on the model"
                     + (f"; segment(s) {', '.join(map(str, held))} left out, a chamber at a bound there"
                        if held.size else ""))


def _with(scenario, overrides: dict):
    """The scenario with dotted-field overrides."""
    from .scenario import load_scenario

    return load_scenario(scenario.sections, overrides)


def with_k_i(scenario, k_i: float):
    """The scenario with controller.physical.k_i = k_i [1/s]."""
    return _with(scenario, {"controller.physical.k_i": float(k_i)})


def with_damping(scenario, ratio: float):
    """The scenario with controller.physical.damping_ratio = ratio [-]."""
    return _with(scenario, {"controller.physical.damping_ratio": float(ratio)})


DAMPING_STEPS = (0.5, 0.25, 0.0)   # design_damping's tries, as fractions of the scenario's ratio


def damping_that_decays(scenario, design: KiDesign, say=print):
    """(scenario, its KiDesign): where the open loop does not decay (design.k_i 0) with the
    scenario's damping_ratio zeta > 0, the first of zeta x DAMPING_STEPS with which it does (said),
    else the scenario and design as given."""
    zeta = float(physical_settings(scenario)["damping_ratio"])
    if design.k_i > 0 or zeta <= 0:
        return scenario, design
    for step in DAMPING_STEPS:
        tried = with_damping(scenario, zeta * step)
        d = design_k_i(tried, closed_loop=False)
        if d.k_i > 0:
            say(f"[main] pre-flight: controller.physical.damping_ratio = {zeta * step:g} (at {zeta:g} the passive "
                f"arm under the feedforward does not decay on the model: {design.open_loop.text()})")
            return tried, d
    return scenario, design


def with_valves(scenario, say=print):
    """The scenario with controller.physical.valve_tau and valve_dead_time [s] those of the valves
    the pre-flight (and the simulator) model, sim.actuator_tau and sim.actuator_dead_time."""
    from .scenario import load_scenario

    tau, dead = float(scenario.sim.actuator_tau), float(scenario.sim.actuator_dead_time)
    say(f"[main] pre-flight: controller.physical.valve_tau = {tau:g} s, valve_dead_time = {dead:g} s: the "
        f"feedforward leads the valves as the model has them")
    return load_scenario(scenario.sections, {"controller.physical.valve_tau": tau,
                                             "controller.physical.valve_dead_time": dead})


def design_k_i(scenario, closed_loop: bool = True) -> KiDesign:
    """The integral's rate from the model: on the slowest mode (decay rate sigma_1, frequency
    omega_1) the quasi-static integral closes s^3 + 2 sigma_1 s^2 + omega_1^2 s + k_i omega_1^2,
    stable for k_i < 2 sigma_1 and fastest near k_i = 2 sigma_1 / 3, where the integral's root and
    the mode's pair decay alike. sigma_1 is the open loop's margin (k_i = 0, the hold and the lag
    included), so the rule holds whatever the arm's damping (docs/physical_control.md).
    preflight.k_i_rule disturbance goes on from there (disturbance_scan): the slowest decay can be
    a mode the integral hardly reaches (a third bending mode, the damping having sped the first
    two), and the rule then holds the integral far below what the arm takes. Where the closed
    loop at 2 sigma_1 / 3 has no fixed point the rule's rate is kept, and the reason noted."""
    open_loop = loop_margin(with_k_i(scenario, 0.0))
    if open_loop.decay <= 0:
        return KiDesign(open_loop, 0.0, None)
    k_i = float(f"{2.0 * open_loop.decay / 3.0:.3g}")   # 3 digits: a gain as a YAML file gives it
    settings = preflight_settings(scenario)
    scan, note, chosen = None, "", k_i
    if settings["k_i_rule"] == "disturbance":
        try:
            scan = disturbance_scan(scenario, k_i, settings["settle_time"])
            chosen = float(f"{scan.k_i[scan.best]:.3g}")
        except (NoFixedPoint, NoAuthority) as e:
            note = str(e)
    return KiDesign(open_loop, chosen, loop_margin(with_k_i(scenario, chosen)) if closed_loop else None, k_i,
                    scan, note)


def hertz(eigenvalue: complex, dt: float) -> float:
    """The frequency [Hz] of a discrete-time eigenvalue of a map over dt [s]: |arg lambda| / (2 pi dt)."""
    return abs(math.atan2(eigenvalue.imag, eigenvalue.real)) / (2 * math.pi * dt)


def physical_settings(scenario) -> dict:
    """The scenario's controller.physical, with the law's defaults."""
    return PHYSICAL.merge((scenario.sections.get("controller") or {}).get("physical"))


def preflight_settings(scenario) -> dict:
    return PREFLIGHT.check(PREFLIGHT.merge(scenario.sections.get("preflight"), "preflight"))


def designed(scenario, say=print, warn=None):
    """The scenario as it runs: with preflight.design_lead on (physical law), the valves' lag and
    dead time in the law (with_valves); with preflight.design_k_i on, controller.physical.k_i
    set from the model (design_k_i, the open loop only), and with preflight.design_damping the
    damping ratio lowered where the open loop does not decay (damping_that_decays); unchanged
    otherwise. Where the model gives
    no rate (no fixed point, an open loop that does not decay, or a model rest or loop that cannot
    be computed) the scenario's k_i is kept and the reason warned. The launcher and the in-process
    loop both call it, so both run one k_i."""
    law = (scenario.sections.get("controller") or {}).get("law", "paper")
    if law not in LAWS:
        return scenario
    settings = preflight_settings(scenario)
    if settings["design_lead"]:
        scenario = with_valves(scenario, say)
    if not settings["design_k_i"]:
        return scenario
    kept = float(physical_settings(scenario)["k_i"])
    try:
        design = design_k_i(scenario, closed_loop=False)
        if settings["design_damping"]:
            scenario, design = damping_that_decays(scenario, design, say)
    except (NoFixedPoint, StaticSolveError, BlowUpError) as e:
        (warn or _warn)(f"preflight.design_k_i: no rate from the model ({e}); controller.physical.k_i = {kept:g} "
                        f"kept")
        return scenario
    if design.k_i <= 0:
        (warn or _warn)(f"preflight.design_k_i: {design.text()}; controller.physical.k_i = {kept:g} kept")
        return scenario
    if design.scan is None and not design.note:
        say(f"[main] pre-flight: controller.physical.k_i = {design.k_i:g} 1/s from the model (2/3 x the open "
            f"loop's slowest decay {design.open_loop.decay:.4g} 1/s; was {kept:g})")
    else:
        say(f"[main] pre-flight: controller.physical.k_i = {design.k_i:g} 1/s from the model ({design.text()}; "
            f"was {kept:g})")
    return with_k_i(scenario, design.k_i)


def _warn(text: str) -> None:
    print(f"launch_graph: warning: {text}", file=sys.stderr, flush=True)


def check_margin(scenario, say=print, warn=None) -> Margin | None:
    """The launcher's pre-flight: computes the margin of a physical-law scenario, says it, and
    warns or refuses (ParameterError) when it is thin or unstable, or when the fixed point leaves
    a floor, as preflight.margin asks."""
    settings = preflight_settings(scenario)
    law = (scenario.sections.get("controller") or {}).get("law", "paper")
    if settings["margin"] == "off" or law not in LAWS:
        return None
    try:
        m = loop_margin(scenario)
    except NoFixedPoint as e:
        if settings["margin"] == "refuse":
            raise ParameterError(f"preflight: {e}") from None
        (warn or _warn)(f"preflight: {e}")
        return None
    say(f"[main] pre-flight margin of the physical law on the controller's model: {m.text()}")
    if m.decay < settings["min_decay"]:
        kind = "unstable" if m.rho >= 1 else "thinly stable"
        why = (f"preflight: the closed loop on the controller's model is {kind}: its slowest mode "
               f"({m.frequency:.3g} Hz) {'grows' if m.rho >= 1 else 'decays'} at "
               f"{abs(m.growth_rate):.4g} 1/s, below preflight.min_decay = {settings['min_decay']:g} 1/s (lower "
               f"controller.physical.k_i, or set preflight.margin: off)")
        if settings["margin"] == "refuse":
            raise ParameterError(why)
        (warn or _warn)(why)
    if m.offset > settings["max_offset"]:
        why = (f"preflight: on the controller's model the loop settles {100 * m.offset:.3g} % of the initial error "
               f"away from the target, above preflight.max_offset = {100 * settings['max_offset']:g} %"
               f"{' (' + m.bounds + ')' if m.bounds else ''}: a floor the law cannot remove")
        if settings["margin"] == "refuse":
            raise ParameterError(why)
        (warn or _warn)(why)
    return m


def main(argv=None) -> int:
    from .scenario import load_scenario, parse_overrides

    ap = argparse.ArgumentParser(prog="preflight", description="the physical law's closed-loop margin on the "
                                 "controller's model")
    ap.add_argument("scenario")
    ap.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE")
    ap.add_argument("--design", action="store_true", help="also the integral rate k_i from the model (design_k_i)")
    args = ap.parse_args(argv)
    try:
        sc = load_scenario(args.scenario, parse_overrides(args.set))
        m = loop_margin(sc)
        design = design_k_i(sc) if args.design else None
    except (ParameterError, NoFixedPoint) as e:
        print(f"preflight: {e}", file=sys.stderr)
        return 2
    print(m.text())
    if design is not None:
        print(f"design: {design.text()}")
    print("largest |eigenvalues|: " + ", ".join(f"{abs(v):.6f} ({hertz(v, m.dt):.3g} Hz)" for v in m.eigenvalues))
    return 0


if __name__ == "__main__":
    sys.exit(main())
