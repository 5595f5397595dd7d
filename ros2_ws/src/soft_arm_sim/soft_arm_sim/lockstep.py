"""The simulator node's run policy, ROS-free: start-up handshake, lockstep and realtime stepping,
the command watchdog and its timeout policy, and the end of the run.

    lockstep (default): state k is offered; the rod advances only when the actuation stamped with
      state k's stamp arrives. Deterministic, as fast as the graph allows.
    realtime: a wall timer at control_period / rate_factor with a zero-order hold on the latest
      actuation; a period whose newest command answers a state older than the previous one is
      counted as stale.

Start-up: once the graph is complete (the node says so) and `settle_time` [s] has passed, state 0
is offered. Discovery is not symmetric: a reader the sender has not matched yet misses a message,
so until the first actuation arrives state 0 is offered again every `start_retry` [s] (every node
answers a repeated stamp from its cache). After `command_timeout` [s] without the actuation for
the current state, `timeout_policy` applies: pause (re-offer the state every timeout), hold (the
last command) or zero.

The driver talks to its node through `out`, an object with
    offer(step, republish)            publish state `step` (and /clock); republish: an offer again
    record(level, code, text)         record an event; level "info", "warn" or "error"
    log(level, text)                  a log line
    finish()                          the run is over
`now` is the wall clock [s] (time.monotonic by default; tests pass their own).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

from soft_arm_common.schema import Param, Section
from soft_arm_common.sources import SOURCES
from soft_arm_common.timing import INITIAL_PARAM, MARKER_EVERY
from soft_arm_model.rod_params import ROD

from .config import SIM, VALVES, SimConfig
from .safety import SAFETY, Envelope
from .stepper import BlowUpError, Simulator

# The simulator node's own parameters (top-level names).
LOCKSTEP = Section("", (
    Param("settle_time", 1.0, "s", "wall time after the graph is complete before state 0 (late readers)",
          low=0.0, dynamic=True),
    Param("start_retry", 0.5, "s", "offer state 0 again after this wall time without an actuation",
          low=1e-3, dynamic=True),
    Param("log_every", 2.0, "s", "sim time between progress lines", low=0.0, low_open=True, dynamic=True),
    MARKER_EVERY,
    Param("wait_for", ("state:1:1", "actuation:1:1"), doc="graph needed before step 0, as "
          "topic:min_subscribers:min_publishers (the loop's links and the recorder)", dynamic=True),
    INITIAL_PARAM,
), "The simulator node's own: run policy (lockstep.py), markers, start condition, initial state")
SIM_NODE_SECTIONS = (ROD, SIM, VALVES, LOCKSTEP, SAFETY, SOURCES)

SLOW_STEP = 0.05  # [s] a lockstep round trip longer than this is counted as slow


@dataclass
class Timing:
    """The run policy's wall-clock settings (of LOCKSTEP's parameters)."""

    settle_time: float = 1.0
    start_retry: float = 0.5
    log_every: float = 2.0

    @classmethod
    def of(cls, values: dict) -> Timing:
        return cls(values["settle_time"], values["start_retry"], values["log_every"])


class LockstepDriver:
    def __init__(self, sim: Simulator, config: SimConfig, out, timing: Timing | None = None, now=time.monotonic,
                 envelope: Envelope | None = None):
        self.sim, self.config, self.out = sim, config, out
        self.envelope = envelope or Envelope.of(SAFETY.defaults(), config.rod)
        self.clipped_steps = 0
        self.timing = timing or Timing()
        self.now = now
        self.dt_ns = round(config.control_period * 1e9)
        self.step = 0
        self.started = self.finished = False
        self.exit_code = 0
        self.stale_commands = self.timeouts = self.start_retries = self.slow_steps = 0
        self.slowest_step = 0.0       # [s] the longest lockstep round trip
        self._latest = None           # realtime: (step, m_c, n_c, pressures) of the newest valid actuation
        self._held = (None, None, None)   # last applied (m_c, n_c, pressures)
        self._timed_out = False
        self._wall0 = self._ready_since = None
        self._final_rtf = None
        self._awaiting_since = None   # wall time the current state was first offered (lockstep)
        self._last_offer = None       # wall time it was last offered

    @property
    def lockstep(self) -> bool:
        return self.config.mode == "lockstep"

    def stamp_ns(self, step: int | None = None) -> int:
        return (self.step if step is None else step) * self.dt_ns

    # --- start ----------------------------------------------------------------------------------
    def try_start(self, graph_ready: bool) -> bool:
        """Called periodically before the start; True once state 0 went out."""
        if self.started or not graph_ready:
            return self.started
        if self._ready_since is None:
            self._ready_since = self.now()
        if self.now() - self._ready_since < self.timing.settle_time:
            return False
        self.started = True
        self._wall0 = self.now()
        self._offer()
        return True

    # --- inputs ---------------------------------------------------------------------------------
    def on_actuation(self, step: int, stamp_ns: int, m_c, n_c, pressures=None) -> str | None:
        """A valid actuation for state `step` at `stamp_ns` (pressures: its chamber pressures [Pa],
        which the valves' slew limit takes); returns the reason when it is refused."""
        if self.finished:
            return None
        if self.sim.slew is not None:
            pressures = self.sim.slew.sent(pressures, m_c, n_c)   # InputError: the sender is told
        if self.lockstep:
            if stamp_ns != self.stamp_ns() or step != self.step:
                return (f"Actuation for step {step} (stamp {stamp_ns} ns) does not match the current state "
                        f"step {self.step} (stamp {self.stamp_ns()} ns)")
            if self._timed_out:
                self._timed_out = False
                self.out.record("info", "command_resumed", f"actuation resumed at step {self.step}")
                self.out.log("info", f"actuation resumed at step {self.step}")
            self._advance(m_c, n_c, pressures)
            return None
        if self._latest is not None and step < self._latest[0]:
            return f"Actuation step {step} is older than the held step {self._latest[0]}"
        self._latest = (step, m_c, n_c, pressures)
        return None

    def realtime_tick(self) -> None:
        """One period of the wall timer (realtime mode): advance with the newest command held."""
        if self.finished:
            return
        m_c = n_c = pressures = None
        if self._latest is not None:
            k, m_c, n_c, pressures = self._latest
            # A command answers the state one period back at best (it is computed after that state
            # went out); anything older means the controller missed a period.
            if k < self.step - 1:
                self.stale_commands += 1
        self._advance(m_c, n_c, pressures)

    def watchdog(self) -> None:
        """Missing commands (lockstep): re-offer state 0 at start-up; after command_timeout apply the
        policy, log it and record an event."""
        if self._awaiting_since is None or self.finished or not self.lockstep:
            return
        timeout, policy = self.config.command_timeout, self.config.timeout_policy
        now = self.now()
        since_offer = now - self._last_offer
        if now - self._awaiting_since < timeout:
            if self.step == 0 and since_offer >= self.timing.start_retry:
                self.start_retries += 1
                text = f"no actuation for step 0 after {since_offer:.2f} s: state 0 offered again"
                self.out.log("info", text)
                self.out.record("info", "start_retry", text)
                self._offer(republish=True)
            return
        just_timed_out = not self._timed_out
        if just_timed_out:
            self._timed_out = True
            self.timeouts += 1
            text = f"no actuation for step {self.step} within {timeout} s: policy '{policy}'"
            self.out.log("warn", text)
            self.out.record("warn", "command_timeout", text)
        if policy == "pause":
            if just_timed_out or since_offer >= timeout:
                self._offer(republish=True)  # so that a restarted controller can pick the loop up
        else:
            self._advance(*(self._held if policy == "hold" else (None, None, None)))

    # --- stepping -------------------------------------------------------------------------------
    def _offer(self, republish: bool = False) -> None:
        self.out.offer(self.step, republish)
        self._last_offer = self.now()
        if not republish:
            self._awaiting_since = self._last_offer
            self._log_progress()

    def _log_progress(self) -> None:
        every = max(1, round(self.timing.log_every / self.config.control_period))
        if self.step % every == 0 and self.step > 0:
            t = self.step * self.config.control_period
            self.out.log("info", f"t = {t:.2f} s sim, real-time factor {t / max(self.now() - self._wall0, 1e-9):.2f}, "
                                 f"stale={self.stale_commands}")

    def _advance(self, m_c, n_c, pressures=None) -> None:
        m_c, n_c = self.sim.valves(m_c, n_c, pressures)
        m_c, n_c, clipped = self.envelope.clip(m_c, n_c, self._held[0])
        if clipped:
            self.clipped_steps += 1
            self.out.record("warn", "safety_clip", f"step {self.step}: {clipped}")
        try:
            self.sim.step(m_c, n_c)
        except BlowUpError as e:
            self.out.record("error", "blow_up", str(e))
            self.out.log("error", f"stopping: {e}")
            self.exit_code = 3
            self._finish()
            return
        self._held = (m_c, n_c, pressures)
        if self.lockstep:  # state out -> actuation back: the graph's round trip
            loop_time = self.now() - self._awaiting_since
            self.slowest_step = max(self.slowest_step, loop_time)
            self.slow_steps += loop_time > SLOW_STEP
        self.step += 1
        self._offer()
        if self.config.duration > 0 and self.stamp_ns() >= round(self.config.duration * 1e9):
            self.out.record("info", "end_of_run", f"reached duration {self.config.duration} s at step {self.step}")
            t = self.step * self.config.control_period
            rtf = self._final_rtf = t / max(self.now() - self._wall0, 1e-9)
            self.out.log("info", f"run complete: {self.step} steps, t = {t:g} s, real-time factor {rtf:.2f}; "
                                 f"slowest step {1e3 * self.slowest_step:.1f} ms wall, {self.slow_steps} over 50 ms, "
                                 f"{self.start_retries} start retries")
            self._finish()

    def summary(self) -> dict:
        """The run so far, for the node's end-of-run report: steps, sim time [s], real-time factor,
        the slowest lockstep round trip [s] and the counts of slow steps, start-up retries, stale
        commands, timeouts and clipped steps."""
        t = self.step * self.config.control_period
        rtf = self._final_rtf   # at the end of the run (not at the process's)
        if rtf is None and self._wall0 is not None:
            rtf = t / max(self.now() - self._wall0, 1e-9)
        return {"steps": self.step, "t": t, "real_time_factor": rtf, "slowest_step": self.slowest_step,
                "slow_steps": self.slow_steps, "start_retries": self.start_retries,
                "stale_commands": self.stale_commands, "timeouts": self.timeouts, "clipped_steps": self.clipped_steps}

    def _finish(self) -> None:
        self.finished = True
        self.out.finish()
