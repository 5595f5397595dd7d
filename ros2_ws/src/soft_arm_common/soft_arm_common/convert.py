"""soft_arm_msgs <-> the numerical cores' arrays, with input validation. ROS-free (numpy only).

One home for every message's fields, used alike by the nodes, replay and the bag reader. The
messages are passed in (rclpy messages, or rosbags' deserialised ones: both carry the same
fields), so nothing here imports a message class.

Towards a message, the core objects are read by attribute (state.p, sample.p_t, ...). From a
message, `*_fields` return plain arrays, checked for length and finiteness; a bad field raises
InputError naming the field and the value, so that a node can log it, record an event and go on.
"""
from __future__ import annotations

import array as _array
import math

import numpy as np

from .errors import InputError
from .names import FRAME_ID

__all__ = ["InputError", "f64", "stamp_to_ns", "set_time", "header", "array", "pair", "check_grid",
           "state_to_msg", "state_fields", "target_to_msg", "target_fields", "command_to_msg", "command_fields",
           "command_k_v", "command_n_c", "actuation_to_msg", "actuation_fields", "mocap_to_msg", "mocap_fields"]


def f64(x) -> _array.array:
    """float64 array for a float64[] field by one memory copy (the generated setter would
    otherwise convert element by element)."""
    out = _array.array("d")
    out.frombytes(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    return out


def stamp_to_ns(stamp) -> int:
    """builtin_interfaces/Time -> [ns]."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_time(time_msg, t_ns: int) -> None:
    """Write t_ns [ns] into a builtin_interfaces/Time."""
    time_msg.sec, time_msg.nanosec = divmod(int(t_ns), 1_000_000_000)


def header(msg, t_ns: int, step: int | None = None):
    """Stamp a message with sim time t_ns [ns] in the base frame (and its control step)."""
    set_time(msg.header.stamp, t_ns)
    msg.header.frame_id = FRAME_ID
    if step is not None:
        msg.step = int(step)
    return msg


def array(msg, field: str, length: int, allow_empty: bool = False) -> np.ndarray | None:
    """msg.field as float64 (length,), checked for length and finiteness (None if empty and allowed)."""
    raw = getattr(msg, field)
    a = np.frombuffer(raw, dtype=np.float64) if isinstance(raw, _array.array) else np.asarray(raw, dtype=float)
    if allow_empty and a.size == 0:
        return None
    if a.shape != (length,):
        raise InputError(f"{type(msg).__name__}.{field}: length {a.size}, expected {length}")
    bad = ~np.isfinite(a)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{type(msg).__name__}.{field}[{i}] = {float(a[i])!r}: must be finite")
    return a


def pair(msg, y: str, z: str, length: int) -> np.ndarray:
    """Two float64[] fields (the y and z components) as one (length, 2) array."""
    return np.stack([array(msg, y, length), array(msg, z, length)], axis=1)


def check_grid(msg, s_expected: np.ndarray) -> None:
    """msg.s must be this node's arc-length grid (N nodes, same values to 1e-9 of the length)."""
    raw = msg.s
    s = np.frombuffer(raw, dtype=np.float64) if isinstance(raw, _array.array) else np.asarray(raw, dtype=float)
    if s.shape != s_expected.shape or np.max(np.abs(s - s_expected)) > 1e-9 * max(1.0, float(s_expected[-1])):
        raise InputError(f"{type(msg).__name__}.s: grid with N = {s.size} "
                         f"[{s[0] if s.size else float('nan'):.6g} .. {s[-1] if s.size else float('nan'):.6g}] "
                         f"differs from this node's N = {s_expected.size} [0 .. {s_expected[-1]:.6g}]")


# --- soft_arm_msgs/RodState ---------------------------------------------------------------------
def state_to_msg(msg, state, grid, step: int, t_ns: int, energy: float = float("nan")):
    """Fill a RodState from a rod state (p, v (N, 2); theta, omega (N-1,)) on `grid`."""
    header(msg, t_ns, step)
    msg.s = f64(grid.s_nodes)
    msg.s_theta = f64(grid.s_elements)
    msg.p_y, msg.p_z = f64(state.p[:, 0]), f64(state.p[:, 1])
    msg.v_y, msg.v_z = f64(state.v[:, 0]), f64(state.v[:, 1])
    msg.theta = f64(state.theta)
    msg.omega = f64(state.omega)
    msg.energy = float(energy)
    return msg


def state_fields(msg, n: int):
    """(p, v (n, 2) [m], [m/s]; theta, omega (n-1,) [rad], [rad/s]) of a RodState with n nodes."""
    return pair(msg, "p_y", "p_z", n), pair(msg, "v_y", "v_z", n), array(msg, "theta", n - 1), \
        array(msg, "omega", n - 1)


# --- soft_arm_msgs/Target -----------------------------------------------------------------------
def target_to_msg(msg, sample, s_nodes, step: int, t_ns: int):
    """Fill a Target from a target sample (p, p_t, p_tt (N, 2))."""
    header(msg, t_ns, step)
    msg.s = f64(s_nodes)
    msg.p_y, msg.p_z = f64(sample.p[:, 0]), f64(sample.p[:, 1])
    msg.v_y, msg.v_z = f64(sample.p_t[:, 0]), f64(sample.p_t[:, 1])
    msg.a_y, msg.a_z = f64(sample.p_tt[:, 0]), f64(sample.p_tt[:, 1])
    return msg


def target_fields(msg, n: int):
    """(p*, p*_t, p*_tt), each (n, 2) [m], [m/s], [m/s^2], of a Target with n nodes."""
    return pair(msg, "p_y", "p_z", n), pair(msg, "v_y", "v_z", n), pair(msg, "a_y", "a_z", n)


# --- soft_arm_msgs/OuterLoopCommand -------------------------------------------------------------
def command_to_msg(msg, cmd, grid, step: int, t_ns: int, message: str | None = None):
    """Fill an OuterLoopCommand from the outer stage's command (theta* triple and its solve);
    message: the text to send (None: the result's own)."""
    r = cmd.result
    header(msg, t_ns, step)
    msg.s, msg.s_theta = f64(grid.s_nodes), f64(grid.s_elements)
    msg.theta_star, msg.theta_star_t = f64(cmd.theta_star), f64(cmd.theta_star_t)
    msg.theta_star_tt = f64(cmd.theta_star_tt)
    msg.k_v_y, msg.k_v_z = f64(r.k_v[:, 0]), f64(r.k_v[:, 1])
    if cmd.n_c_star is not None:
        msg.n_c_star = f64(cmd.n_c_star)
    msg.residual_rel, msg.residual_abs = float(r.residual_rel), float(r.residual_abs)
    msg.iterations, msg.solve_time = int(r.iterations), float(r.solve_time)
    msg.solver, msg.status = r.solver, int(r.status)
    msg.message = r.message if message is None else message
    return msg


def command_fields(msg, n: int):
    """(theta*, theta*_t, theta*_tt), each (n-1,), of an OuterLoopCommand for n nodes."""
    return array(msg, "theta_star", n - 1), array(msg, "theta_star_t", n - 1), array(msg, "theta_star_tt", n - 1)


def command_n_c(msg, n: int) -> np.ndarray | None:
    """The designed axial force n_c* (n-1,) [N] of an OuterLoopCommand, None when empty (m_c only)."""
    return array(msg, "n_c_star", n - 1, allow_empty=True)


def command_k_v(msg, n: int) -> np.ndarray:
    """K_v (n, 2) [1/s] of an OuterLoopCommand."""
    return pair(msg, "k_v_y", "k_v_z", n)


# --- soft_arm_msgs/Actuation --------------------------------------------------------------------
def actuation_to_msg(msg, act, grid, step: int, t_ns: int):
    """Fill an Actuation from the inner stage's result (designed and realised m_c, allocation)."""
    header(msg, t_ns, step)
    msg.s_m = f64(grid.s_hinges)
    msg.m_c_design, msg.m_c = f64(act.m_c_design), f64(act.m_c)
    if act.n_c is not None:
        msg.s_n = f64(grid.s_elements)
        msg.n_c_2, msg.n_c_3 = f64(act.n_c[:, 0]), f64(act.n_c[:, 1])
    a = act.allocation
    if a is not None:
        msg.n_segments, msg.n_chambers = a.pressures.shape
        msg.pressures = f64(a.pressures.ravel())
        msg.saturated = a.saturated.ravel().tobytes()
        msg.allocation_residual_abs, msg.allocation_residual_rel = a.residual_abs, a.residual_rel
    msg.status, msg.message = int(act.status), act.message
    msg.compute_time = float(act.compute_time)
    return msg


def actuation_fields(msg, n: int):
    """(m_c (n-1,) [N m], n_c (n-1, 2) [N] or None) of an Actuation for n nodes: what the rod gets.
    An empty n_c component is zero; both empty means no internal force input."""
    m_c = array(msg, "m_c", n - 1)
    n2 = array(msg, "n_c_2", n - 1, allow_empty=True)
    n3 = array(msg, "n_c_3", n - 1, allow_empty=True)
    if n2 is None and n3 is None:
        return m_c, None
    zero = np.zeros(n - 1)
    return m_c, np.stack([zero if n2 is None else n2, zero if n3 is None else n3], axis=1)


# --- soft_arm_msgs/MocapMarkers -----------------------------------------------------------------
def mocap_to_msg(msg, sample, index: int, t_ns: int):
    """Fill a MocapMarkers from a sensor sample (soft_arm_sim.mocap.MocapSample: s (K,), p (K, 2)
    with NaN where not visible, visible (K,), noise, pressures (n_seg, alpha) or None), taken at
    t_ns [ns], sample `index` of the sensor's clock."""
    set_time(msg.header.stamp, t_ns)
    msg.header.frame_id = FRAME_ID
    msg.sample = int(index)
    msg.s = f64(sample.s)
    msg.p_y, msg.p_z = f64(sample.p[:, 0]), f64(sample.p[:, 1])
    msg.visible = [bool(v) for v in sample.visible]
    msg.noise = float(sample.noise)
    msg.pressures = f64(np.zeros(0) if sample.pressures is None else np.ravel(sample.pressures))
    return msg


def mocap_fields(msg, n_pressures: int = 0):
    """(s (K,) [m], p (K, 2) [m], visible (K,) bool, noise [m], pressures (n_pressures,) [Pa] or None)
    of a MocapMarkers, checked: one entry per marker in every array, s finite and increasing, a
    visible marker's position finite (a hidden one's is not read), noise finite and >= 0, the
    pressures empty or n_pressures finite values. InputError names the field and the value."""
    name = type(msg).__name__
    s = np.asarray(msg.s, dtype=float)
    k = s.size
    if k == 0:
        raise InputError(f"{name}.s: no markers")
    bad = ~np.isfinite(s)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(f"{name}.s[{i}] = {float(s[i])!r}: must be finite")
    if k > 1 and np.any(np.diff(s) <= 0):
        i = int(np.argmax(np.diff(s) <= 0)) + 1
        raise InputError(f"{name}.s[{i}] = {float(s[i])!r}: must be greater than s[{i - 1}] = {float(s[i - 1])!r}")
    visible = np.asarray(msg.visible, dtype=bool)
    if visible.shape != (k,):
        raise InputError(f"{name}.visible: length {visible.size}, expected {k} (one per marker)")
    p = np.full((k, 2), np.nan)
    for j, field in enumerate(("p_y", "p_z")):
        a = np.asarray(getattr(msg, field), dtype=float)
        if a.shape != (k,):
            raise InputError(f"{name}.{field}: length {a.size}, expected {k} (one per marker)")
        bad = visible & ~np.isfinite(a)
        if bad.any():
            i = int(np.argmax(bad))
            raise InputError(f"{name}.{field}[{i}] = {float(a[i])!r}: must be finite for a visible marker")
        p[:, j] = np.where(visible, a, np.nan)
    noise = float(msg.noise)
    if not (math.isfinite(noise) and noise >= 0):
        raise InputError(f"{name}.noise = {noise!r}: must be finite and >= 0")
    pressures = array(msg, "pressures", n_pressures, allow_empty=True)
    return s, p, visible, noise, pressures
