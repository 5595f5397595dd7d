"""Read a soft_arm bag into numpy arrays (rosbags only: no ROS runtime needed)."""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader

from .typestore import typestore


@dataclass
class BagData:
    path: Path
    counts: dict
    topics: dict                       # topic -> msgtype
    t: np.ndarray = None               # [s] state times (T,)
    s: np.ndarray = None
    p: np.ndarray = None               # (T, N, 2)
    v: np.ndarray = None
    theta: np.ndarray = None           # (T, N-1)
    p_star: np.ndarray = None          # aligned with t
    v_star: np.ndarray = None
    theta_star: np.ndarray = None
    residual: np.ndarray = None
    solve_time: np.ndarray = None
    outer_status: np.ndarray = None
    m_c: np.ndarray = None
    m_c_design: np.ndarray = None
    s_m: np.ndarray = None
    pressures: np.ndarray = None       # (T, n_seg * alpha) or None
    saturated: np.ndarray = None
    alloc_residual: np.ndarray = None
    events: list = field(default_factory=list)
    raw: dict = field(default_factory=dict)   # topic -> list of (timestamp, message)


def _arr(x):
    return np.asarray(x, dtype=float)


def read_bag(path: Path, keep_raw: bool = False) -> BagData:
    ts = typestore()
    path = Path(path)
    by_topic: dict[str, dict[int, object]] = {}
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        data = BagData(path, counts, topics)
        for conn, stamp, raw in reader.messages():
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if keep_raw:
                data.raw.setdefault(conn.topic, []).append((stamp, raw))
            if conn.topic == "/soft_arm/events":
                data.events.append((stamp, msg.level, msg.source, msg.code, msg.text))
            elif conn.topic.startswith("/soft_arm/") and hasattr(msg, "step"):
                by_topic.setdefault(conn.topic, {})[int(msg.step)] = msg
    states = by_topic.get("/soft_arm/state", {})
    if not states:
        return data
    steps = sorted(states)
    st = [states[k] for k in steps]
    data.t = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in st])
    data.s = _arr(st[0].s)
    data.p = np.array([np.stack([_arr(m.p_y), _arr(m.p_z)], axis=1) for m in st])
    data.v = np.array([np.stack([_arr(m.v_y), _arr(m.v_z)], axis=1) for m in st])
    data.theta = np.array([_arr(m.theta) for m in st])
    tg = by_topic.get("/soft_arm/target", {})
    if all(k in tg for k in steps):
        data.p_star = np.array([np.stack([_arr(tg[k].p_y), _arr(tg[k].p_z)], axis=1) for k in steps])
        data.v_star = np.array([np.stack([_arr(tg[k].v_y), _arr(tg[k].v_z)], axis=1) for k in steps])
    oc = by_topic.get("/soft_arm/outer_command", {})
    ks = [k for k in steps if k in oc]
    if ks:
        data.theta_star = np.array([_arr(oc[k].theta_star) for k in ks])
        data.residual = np.array([oc[k].residual for k in ks])
        data.solve_time = np.array([oc[k].solve_time for k in ks])
        data.outer_status = np.array([oc[k].status for k in ks])
    ac = by_topic.get("/soft_arm/actuation", {})
    ka = [k for k in steps if k in ac]
    if ka:
        data.m_c = np.array([_arr(ac[k].m_c) for k in ka])
        data.m_c_design = np.array([_arr(ac[k].m_c_design) for k in ka])
        data.s_m = _arr(ac[ka[0]].s_m)
        if ac[ka[0]].n_segments:
            data.pressures = np.array([_arr(ac[k].pressures) for k in ka])
            data.saturated = np.array([np.frombuffer(bytes(ac[k].saturated), dtype=np.uint8) for k in ka])
            data.alloc_residual = np.array([ac[k].allocation_residual_rel for k in ka])
    return data


def node_weights(s: np.ndarray) -> np.ndarray:
    ds = np.diff(s)
    w = np.zeros_like(s)
    w[:-1] += 0.5 * ds
    w[1:] += 0.5 * ds
    return w


def l2(w, x):
    """||x(., t)||_L2 over s for (T, N, 2) node fields."""
    return np.sqrt(np.einsum("n,tnk->t", w, x**2))
