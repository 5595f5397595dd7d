"""Time stepper: velocity Verlet (the default) or the stiff SDIRK2 stepper (implicit.py), with
sub-steps inside each control period.

Inputs (m_c, n_c) are held constant over a control period (zero-order hold, as a digital
controller applies them). Verlet's sub-step count is the smallest that keeps dt_sub below
`cfl * max_stable_dt`; an explicit count that would be unstable is refused (stability.substeps_for).
SDIRK2 is stable at any step; its "auto" count is set by the bending motion (stability.substeps_for).
"""
from __future__ import annotations

import math

import numpy as np
from soft_arm_model import kernels as model_kernels
from soft_arm_model.rod import Rod, RodKinematics, clamp_base
from soft_arm_model.rod_params import RodParams
from soft_arm_model.stability import max_frequency, max_stable_dt, substeps_for
from soft_arm_model.statics import solve_static

from . import implicit, kernels
from .actuator import DeadTime, FirstOrderLag, SlewLimit
from .config import SIM, SimConfig, check_valves

_ZERO1, _ZERO2 = np.zeros(1), np.zeros((1, 2))  # placeholders for absent inputs (never read)


def _zeros_or(cmd, shape) -> np.ndarray:
    """A command as a float array of `shape` (None: zeros, the chambers vented)."""
    return np.zeros(shape) if cmd is None else np.ascontiguousarray(cmd, dtype=float).reshape(shape)


class BlowUpError(RuntimeError):
    """The state left the finite range (NaN/Inf or a strain beyond any physical meaning)."""


class Simulator:
    """Advance a clamped-free rod by whole control periods.

    control_dt [s]: the period at which inputs change and states are published.
    substeps: "auto" or a positive integer; cfl in (0, 1]: safety factor on the stability limit.
    """

    def __init__(self, params: RodParams, control_dt: float, substeps="auto", cfl: float = 0.8,
                 state: RodKinematics | None = None, compiled: bool = True, actuator_tau: float = 0.0,
                 actuator_dead_time: float = 0.0, actuator_slew: float = 0.0, chambers=None,
                 integrator: str = "verlet"):
        """integrator: "verlet" (explicit velocity Verlet, kernels.py) or "sdirk2" (the stiff
        stepper, implicit.py). actuator_tau [s]: first-order lag of the actuation (actuator.py); 0: ideal, the inputs
        act as given over the control period. actuator_dead_time [s]: each command reaches the
        actuator this long after it is given (actuator.DeadTime); 0: at once. actuator_slew
        [Pa/s]: the valves' slew limit on the chambers (soft_arm_model.chambers.ChamberGeometry)
        that `valves` applies (actuator.SlewLimit); 0: none."""
        SIM["control_period"].check(control_dt, "control_dt")
        SIM["cfl"].check(cfl, "cfl")
        SIM["integrator"].check(integrator, "integrator")
        self.integrator = integrator
        self.params = params
        self.rod = Rod(params)
        self.control_dt = float(control_dt)
        self.dt_limit = max_stable_dt(params)
        self.omega_max = max_frequency(params)
        self.substeps = substeps_for(params, self.control_dt, substeps, cfl, integrator)
        self.dt = self.control_dt / self.substeps
        self.state = state.copy() if state is not None else RodKinematics.straight(self.rod.grid)
        self.step_count = 0
        SIM["actuator_tau"].check(actuator_tau, "actuator_tau")
        self.actuator = FirstOrderLag(actuator_tau, params.n_nodes - 1) if actuator_tau > 0 else None
        SIM["actuator_dead_time"].check(actuator_dead_time, "actuator_dead_time")
        self.dead_time = DeadTime(actuator_dead_time, self.control_dt, params.n_nodes - 1) \
            if actuator_dead_time > 0 else None
        SIM["actuator_slew"].check(actuator_slew, "actuator_slew")
        check_valves(actuator_slew, chambers)
        self.slew = SlewLimit(actuator_slew, self.control_dt, chambers, self.rod.grid) if actuator_slew > 0 else None
        # what acts at the end of the last sub-step, with a dead time and no lag (else the lag's); public
        # for the pre-flight, which carries it as a state
        self.delayed_applied = (np.zeros(params.n_nodes - 1), np.zeros((params.n_nodes - 1, 2)))
        self._acc = None
        self._inputs = (None, None, None)
        # compiled: kernels.py (bitwise equal to the numpy path).
        self.compiled = compiled
        self._consts = model_kernels.constants(self.rod)
        self.newton_iterations = self.jacobians = self.splits = 0   # sdirk2's, over the run
        self._newton = None                            # sdirk2's Jacobian, kept across periods
        if compiled and integrator == "sdirk2":   # compile (or load the cache) now, not in the first step
            self.fork().step()
        elif compiled:
            w, inputs = self.state.copy(), self._input_arrays(None, None, None)
            acc = self._accelerations(w, inputs)
            kernels.verlet(w.p, w.v, w.theta, w.omega, *acc, 1, self.dt, *inputs, *self._consts)

    @classmethod
    def from_config(cls, config: SimConfig, initial: str = "straight") -> Simulator:
        """The simulator of a validated SimConfig (config.py), starting straight (paper eq. (IC)) or,
        with initial "static", from the rod's equilibrium under gravity (statics.solve_static)."""
        sim = cls(config.rod, config.control_period, config.substeps, config.cfl, actuator_tau=config.actuator_tau,
                  actuator_dead_time=config.actuator_dead_time, actuator_slew=config.actuator_slew,
                  chambers=config.chambers, integrator=config.integrator)
        if initial == "static":
            sim.state = solve_static(config.rod)
        return sim

    @classmethod
    def from_scenario(cls, scenario, initial_state: bool = True) -> Simulator:
        """The simulator a loaded scenario describes (soft_arm_bringup.scenario.Scenario: its `sim`
        config and `initial` type). initial_state=False skips the equilibrium solve (a check of
        the settings only)."""
        return cls.from_config(scenario.sim, scenario.initial if initial_state else "straight")

    # what a control step never changes: shared by a fork (the rest is copied)
    _FIXED = frozenset(("params", "rod", "control_dt", "dt_limit", "omega_max", "substeps", "dt", "integrator",
                        "compiled", "_consts"))

    def fork(self) -> Simulator:
        """A simulator that goes on from this one's exact point (state, actuator, caches) and steps
        bit for bit as a deep copy would, sharing the rod and its constants, which stepping never
        changes: a cheap copy.deepcopy for a prediction (the Cosserat EKF's estimate)."""
        import copy

        twin = object.__new__(Simulator)
        for key, value in self.__dict__.items():
            twin.__dict__[key] = value if key in self._FIXED else copy.deepcopy(value)
        return twin

    def state_modified(self) -> None:
        """Call after changing `state` in place between steps: the accelerations cached for the old
        state are recomputed at the next step (sdirk2: its Jacobian and first guess too)."""
        self._acc = None
        if self._newton is not None:
            self._newton.reset()

    def valves(self, m_c=None, n_c=None, pressures=None):
        """The fields (m_c, n_c) the valves let through this control period for a command: the
        chamber pressures sent (n_seg x alpha [Pa]; None with no fields: vent) and the fields they
        realise. Without a slew limit (sim.actuator_slew 0) the fields as given; with one, the
        fields of the limited pressures (actuator.SlewLimit; InputError for pressures that do not
        fit the chambers). Call once per control period, before `step`."""
        if self.slew is None:
            return m_c, n_c
        return self.slew.command(pressures, m_c, n_c)

    def step(self, m_c=None, n_c=None, loads=None) -> RodKinematics:
        """Advance one control period with m_c (N-1,) [N m], n_c (N-1, 2) [N] and external loads
        (forcing.ExternalLoads) held constant. Returns the state (owned by the simulator)."""
        if self.integrator == "sdirk2":
            return self._step_implicit(m_c, n_c, loads)
        if self.actuator is not None or self.dead_time is not None:
            return self._step_lagged(m_c, n_c, loads)
        rod, st, dt = self.rod, self.state, self.dt
        inputs = (m_c, n_c, loads)
        fast = self.compiled
        arrays = self._input_arrays(m_c, n_c, loads) if fast else None
        if self._acc is None or any(a is not b for a, b in zip(inputs, self._inputs, strict=True)):
            self._acc = self._accelerations(st, arrays) if fast else rod.accelerations(st, m_c, n_c, loads)
            self._inputs = inputs
        acc_p, acc_th = self._acc
        if fast:
            acc_p, acc_th = kernels.verlet(st.p, st.v, st.theta, st.omega, acc_p, acc_th, self.substeps, dt,
                                           *arrays, *self._consts)
        else:
            half = 0.5 * dt
            for _ in range(self.substeps):
                st.v += half * acc_p
                st.omega += half * acc_th
                st.p += dt * st.v
                st.theta += dt * st.omega
                acc_p, acc_th = rod.accelerations(st, m_c, n_c, loads)
                st.v += half * acc_p
                st.omega += half * acc_th
            clamp_base(st.v)
        self._acc = (acc_p, acc_th)
        return self._end_period(st)

    def _step_lagged(self, m_c, n_c, loads) -> RodKinematics:
        """One control period through the actuator lag and dead time: the applied inputs change
        every sub-step (their value at the end of the sub-step enters its second half-kick, as
        Verlet takes them); the dead time picks the command by the sub-step's midpoint."""
        st = self.state
        lag, delay = self.actuator, self.dead_time
        if delay is not None:
            delay.push(m_c, n_c)
        if self._acc is None:
            now = (lag.m_c, lag.n_c) if lag is not None else self.delayed_applied
            self._acc = self._loads_at(st, *now, loads)
        if self.compiled:
            applied = self._lagged_compiled(m_c, n_c, loads)   # sets self._acc
        else:
            acc_p, acc_th = self._acc
            half = 0.5 * self.dt
            for j in range(self.substeps):
                cmd = (m_c, n_c) if delay is None else delay.at((j + 0.5) * self.dt)
                applied = lag.advance(*cmd, self.dt) if lag is not None else cmd
                st.v += half * acc_p
                st.omega += half * acc_th
                st.p += self.dt * st.v
                st.theta += self.dt * st.omega
                acc_p, acc_th = self.rod.accelerations(st, *applied, loads)
                st.v += half * acc_p
                st.omega += half * acc_th
                clamp_base(st.v)
            self._acc = (acc_p, acc_th)
        if lag is None:
            self.delayed_applied = tuple(a.copy() for a in applied)
        self._inputs = (None, None, None)
        return self._end_period(st)

    def _lagged_compiled(self, m_c, n_c, loads):
        """_step_lagged's sub-steps in one compiled call (kernels.verlet_lagged, the same operations
        as one call a sub-step); sets self._acc, returns the command of the last sub-step."""
        st, lag, delay = self.state, self.actuator, self.dead_time
        late, early = self._period_commands(m_c, n_c)
        early_until = 0 if delay is None else sum((j + 0.5) * self.dt < delay.r   # DeadTime.at's rule
                                                  for j in range(self.substeps))
        if lag is not None:
            lag_a, m_app, n_app = math.exp(-self.dt / lag.tau), lag.m_c, lag.n_c   # FirstOrderLag.advance's
        else:
            lag_a, m_app, n_app = 0.0, _ZERO1, _ZERO2
        f, tau, has_loads = self._input_arrays(None, None, loads)[4:]
        self._acc = kernels.verlet_lagged(st.p, st.v, st.theta, st.omega, *self._acc, self.substeps, self.dt, lag_a,
                                          lag is not None, m_app, n_app, *late, *early, early_until, f, tau, has_loads,
                                          *self._consts)
        return late if self.substeps - 1 >= early_until else early

    def _step_implicit(self, m_c, n_c, loads) -> RodKinematics:
        """One control period of SDIRK2 sub-steps (implicit.sdirk2): the lag integrated exactly to
        each stage's time, the dead time's command switching at its exact time in the period."""
        st, lag, delay, n_el = self.state, self.actuator, self.dead_time, self.params.n_nodes - 1
        if delay is not None:
            delay.push(m_c, n_c)
        late, early = self._period_commands(m_c, n_c)
        switch = 0.0 if delay is None else delay.r
        if lag is not None:
            tau, m_app, n_app = lag.tau, lag.m_c, lag.n_c
        else:
            tau, m_app, n_app = 1.0, _ZERO1, _ZERO2   # never read without a lag
        f, tau_ext, has_loads = self._input_arrays(None, None, loads)[4:]
        if self._newton is None:
            self._newton = implicit.NewtonState.of(n_el)
        nw = self._newton
        fresh = nw.fresh
        iters, jacs, slowest, splits = implicit.sdirk2(
            st.p, st.v, st.theta, st.omega, self.substeps, self.dt, lag is not None, tau, m_app, n_app, *early, *late,
            switch, f, tau_ext, has_loads, *self._consts, self.params.length, implicit.TOL, implicit.MAX_ITER,
            *nw.blocks, fresh, nw.a_p, nw.a_t)
        nw.after(fresh, jacs, slowest)
        self.jacobians += jacs
        if iters < 0:
            raise BlowUpError(f"sdirk2: Newton did not converge in step {self.step_count + 1} (t = {st.t:.6g} s), "
                              f"even with the sub-step split in {2 ** implicit.MAX_SPLIT}: numerical blow-up")
        self.newton_iterations += iters
        self.splits += splits
        if lag is None and delay is not None:
            self.delayed_applied = tuple(a.copy() for a in late)
        self._acc, self._inputs = None, (None, None, None)
        return self._end_period(st)

    def _end_period(self, st: RodKinematics) -> RodKinematics:
        """A control period's close, whichever the stepper: the step count, the time, the checks."""
        self.step_count += 1
        st.t = self.step_count * self.control_dt
        self._check(st)
        return st

    def _period_commands(self, m_c, n_c):
        """(late, early): the commands (m_c (N-1,), n_c (N-1, 2)) acting in this control period, the
        dead time's pushed already: early until the dead time's switch (delay.r into the period),
        late after it; without a dead time both are the command given (zeros for None)."""
        delay, n_el = self.dead_time, self.params.n_nodes - 1
        if delay is None:
            given = (_zeros_or(m_c, (n_el,)), _zeros_or(n_c, (n_el, 2)))
            return given, given
        return (delay.m_c[delay.q], delay.n_c[delay.q]), (delay.m_c[delay.q + 1], delay.n_c[delay.q + 1])

    def _loads_at(self, st, m_c, n_c, loads):
        if self.compiled:
            return self._accelerations(st, self._input_arrays(m_c, n_c, loads))
        return self.rod.accelerations(st, m_c, n_c, loads)

    def _input_arrays(self, m_c, n_c, loads) -> tuple:
        """The inputs as the kernels take them (soft_arm_model.kernels.input_arrays)."""
        return model_kernels.input_arrays(self.params.n_nodes - 1, m_c, n_c, loads)

    def _accelerations(self, st: RodKinematics, arrays: tuple):
        return model_kernels.accelerations(st.p, st.v, st.theta, st.omega, *arrays, *self._consts)

    def energy(self, m_c=None, n_c=None) -> dict:
        return self.rod.energy(self.state, m_c, n_c)

    def _check(self, st: RodKinematics) -> None:
        # One sum per array: a NaN or Inf anywhere makes it non-finite (a finite sum overflowing
        # to Inf would be a blow-up too). Squared stretch avoids a sqrt per element.
        if not np.isfinite(st.p.sum() + st.v.sum() + st.theta.sum() + st.omega.sum()):
            raise BlowUpError(f"non-finite state at t = {st.t:.6g} s (step {self.step_count})")
        d = st.p[1:] - st.p[:-1]
        stretch2 = float((d * d).sum(axis=1).max()) / self.rod.ds**2
        if stretch2 > 100.0**2:
            raise BlowUpError(f"element stretch {stretch2**0.5:.3g} > 100 at t = {st.t:.6g} s: numerical blow-up")
