"""Read a soft_arm bag into numpy arrays (rosbags only: no ROS runtime needed).

Messages are converted by soft_arm_common.convert, as the nodes convert them, on the run's own
grid (from the graph's parameters in the bag); a message that fails its checks (another grid,
NaN, a second one for a step, undecodable CDR) is set aside with the reason, never raised.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from soft_arm_common import names
from soft_arm_common.convert import (
    InputError,
    array,
    check_grid,
    command_fields,
    mocap_fields,
    stamp_to_ns,
    state_fields,
    target_fields,
)
from soft_arm_model.grid import Grid

from .errors import NotRecordedByLauncherError, open_bag, require_bag
from .typestore import typestore_of

STATE, TARGET, COMMAND, ACTUATION, EVENTS = (names.resolved(t) for t in (
    names.STATE, names.TARGET, names.OUTER_COMMAND, names.ACTUATION, names.EVENTS))
MOCAP, STATE_ESTIMATE = names.resolved(names.MOCAP), names.resolved(names.STATE_ESTIMATE)   # Step 18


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
    est_p: np.ndarray = None           # [m] (T, N, 2) the estimator's, aligned with t (all steps have one)
    est_theta: np.ndarray = None       # [rad] (T, N-1)
    est_tip_std: np.ndarray = None     # [m] (T,)
    mocap_t: np.ndarray = None         # [s] (S,) when each marker sample was taken
    mocap_s: np.ndarray = None         # [m] (K,) the markers' arc lengths
    mocap_p: np.ndarray = None         # [m] (S, K, 2) measured, NaN where not visible
    events: list = field(default_factory=list)
    set_aside: list = field(default_factory=list)   # (topic, stamp [ns], reason) of messages not used
    raw: dict = field(default_factory=dict)         # topic -> list of (timestamp, CDR bytes) if kept

    @property
    def weights(self) -> np.ndarray:
        """[m] (N,) node weights of the L2 norm over s (the grid's own)."""
        return Grid(float(self.s[-1]), len(self.s)).node_weights


CHECKS = {  # topic -> the conversion a node applies to it, for a grid of n nodes (raises InputError)
    STATE: lambda m, n, s: (check_grid(m, s), state_fields(m, n))[1],
    TARGET: lambda m, n, s: (check_grid(m, s), target_fields(m, n))[1],
    COMMAND: lambda m, n, s: (check_grid(m, s), command_fields(m, n)[0])[1],
    ACTUATION: lambda m, n, s: (array(m, "m_c", n - 1), array(m, "m_c_design", n - 1)),
}


def graph_params_of(bag: Path) -> dict:
    """The graph's parameter file the recorder stored in the bag (custom_data soft_arm.graph_params)."""
    import yaml

    require_bag(bag)
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    text = (meta.get("custom_data") or {}).get("soft_arm.graph_params")
    if not text:
        raise NotRecordedByLauncherError(f"{bag} holds no soft_arm.graph_params (recorded without the launcher)")
    return yaml.safe_load(text)


def graph_grid(path: Path, states: list) -> Grid:
    """The run's own grid: rod.n_nodes and rod.length of the simulator's parameters in the bag
    (graph_params_of), else the grid most of the states carry."""
    from ..graph import node_parameters

    try:
        rod = node_parameters(graph_params_of(path), names.SIM)["rod"]
        return Grid(float(rod["length"]), int(rod["n_nodes"]))
    except (NotRecordedByLauncherError, KeyError):
        pass
    sizes = [(len(m.s), float(m.s[-1])) for m in states if len(m.s) >= 3]
    if not sizes:
        return Grid(1.0, 3)
    n, length = max(set(sizes), key=sizes.count)
    return Grid(length, n)


def graph_messages(path: Path, messages: dict, data: BagData | None = None) -> tuple[Grid, dict]:
    """(the run's grid, {topic: {step: (msg, converted)}}) of messages {topic: [msg, ...]} in bag
    order: per step the first message that passes its node's checks on the run's grid. The others
    (a stranger's of another size, NaN, a second one for the same step) go to data.set_aside."""
    grid = graph_grid(path, messages.get(STATE, []))
    n = grid.n_nodes
    out: dict = {}
    for topic, convert in CHECKS.items():
        mine = out.setdefault(topic, {})
        for m in messages.get(topic, []):
            k = int(m.step)
            try:
                converted = convert(m, n, grid.s_nodes)
                if k in mine:
                    raise InputError(f"a second {topic} message for step {k} (the first one is used)")
            except InputError as e:
                if data is not None:
                    data.set_aside.append((topic, stamp_to_ns(m.header.stamp), str(e)))
                continue
            mine[k] = (m, converted)
    return grid, out


def read_messages(reader, ts, data: BagData | None = None, keep_raw: bool = False) -> dict:
    """{topic: [msg, ...]} of the graph's four data topics (events go to data.events)."""
    msgs: dict = {}
    for conn, stamp, raw in reader.messages():
        if keep_raw and data is not None:
            data.raw.setdefault(conn.topic, []).append((stamp, raw))
        if conn.topic not in (STATE, TARGET, COMMAND, ACTUATION, EVENTS, MOCAP, STATE_ESTIMATE):
            continue
        try:
            msg = ts.deserialize_cdr(raw, conn.msgtype)
        except Exception as e:  # noqa: BLE001 (rosbags raises several kinds on bad CDR)
            if data is not None:
                data.set_aside.append((conn.topic, stamp, f"undecodable {conn.msgtype}: {e}"))
            continue
        if conn.topic == EVENTS:
            if data is not None:
                data.events.append((stamp, msg.level, msg.source, msg.code, msg.text))
        else:
            msgs.setdefault(conn.topic, []).append(msg)
    return msgs


def _estimation_messages(messages: dict, grid: Grid, data: BagData):
    """({step: (StateEstimate, its state's fields)}, [(t [s], s (K,), p (K, 2))] of the markers in
    sample order) of a run with the sensor model and the estimator (Step 18), checked as the
    nodes check them; the others go to data.set_aside."""
    n, estimates, markers = grid.n_nodes, {}, {}
    for m in messages.get(STATE_ESTIMATE, []):
        try:
            check_grid(m.state, grid.s_nodes)
            k = int(m.state.step)
            if k in estimates:
                raise InputError(f"a second {STATE_ESTIMATE} message for step {k} (the first one is used)")
            estimates[k] = (m, state_fields(m.state, n))
        except InputError as e:
            data.set_aside.append((STATE_ESTIMATE, stamp_to_ns(m.state.header.stamp), str(e)))
    for m in messages.get(MOCAP, []):
        try:
            s, p, _, _, _ = mocap_fields(m)
            if markers and (s.shape != next(iter(markers.values()))[1].shape or int(m.sample) in markers):
                raise InputError(f"{MOCAP}: sample {int(m.sample)} again, or other markers than the first sample's")
            markers[int(m.sample)] = (stamp_to_ns(m.header.stamp) * 1e-9, s, p)
        except InputError as e:
            data.set_aside.append((MOCAP, stamp_to_ns(m.header.stamp), str(e)))
    return estimates, [markers[i] for i in sorted(markers)]


def read_bag(path: Path, keep_raw: bool = False) -> BagData:
    path = Path(path)
    with open_bag(path) as reader:
        ts = typestore_of(reader.connections)
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        data = BagData(path, counts, topics)
        raw_msgs = read_messages(reader, ts, data, keep_raw)
    grid, msgs = graph_messages(path, raw_msgs, data)
    estimates, markers = _estimation_messages(raw_msgs, grid, data)
    states = msgs[STATE]
    steps = sorted(states)
    if not steps:
        return data
    data.t = np.array([stamp_to_ns(states[k][0].header.stamp) * 1e-9 for k in steps])
    data.s = grid.s_nodes.copy()
    data.p = np.array([states[k][1][0] for k in steps])
    data.v = np.array([states[k][1][1] for k in steps])
    data.theta = np.array([states[k][1][2] for k in steps])
    tg = msgs[TARGET]
    if all(k in tg for k in steps):
        data.p_star = np.array([tg[k][1][0] for k in steps])
        data.v_star = np.array([tg[k][1][1] for k in steps])
    oc = msgs[COMMAND]
    ks = [k for k in steps if k in oc]
    if ks:
        data.theta_star = np.array([oc[k][1] for k in ks])
        data.residual_rel = np.array([oc[k][0].residual_rel for k in ks])
        data.solve_time = np.array([oc[k][0].solve_time for k in ks])
        data.outer_status = np.array([oc[k][0].status for k in ks])
    if estimates and all(k in estimates for k in steps):
        data.est_p = np.array([estimates[k][1][0] for k in steps])
        data.est_theta = np.array([estimates[k][1][2] for k in steps])
        data.est_tip_std = np.array([estimates[k][0].tip_std for k in steps])
    if markers:
        data.mocap_t = np.array([t for t, _, _ in markers])
        data.mocap_s = markers[0][1]
        data.mocap_p = np.array([p for _, _, p in markers])
    ac = msgs[ACTUATION]
    ka = [k for k in steps if k in ac]
    if ka:
        data.m_c = np.array([ac[k][1][0] for k in ka])
        data.m_c_design = np.array([ac[k][1][1] for k in ka])
        first = ac[ka[0]][0]
        data.s_m = np.asarray(first.s_m, dtype=float)
        if first.n_segments:
            same = [k for k in ka if len(ac[k][0].pressures) == len(first.pressures)]
            data.pressures = np.array([np.asarray(ac[k][0].pressures, dtype=float) for k in same])
            data.saturated = np.array([np.frombuffer(bytes(ac[k][0].saturated), dtype=np.uint8) for k in same])
            data.alloc_residual_rel = np.array([ac[k][0].allocation_residual_rel for k in same])
    return data


