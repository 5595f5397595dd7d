"""A stranger on a run's domain (tests/test_strangers.py): a process that is not part of the graph.

    python tests/stranger.py MODE SECONDS

MODE:
  blob         publishes probe_msgs/Blob (a package only this process has) on /soft_arm/probe, 100 Hz
  flood        once the controllers subscribe, floods valid RodStates on the paper rod's grid, stamped
               0, 1 and 2 control periods ahead, for SECONDS (the start-up flood of Step 15 item 2)
  actuation    answers every state of the simulator with an Actuation of its own, before the inner loop
  image        publishes 1 MB sensor_msgs/Image on /soft_arm/camera, 20 Hz
  many         publishes std_msgs/String on 30 topics /soft_arm/probe_00 ... _29, 10 Hz each
  flood_mid    as flood, but 3 s after the controllers subscribe (mid-run)
  walk         publishes SimEvents on /soft_arm/events, each stamped 9.9 s after the one before, 20 Hz
Runs until SECONDS have passed (flood: SECONDS of flood, then it waits for SIGTERM). Prints
"published N" at the end.
"""
from __future__ import annotations

import signal
import sys
import time

import rclpy
from rclpy.qos import QoSProfile, ReliabilityPolicy

QOS = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE)


def main(mode: str, seconds: float) -> int:
    rclpy.init()
    node = rclpy.create_node("stranger")
    published = [0]
    stop = [False]
    signal.signal(signal.SIGTERM, lambda *_: stop.__setitem__(0, True))
    end = time.monotonic() + seconds
    if mode == "blob":
        from probe_msgs.msg import Blob
        pub = node.create_publisher(Blob, "/soft_arm/probe", QOS)

        def tick():
            pub.publish(Blob(seq=published[0], data=bytes(64)))
            published[0] += 1
        node.create_timer(0.01, tick)
    elif mode == "image":
        from sensor_msgs.msg import Image
        pub = node.create_publisher(Image, "/soft_arm/camera", QOS)
        img = Image(height=512, width=512, encoding="rgba8", step=2048, data=bytes(512 * 2048))

        def tick():
            pub.publish(img)
            published[0] += 1
        node.create_timer(0.05, tick)
    elif mode == "walk":
        from soft_arm_msgs.msg import SimEvent
        pub = node.create_publisher(SimEvent, "/soft_arm/events", QOS)

        def tick():
            published[0] += 1
            ev = SimEvent(level=0, source="stranger", code="walk", text=f"{published[0]}")
            ev.header.stamp.sec, ev.header.stamp.nanosec = divmod(published[0] * 9_900_000_000, 10**9)
            pub.publish(ev)
        node.create_timer(0.05, tick)
    elif mode == "many":
        from std_msgs.msg import String
        pubs = [node.create_publisher(String, f"/soft_arm/probe_{i:02d}", QOS) for i in range(30)]

        def tick():
            for p in pubs:
                p.publish(String(data="x" * 100))
                published[0] += 1
        node.create_timer(0.1, tick)
    elif mode in ("flood", "flood_mid"):
        from soft_arm_bringup.launch_graph import resolve
        from soft_arm_bringup.scenario import load_scenario
        from soft_arm_common.convert import state_to_msg
        from soft_arm_msgs.msg import RodState as RodStateMsg
        from soft_arm_sim.stepper import Simulator

        sc = load_scenario(resolve("paper_damped"), {})
        sim = Simulator.from_scenario(sc)   # the run's own grid and initial state: valid states
        dt_ns = round(sc.sim.control_period * 1e9)
        state = sim.state
        pub = node.create_publisher(RodStateMsg, "/soft_arm/state", QOS)
        flood_end = [None]
        delay = 3.0 if mode == "flood_mid" else 0.0

        def tick():
            if flood_end[0] is None:
                if node.count_subscribers("/soft_arm/state") < 2:   # the controllers are not up yet
                    return
                flood_end[0] = time.monotonic() + seconds + delay
            if time.monotonic() > flood_end[0] or time.monotonic() < flood_end[0] - seconds:
                return
            for k in (0, 1, 2):
                pub.publish(state_to_msg(RodStateMsg(), state, sim.rod.grid, k, k * dt_ns))
                published[0] += 1
        node.create_timer(0.002, tick)
        end = float("inf")
    elif mode == "actuation":
        from soft_arm_msgs.msg import Actuation
        from soft_arm_msgs.msg import RodState as RodStateMsg
        pub = node.create_publisher(Actuation, "/soft_arm/actuation", QOS)

        def answer(msg):
            out = Actuation(step=msg.step, m_c=[0.02] * (len(msg.s) - 1))
            out.header = msg.header
            pub.publish(out)
            published[0] += 1
        node.create_subscription(RodStateMsg, "/soft_arm/state", answer, QOS)
        end = float("inf")
    else:
        raise SystemExit(f"stranger: unknown mode {mode!r}")
    while not stop[0] and time.monotonic() < end:
        rclpy.spin_once(node, timeout_sec=0.01)
    print(f"published {published[0]}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1], float(sys.argv[2])))
