"""The sensor model of a lab's arm (Step 18 item 1): what a motion-capture system and the
pneumatics give, made from the simulator's true state. ROS-free; mocap_node.py is its node.

  - K markers at fixed arc lengths s_j on the rod (default 5, equally spaced, the tip included).
    A marker sits on the centreline, which the discrete rod has piecewise linear between nodes,
    so its true position is the linear interpolation of p over the nodes' s.
  - Its own clock: sample k is due at k / rate [s] (default 100 Hz). A sample is taken from the
    first state at or after that time and stamped with that state's time, the instant the markers
    were seen; states come every control period, so a rate above the control rate gives one
    sample per state (MocapSensor.effective_rate says so).
  - White noise of sigma [m] on each axis of each marker, independent over markers and samples.
  - A latency: a sample stamped t is delivered at t + latency (MocapSensor.ready).
  - Dropouts: a visible marker drops out at random at dropout_rate [1/s] for an exponential time
    of mean dropout_duration [s]; and scripted ones (dropout_marker, dropout_start,
    dropout_length: parallel arrays, e.g. the tip marker for 0.5 s). A hidden marker is sent with
    visible false and a NaN position, so that nobody uses it by mistake.
  - Optionally the chamber pressures with white noise of pressure_noise [Pa].
Seeded: every sample draws the same numbers whatever is visible, so the same states give the
same samples.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import check_fields, from_dataclass, spec
from soft_arm_common.sources import SOURCES

NONE = (-1.0,)   # an empty array parameter: rclpy cannot type an empty list (the chambers' boundaries do the same)


def given(values: tuple) -> tuple:
    """An array parameter's entries: () for NONE or []."""
    return () if tuple(values) in ((), NONE) else tuple(values)


@dataclass(frozen=True)
class MocapSettings:
    """The sensor model's settings (the scenario's `mocap:` section, the node's mocap.* parameters)."""

    enabled: bool = field(default=False, metadata=spec("-", "run the sensor model (mocap_node) in the graph"))
    count: int = field(default=5, metadata=spec("-", "markers, equally spaced along the rod with the last at the "
                                                "tip, when arc_lengths is empty", integer=True, low=1))
    arc_lengths: tuple = field(default=NONE, metadata=spec("m", "the markers' arc lengths on the undeformed rod, "
                                                           "increasing, each in (0, rod.length] ([-1] or []: "
                                                           "count markers equally spaced)"))
    rate: float = field(default=100.0, metadata=spec("Hz", "the sensor's own sample rate", low=0.0, low_open=True))
    noise: float = field(default=0.5e-3, metadata=spec("m", "sigma of the white noise on each axis of each marker",
                                                       low=0.0))
    latency: float = field(default=0.010, metadata=spec("s", "a sample is delivered this long after the "
                                                        "instant it was taken", low=0.0, high=1.0))
    dropout_rate: float = field(default=0.0, metadata=spec("1/s", "a visible marker drops out at random at "
                                                           "this rate (0: never)", low=0.0))
    dropout_duration: float = field(default=0.2, metadata=spec("s", "mean length of a random dropout "
                                                               "(exponential)", low=0.0, low_open=True))
    dropout_marker: tuple = field(default=NONE, metadata=spec("-", "scripted dropouts: the marker's index, 0 at "
                                                              "the base end (parallel to dropout_start and "
                                                              "dropout_length; [-1] or []: none)"))
    dropout_start: tuple = field(default=NONE, metadata=spec("s", "scripted dropouts: the time each begins, >= 0 "
                                                             "([-1] or []: none)"))
    dropout_length: tuple = field(default=NONE, metadata=spec("s", "scripted dropouts: how long each lasts, >= 0 "
                                                              "([-1] or []: none)"))
    pressures: bool = field(default=False, metadata=spec("-", "measure the chamber pressures too"))
    pressure_noise: float = field(default=500.0, metadata=spec("Pa", "sigma of the white noise on each measured "
                                                               "chamber pressure", low=0.0))
    seed: int = field(default=0, metadata=spec("-", "seed of the noise and the random dropouts", integer=True,
                                               low=0))

    def __post_init__(self):
        check_fields(self)
        scripted = (self.dropouts_marker, given(self.dropout_start), given(self.dropout_length))
        if len({len(x) for x in scripted}) != 1:
            raise ParameterError(f"mocap.dropout_marker, dropout_start, dropout_length: must have one entry each per "
                                 f"scripted dropout, got {len(scripted[0])}, {len(scripted[1])} and "
                                 f"{len(scripted[2])}")
        for name, values in zip(("dropout_marker", "dropout_start", "dropout_length"), scripted, strict=True):
            for i, x in enumerate(values):
                if not (math.isfinite(x) and x >= 0):
                    raise ParameterError(f"mocap.{name}[{i}] = {x!r}: must be finite and >= 0")
        for i, m in enumerate(scripted[0]):
            if m != int(m):
                raise ParameterError(f"mocap.dropout_marker[{i}] = {m!r}: must be a whole marker index")
        s = given(self.arc_lengths)
        for i, x in enumerate(s):
            if not (math.isfinite(x) and x > 0):
                raise ParameterError(f"mocap.arc_lengths[{i}] = {x!r}: must be > 0")
            if i and x <= s[i - 1]:
                raise ParameterError(f"mocap.arc_lengths[{i}] = {x!r}: must be greater than arc_lengths[{i - 1}] "
                                     f"= {s[i - 1]!r} (the markers go from the base to the tip)")

    @property
    def dropouts_marker(self) -> tuple:
        """The scripted dropouts' marker indices (given)."""
        return given(self.dropout_marker)

    @property
    def dropouts(self) -> list[tuple[int, float, float]]:
        """The scripted dropouts: (marker, start [s], length [s]) each."""
        return [(int(m), a, b) for m, a, b in zip(self.dropouts_marker, given(self.dropout_start),
                                                   given(self.dropout_length), strict=True)]

    def marker_arc_lengths(self, length: float) -> np.ndarray:
        """s_j (K,) [m] of the markers on a rod of this length [m]."""
        if not given(self.arc_lengths):
            s = length * np.arange(1, self.count + 1) / self.count
        else:
            s = np.asarray(given(self.arc_lengths), dtype=float)
            if s[-1] > length * (1.0 + 1e-12):
                raise ParameterError(f"mocap.arc_lengths[{s.size - 1}] = {float(s[-1])!r}: must be at most "
                                     f"rod.length = {length!r} m")
        bad = [i for i, m in enumerate(self.dropouts_marker) if m >= s.size]
        if bad:
            raise ParameterError(f"mocap.dropout_marker[{bad[0]}] = {self.dropouts_marker[bad[0]]!r}: there are "
                                 f"{s.size} markers (indices 0 to {s.size - 1})")
        return s


MOCAP = from_dataclass(MocapSettings, "mocap", doc="The motion-capture sensor model (soft_arm_sim/mocap.py)")
MOCAP_NODE_SECTIONS = (MOCAP, SOURCES)   # mocap_node's parameters


def mocap_settings(section: dict | None) -> MocapSettings:
    """The settings of a scenario's `mocap:` section (or of the mocap.* parameters), checked."""
    return MocapSettings(**MOCAP.merge(section))


@dataclass(frozen=True)
class MocapSample:
    """One sample: taken at t [s], delivered at t + latency. Shapes: K markers, (n_seg, alpha)."""

    t: float                     # [s] the instant the markers were seen (a state's time)
    index: int                   # the sample's index on the sensor's clock (due at index / rate)
    s: np.ndarray                # [m] (K,) the markers' arc lengths
    p: np.ndarray                # [m] (K, 2) measured (y, z); NaN where not visible
    visible: np.ndarray          # bool (K,)
    noise: float                 # [m] sigma per axis, as the sensor has it
    pressures: np.ndarray | None = None   # [Pa] (n_seg, alpha) measured, or None


def marker_positions(s_nodes: np.ndarray, p: np.ndarray, s: np.ndarray) -> np.ndarray:
    """The true positions (K, 2) [m] of markers at arc lengths s (K,) [m] on the centreline p (N, 2)
    [m], piecewise linear between the nodes at s_nodes (N,) [m]."""
    return np.stack([np.interp(s, s_nodes, p[:, 0]), np.interp(s, s_nodes, p[:, 1])], axis=1)


class SampleClock:
    """The sensor's timing alone (MocapSensor's, and what a consumer in lockstep expects): which
    state times it samples, and when a sample taken at t_s is delivered. Times in [s]; states are
    offered in time order."""

    def __init__(self, rate: float, latency: float):
        self.rate, self.latency = float(rate), float(latency)
        self.next_k = 0   # the next sample's index: due at next_k / rate

    def take(self, t: float) -> int | None:
        """The index of the sample the state at t takes, or None if none is due (then none is taken)."""
        if t < self.next_k / self.rate - 1e-9:
            return None
        index = math.floor(t * self.rate + 1e-9)
        self.next_k = index + 1
        return index

    def delivered(self, t_sample: float, now: float) -> bool:
        """Whether a sample taken at t_sample is delivered by now (its latency after)."""
        return t_sample <= now - self.latency + 1e-9


class MocapSensor:
    """The sensor model on a rod with nodes at s_nodes (N,) [m]: sample() on every state, ready()
    for what is delivered by now."""

    def __init__(self, settings: MocapSettings, s_nodes: np.ndarray):
        self.settings = settings
        self.s_nodes = np.asarray(s_nodes, dtype=float)
        self.s = settings.marker_arc_lengths(float(self.s_nodes[-1]))
        self.rng = np.random.default_rng(settings.seed)
        self.clock = SampleClock(settings.rate, settings.latency)
        self.hidden_until = np.full(self.s.size, -np.inf)   # [s] random dropouts
        self.last_t = None
        self.pending: list[MocapSample] = []          # taken, not delivered yet (in time order)

    def effective_rate(self, state_period: float) -> float:
        """[Hz] the samples per second this sensor gives on states every state_period [s]."""
        return min(self.settings.rate, 1.0 / state_period)

    def _scripted_hidden(self, t: float) -> np.ndarray:
        g = self.settings
        hidden = np.zeros(self.s.size, dtype=bool)
        for m, start, length in g.dropouts:   # to 1 ns: t from k T and from a stamp in ns alike
            if start - 1e-9 <= t < start + length - 1e-9:
                hidden[m] = True
        return hidden

    def sample(self, t: float, p: np.ndarray, pressures: np.ndarray | None = None) -> MocapSample | None:
        """The sample the state at t [s] (centreline p (N, 2) [m], chamber pressures (n_seg, alpha)
        [Pa]) gives, if one is due (queued for ready(), and returned), else None."""
        g = self.settings
        index = self.clock.take(t)
        if index is None:
            return None
        k = self.s.size
        noise = self.rng.standard_normal((k, 2)) * g.noise
        dt = 0.0 if self.last_t is None else max(t - self.last_t, 0.0)
        self.last_t = t
        onset = self.rng.random(k) < -math.expm1(-g.dropout_rate * dt)
        lengths = self.rng.exponential(g.dropout_duration, k)
        visible_before = t >= self.hidden_until
        drops = onset & visible_before
        self.hidden_until = np.where(drops, t + lengths, self.hidden_until)
        visible = (t >= self.hidden_until) & ~self._scripted_hidden(t)
        measured = marker_positions(self.s_nodes, p, self.s) + noise
        measured[~visible] = np.nan
        pressure = None
        if g.pressures and pressures is not None:
            pressures = np.asarray(pressures, dtype=float)
            pressure = pressures + self.rng.standard_normal(pressures.shape) * g.pressure_noise
        out = MocapSample(float(t), index, self.s.copy(), measured, visible, g.noise, pressure)
        self.pending.append(out)
        return out

    def ready(self, now: float) -> list[MocapSample]:
        """The samples delivered by now [s] (taken at t <= now - latency), oldest first; each once."""
        out = [x for x in self.pending if self.clock.delivered(x.t, now)]
        self.pending = self.pending[len(out):]
        return out
