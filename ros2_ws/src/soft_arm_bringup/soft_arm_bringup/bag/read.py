"""Read a soft_arm bag into numpy arrays (rosbags only: no ROS runtime needed).

Messages are converted by soft_arm_common.convert, as the nodes convert them; a message that
fails its checks (another grid, NaN, ...) is set aside with the reason, never raised.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from rosbags.rosbag2 import Reader
from soft_arm_common import names
from soft_arm_common.convert import InputError, array, command_fields, stamp_to_ns, state_fields, target_fields
from soft_arm_sim.grid import Grid

from .errors import BagNotFoundError
from .typestore import typestore

STATE, TARGET, COMMAND, ACTUATION, EVENTS = (names.resolved(t) for t in (
    names.STATE, names.TARGET, names.OUTER_COMMAND, names.ACTUATION, names.EVENTS))


@dataclass
class BagData:
    path: Path
    counts: dict
    topics: dict                       # topic -> msgtype
    t: np.ndarray = None               # [s] state times (T,)
    s: np.ndarray = None               # [m] node grid (N,)
    p: np.ndarray = None               # [m] (T, N, 2)
    v: np.ndarray = None               # [m/s] (T, N, 2)
    theta: np.ndarray = None           # [rad] (T, N-1)
    p_star: np.ndarray = None          # aligned with t
    v_star: np.ndarray = None
    theta_star: np.ndarray = None      # [rad] (T', N-1) for the states that have a command
    residual_rel: np.ndarray = None    # [-] outer-loop design-equation residual
    solve_time: np.ndarray = None      # [s]
    outer_status: np.ndarray = None
    m_c: np.ndarray = None             # [N m] realised (T'', N-1)
    m_c_design: np.ndarray = None
    s_m: np.ndarray = None             # [m] hinges (N-1,)
    pressures: np.ndarray = None       # [Pa] (T'', n_seg * alpha) or None
    saturated: np.ndarray = None
    alloc_residual_rel: np.ndarray = None
    events: list = field(default_factory=list)
    set_aside: list = field(default_factory=list)   # (topic, stamp [ns], reason) of messages not used
    raw: dict = field(default_factory=dict)         # topic -> list of (timestamp, CDR bytes) if kept

    @property
    def weights(self) -> np.ndarray:
        """[m] (N,) node weights of the L2 norm over s (the grid's own)."""
        return Grid(float(self.s[-1]), len(self.s)).node_weights


def read_bag(path: Path, keep_raw: bool = False) -> BagData:
    ts = typestore()
    path = Path(path)
    if not (path / "metadata.yaml").is_file():
        raise BagNotFoundError(f"{path}: not a rosbag2 bag (no metadata.yaml); after a hard kill, "
                               f"`soft_arm_bag recover {path}` rebuilds one")
    by_topic: dict[str, dict[int, object]] = {}
    with Reader(path) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        data = BagData(path, counts, topics)
        for conn, stamp, raw in reader.messages():
            msg = ts.deserialize_cdr(raw, conn.msgtype)
            if keep_raw:
                data.raw.setdefault(conn.topic, []).append((stamp, raw))
            if conn.topic == EVENTS:
                data.events.append((stamp, msg.level, msg.source, msg.code, msg.text))
            elif conn.topic in (STATE, TARGET, COMMAND, ACTUATION):
                by_topic.setdefault(conn.topic, {})[int(msg.step)] = msg
    states = by_topic.get(STATE, {})
    if not states:
        return data
    steps = sorted(states)
    n = len(states[steps[0]].s)
    fields = {}
    for k in steps:
        try:
            fields[k] = state_fields(states[k], n)
        except InputError as e:
            data.set_aside.append((STATE, stamp_to_ns(states[k].header.stamp), str(e)))
    steps = sorted(fields)
    if not steps:
        return data
    data.t = np.array([stamp_to_ns(states[k].header.stamp) * 1e-9 for k in steps])
    data.s = np.asarray(states[steps[0]].s, dtype=float)
    data.p = np.array([fields[k][0] for k in steps])
    data.v = np.array([fields[k][1] for k in steps])
    data.theta = np.array([fields[k][2] for k in steps])
    tg = _converted(data, by_topic.get(TARGET, {}), TARGET, lambda m: target_fields(m, n))
    if all(k in tg for k in steps):
        data.p_star = np.array([tg[k][0] for k in steps])
        data.v_star = np.array([tg[k][1] for k in steps])
    oc_msgs = by_topic.get(COMMAND, {})
    oc = _converted(data, oc_msgs, COMMAND, lambda m: command_fields(m, n)[0])
    ks = [k for k in steps if k in oc]
    if ks:
        data.theta_star = np.array([oc[k] for k in ks])
        data.residual_rel = np.array([oc_msgs[k].residual_rel for k in ks])
        data.solve_time = np.array([oc_msgs[k].solve_time for k in ks])
        data.outer_status = np.array([oc_msgs[k].status for k in ks])
    ac_msgs = by_topic.get(ACTUATION, {})
    ac = _converted(data, ac_msgs, ACTUATION, lambda m: (array(m, "m_c", n - 1), array(m, "m_c_design", n - 1)))
    ka = [k for k in steps if k in ac]
    if ka:
        data.m_c = np.array([ac[k][0] for k in ka])
        data.m_c_design = np.array([ac[k][1] for k in ka])
        data.s_m = np.asarray(ac_msgs[ka[0]].s_m, dtype=float)
        if ac_msgs[ka[0]].n_segments:
            data.pressures = np.array([np.asarray(ac_msgs[k].pressures, dtype=float) for k in ka])
            data.saturated = np.array([np.frombuffer(bytes(ac_msgs[k].saturated), dtype=np.uint8) for k in ka])
            data.alloc_residual_rel = np.array([ac_msgs[k].allocation_residual_rel for k in ka])
    return data


def _converted(data: BagData, msgs: dict, topic: str, convert) -> dict:
    """{step: convert(msg)} for the messages that pass the checks; the others are set aside."""
    out = {}
    for k, m in msgs.items():
        try:
            out[k] = convert(m)
        except InputError as e:
            data.set_aside.append((topic, stamp_to_ns(m.header.stamp), str(e)))
    return out
