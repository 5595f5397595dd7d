"""Live view: the run served over the Foxglove WebSocket protocol (foxglove-sdk), so that Foxglove
connects to ws://<host>:<port> with no ROS on the viewer's side. Started by `launch_graph --live`.

  sub state, target, actuation                 the graph's own topics
  ws  /live/scene    foxglove.SceneUpdate     entities "rod" (blue) and "target" (black), frame base
  ws  /live/metrics  JSON                     t [s], step, p_err = ||p~||_L2 [m^1.5], tip_y/tip_z
                                              [m], m_c [N m], pressures [Pa] (plottable fields)
Parameters (LIVE): host, port, every (serve every k-th step). Layout: docs/foxglove_layout.json.
"""
from __future__ import annotations

import sys

import foxglove
import numpy as np
from foxglove.channels import SceneUpdateChannel
from foxglove.messages import Color, LinePrimitive, LinePrimitiveLineType, Point3, SceneEntity, SceneUpdate, Timestamp
from rclpy.node import Node
from soft_arm_common import names
from soft_arm_common.convert import InputError, actuation_fields, stamp_to_ns, state_fields, target_fields
from soft_arm_common.node import declare_section, read_section
from soft_arm_common.qos import RELIABLE
from soft_arm_common.spin import run_node
from soft_arm_control.metrics import l2
from soft_arm_model.grid import Grid
from soft_arm_msgs.msg import Actuation, RodState, Target

from .graph import LIVE, LIVE_NODE

ROD_RGBA, TARGET_RGBA = (0.1, 0.3, 0.9, 1.0), (0.0, 0.0, 0.0, 0.8)   # as soft_arm_common.markers


def line(entity_id: str, p: np.ndarray, rgba, width: float, stamp_ns: int) -> SceneEntity:
    """A SceneEntity with one line strip through p (N, 2) [m] in the (y, z) plane of frame base."""
    sec, nsec = divmod(stamp_ns, 10**9)
    return SceneEntity(timestamp=Timestamp(sec=sec, nsec=nsec), frame_id="base", id=entity_id,
                       lines=[LinePrimitive(type=LinePrimitiveLineType.LineStrip, thickness=width,
                                            scale_invariant=False, color=Color(r=rgba[0], g=rgba[1], b=rgba[2],
                                                                              a=rgba[3]),
                                            points=[Point3(x=0.0, y=float(a), z=float(b)) for a, b in p])])


class LiveViewNode(Node):
    def __init__(self, **kwargs):
        kwargs.setdefault("namespace", names.NAMESPACE)
        super().__init__(names.LIVE_VIEW, **kwargs)
        declare_section(self, LIVE)
        p = LIVE.check(read_section(self, LIVE))
        self.every = int(p["every"])
        self.server = foxglove.start_server(name="soft_arm", host=p["host"], port=int(p["port"]))
        self.scene = SceneUpdateChannel("/live/scene")
        self.metrics = foxglove.Channel("/live/metrics", schema={"type": "object"}, message_encoding="json")
        self.targets: dict[int, np.ndarray] = {}
        self.p_err: dict[int, float] = {}
        self.tip = (float("nan"), float("nan"))   # [m] of the newest state
        self._weights = (None, None)                # (grid (N, l), its node weights)
        inputs = {names.STATE: (RodState, self._on_state), names.TARGET: (Target, self._on_target),
                  names.ACTUATION: (Actuation, self._on_actuation)}
        for topic in LIVE_NODE.subscribes:   # what the sim's start condition counts (graph.wait_for)
            msg_type, on = inputs[topic]
            self.create_subscription(msg_type, topic, on, RELIABLE)
        self.get_logger().info(f"serving the run on ws://{p['host']}:{self.server.port} (Foxglove WebSocket)")

    def _on_target(self, msg):
        try:
            self.targets[int(msg.step)] = target_fields(msg, len(msg.s))[0]
        except InputError:
            return
        for k in [k for k in self.targets if k < int(msg.step) - 50]:
            del self.targets[k]

    def _on_state(self, msg):
        k, t_ns = int(msg.step), stamp_to_ns(msg.header.stamp)
        if k % self.every:
            return
        try:
            p = state_fields(msg, len(msg.s))[0]
        except InputError:
            return
        entities = [line("rod", p, ROD_RGBA, 0.01, t_ns)]
        target = self.targets.get(k)
        if target is not None and target.shape == p.shape:
            entities.append(line("target", target, TARGET_RGBA, 0.005, t_ns))
            self.p_err[k] = float(l2(self.weights(len(msg.s), float(msg.s[-1])), (p - target)[None])[0])
        self.scene.log(SceneUpdate(entities=entities), log_time=t_ns)
        self.tip = (float(p[-1, 0]), float(p[-1, 1]))

    def weights(self, n: int, length: float) -> np.ndarray:
        """[m] (N,) node weights of the L2 norm for the grid the states carry (built once)."""
        if self._weights[0] != (n, length):
            self._weights = ((n, length), Grid(length, n).node_weights)
        return self._weights[1]

    def _on_actuation(self, msg):
        k, t_ns = int(msg.step), stamp_to_ns(msg.header.stamp)
        if k % self.every or k not in self.p_err:
            return
        try:
            m_c, _ = actuation_fields(msg, len(msg.m_c) + 1)
        except InputError:
            return
        self.metrics.log({"t": t_ns * 1e-9, "step": k, "p_err": self.p_err.pop(k), "tip_y": self.tip[0],
                          "tip_z": self.tip[1],
                          "m_c": [float(x) for x in m_c], "pressures": [float(x) for x in msg.pressures]},
                         log_time=t_ns)

    def close(self) -> None:
        self.server.stop()


def main(argv=None):
    return run_node(LiveViewNode, argv)


if __name__ == "__main__":
    sys.exit(main())
