"""Conversions between the numerical core's arrays and soft_arm_msgs, with input validation.

Validation errors are InputError with a message naming the field and the value, so a node can
log it, record an event and keep running.
"""
from __future__ import annotations

import array as _array

import numpy as np

from .grid import Grid
from .rod import RodState


class InputError(ValueError):
    pass


def f64(x) -> _array.array:
    """float64 array for a float64[] field by one memory copy (the generated setter would
    otherwise convert element by element)."""
    out = _array.array("d")
    out.frombytes(np.ascontiguousarray(x, dtype=np.float64).tobytes())
    return out


def stamp_to_ns(stamp) -> int:
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def set_time(time_msg, t_ns: int) -> None:
    """Write t_ns [ns] into a builtin_interfaces/Time."""
    time_msg.sec, time_msg.nanosec = divmod(int(t_ns), 1_000_000_000)


def array(msg, field: str, length: int, allow_empty: bool = False) -> np.ndarray | None:
    """msg.field as float64 (length,), checked for length and finiteness."""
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


def state_to_msg(msg, state: RodState, grid: Grid, step: int, t_ns: int, energy: float = float("nan"),
                 frame_id: str = "base"):
    set_time(msg.header.stamp, t_ns)
    msg.header.frame_id = frame_id
    msg.step = int(step)
    msg.s = f64(grid.s_nodes)
    msg.s_theta = f64(grid.s_elements)
    msg.p_y, msg.p_z = f64(state.p[:, 0]), f64(state.p[:, 1])
    msg.v_y, msg.v_z = f64(state.v[:, 0]), f64(state.v[:, 1])
    msg.theta = f64(state.theta)
    msg.omega = f64(state.omega)
    msg.energy = float(energy)
    return msg


def msg_to_state(msg, n_nodes: int | None = None, s_expected: np.ndarray | None = None) -> RodState:
    """RodState message -> core state; checks N and, if given, the arc-length grid."""
    n = len(msg.s) if n_nodes is None else n_nodes
    if n < 3:
        raise InputError(f"RodState.s: {n} nodes, need at least 3")
    s = array(msg, "s", n)
    if s_expected is not None and np.max(np.abs(s - s_expected)) > 1e-9 * max(1.0, s_expected[-1]):
        raise InputError(f"RodState.s: grid [{s[0]:.6g} .. {s[-1]:.6g}] with N = {n} differs from this node's grid "
                         f"[{s_expected[0]:.6g} .. {s_expected[-1]:.6g}]")
    p = np.stack([array(msg, "p_y", n), array(msg, "p_z", n)], axis=1)
    v = np.stack([array(msg, "v_y", n), array(msg, "v_z", n)], axis=1)
    return RodState(p=p, v=v, theta=array(msg, "theta", n - 1), omega=array(msg, "omega", n - 1),
                    t=stamp_to_ns(msg.header.stamp) * 1e-9)
