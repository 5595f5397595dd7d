"""Replay a soft_arm bag.

    replay BAG [--rate R] [--topics T ...] [--no-clock]       republish over DDS with the original timing
    replay BAG --regression                                    feed the recorded states and targets to the
                                                               controller cores; check their outputs equal
                                                               the recorded ones (no DDS)

Republishing sends the recorded CDR bytes unchanged, paced by the bag timestamps (sim time)
divided by the rate factor, and /clock with them (taken from the bag, or synthesised).
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import yaml
from rosbags.rosbag2 import Reader


def graph_params_of(bag: Path) -> dict:
    meta = yaml.safe_load((Path(bag) / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    text = (meta.get("custom_data") or {}).get("soft_arm.graph_params")
    if not text:
        raise SystemExit(f"replay: {bag} holds no soft_arm.graph_params (recorded without the launcher)")
    return yaml.safe_load(text)


def regression(bag: Path, tol: float = 0.0) -> dict:
    """Recompute every outer command and actuation from the recorded inputs; max |difference| per field."""
    from soft_arm_control.allocation import Allocator, allocate, geometry_from_section
    from soft_arm_control.controller import OuterStage
    from soft_arm_control.inner_loop import InnerLoop
    from soft_arm_control.setup_from_scenario import controller_settings
    from soft_arm_control.targets import TargetSample
    from soft_arm_sim.config import rod_from_dict
    from soft_arm_sim.rod import RodState

    from .bag.typestore import typestore

    params = graph_params_of(bag)
    outer_p = params["soft_arm_outer_loop"]["ros__parameters"]
    inner_p = params["soft_arm_inner_loop"]["ros__parameters"]
    rod = rod_from_dict(outer_p["rod"])
    dt = outer_p["control_period"]
    st = controller_settings({**outer_p["controller"], **inner_p["controller"]})
    stage = OuterStage(rod, dt, st.outer, st.filter, st.solver, st.baseline_max_nfev)
    inner = InnerLoop(rod, st.inner, dt, st.midpoint)
    alloc_p = dict(inner_p.get("allocation", {}))
    allocator = None
    if alloc_p.pop("enabled", False):
        if list(alloc_p.get("boundaries", [])) == [-1.0]:
            alloc_p.pop("boundaries")
        allocator = Allocator(geometry_from_section(alloc_p, rod.length), inner.grid)
    ts = typestore()
    msgs: dict[str, dict[int, object]] = {}
    with Reader(bag) as reader:
        for conn, _, raw in reader.messages():
            if conn.topic in ("/soft_arm/state", "/soft_arm/target", "/soft_arm/outer_command",
                              "/soft_arm/actuation"):
                m = ts.deserialize_cdr(raw, conn.msgtype)
                msgs.setdefault(conn.topic, {})[int(m.step)] = m
    worst = {"theta_star": 0.0, "theta_star_t": 0.0, "theta_star_tt": 0.0, "k_v": 0.0, "m_c_design": 0.0,
             "m_c": 0.0, "pressures": 0.0}
    steps = sorted(set(msgs["/soft_arm/state"]) & set(msgs["/soft_arm/outer_command"]))

    def a(x):
        return np.asarray(x, dtype=float)
    for k in steps:
        s, tg = msgs["/soft_arm/state"][k], msgs["/soft_arm/target"][k]
        state = RodState(np.stack([a(s.p_y), a(s.p_z)], 1), np.stack([a(s.v_y), a(s.v_z)], 1), a(s.theta), a(s.omega))
        target = TargetSample(np.stack([a(tg.p_y), a(tg.p_z)], 1), np.stack([a(tg.v_y), a(tg.v_z)], 1),
                              np.stack([a(tg.a_y), a(tg.a_z)], 1))
        cmd = stage.step(state, target)
        rec = msgs["/soft_arm/outer_command"][k]
        for f, mine in (("theta_star", cmd.theta_star), ("theta_star_t", cmd.theta_star_t),
                        ("theta_star_tt", cmd.theta_star_tt)):
            worst[f] = max(worst[f], float(np.abs(mine - a(getattr(rec, f))).max()))
        k_v_rec = np.stack([a(rec.k_v_y), a(rec.k_v_z)], 1)
        worst["k_v"] = max(worst["k_v"], float(np.abs(cmd.result.k_v - k_v_rec).max()))
        if k in msgs.get("/soft_arm/actuation", {}):
            act = msgs["/soft_arm/actuation"][k]
            m_c = inner.m_c(state.p, state.theta, state.omega, cmd.theta_star, cmd.theta_star_t, cmd.theta_star_tt,
                            v=state.v)
            worst["m_c_design"] = max(worst["m_c_design"], float(np.abs(m_c - a(act.m_c_design)).max()))
            real = m_c
            if allocator is not None:
                al = allocate(allocator, m_c)
                real = al.m_c
                dp = float(np.abs(al.pressures.ravel() - a(act.pressures)).max())
                worst["pressures"] = max(worst["pressures"], dp)
            worst["m_c"] = max(worst["m_c"], float(np.abs(real - a(act.m_c)).max()))
    return {"steps": len(steps), "max_abs_difference": worst, "passed": all(v <= tol for v in worst.values())}


def republish(bag: Path, rate: float, topics: list[str] | None, clock: bool, wait_subscribers: int = 0) -> dict:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    from .recorder_node import _type_class

    rclpy.init()
    node = rclpy.create_node("soft_arm_replay")
    pubs, sent = {}, {}
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics or c.topic == "/clock"]
        has_clock = any(c.topic == "/clock" for c in conns)
        for c in conns:
            if c.topic == "/clock" and not clock:
                continue
            pubs[c.topic] = node.create_publisher(_type_class(c.msgtype), c.topic, reliable)
            sent[c.topic] = 0
        clock_pub = None
        if clock and not has_clock:
            clock_pub = node.create_publisher(Clock, "/clock", reliable)
        # Discovery: give subscribers the chance to match before the first message goes out.
        end = time.monotonic() + 10.0
        every = list(pubs.values()) + ([clock_pub] if clock_pub else [])
        while wait_subscribers and time.monotonic() < end and any(
                p.get_subscription_count() < wait_subscribers for p in every):
            time.sleep(0.02)
        time.sleep(0.2)
        wall0, t0 = time.monotonic(), None
        for conn, stamp, raw in reader.messages(connections=conns):
            if conn.topic not in pubs:
                continue
            t0 = stamp if t0 is None else t0
            delay = (stamp - t0) * 1e-9 / rate - (time.monotonic() - wall0)
            if delay > 0:
                time.sleep(delay)
            if clock_pub is not None:
                c = Clock()
                c.clock.sec, c.clock.nanosec = divmod(stamp, 10**9)
                clock_pub.publish(c)
            pubs[conn.topic].publish(bytes(raw))
            sent[conn.topic] += 1
    # Reliable subscribers get the last messages before the publishers go away.
    from rclpy.duration import Duration
    for p in list(pubs.values()) + ([clock_pub] if clock_pub else []):
        p.wait_for_all_acked(Duration(seconds=2.0))
    node.destroy_node()
    rclpy.shutdown()
    return sent


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="replay", description="replay a soft_arm bag")
    ap.add_argument("bag", type=Path)
    ap.add_argument("--rate", type=float, default=1.0, help="playback speed factor")
    ap.add_argument("--topics", nargs="*", help="only these topics (default: all)")
    ap.add_argument("--no-clock", action="store_true", help="do not publish /clock")
    ap.add_argument("--regression", action="store_true")
    ap.add_argument("--wait-for-subscribers", type=int, default=0, metavar="N",
                    help="wait (up to 10 s) until every topic has N subscribers before starting")
    args = ap.parse_args(argv)
    if args.rate <= 0:
        ap.error(f"--rate {args.rate}: must be > 0")
    if args.regression:
        r = regression(args.bag)
        for k, v in r["max_abs_difference"].items():
            print(f"  {k:<14} max |recomputed - recorded| = {v:.3e}")
        print(f"regression over {r['steps']} steps: {'PASSED (bitwise equal)' if r['passed'] else 'FAILED'}")
        return 0 if r["passed"] else 1
    sent = republish(args.bag, args.rate, args.topics, not args.no_clock, args.wait_for_subscribers)
    print(f"replayed {sum(sent.values())} messages: {sent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
