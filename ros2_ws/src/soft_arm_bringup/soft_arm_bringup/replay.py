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
import math
import sys
import time
from pathlib import Path

import numpy as np
from soft_arm_common import names

from .bag.errors import BagContentError, BagError, open_bag, require_bag
from .bag.read import graph_params_of

MIN_RATE = 1e-3   # the slowest playback replay takes
FIELDS = ("theta_star", "theta_star_t", "theta_star_tt", "k_v", "n_c_star", "m_c_design", "m_c", "n_c", "pressures")


def regression(bag: Path, tol: float = 0.0) -> dict:
    """Recompute every outer command and actuation from the recorded states and targets with the
    same two stages the nodes run (soft_arm_control.controller); max |difference| per field.
    Run-time parameter changes of the two loops (their `parameter_set` events) are applied as the
    nodes applied them: after the step stamped with the event, before the next one."""
    from soft_arm_common.convert import (
        actuation_fields,
        array,
        command_fields,
        command_k_v,
        command_n_c,
        stamp_to_ns,
        state_fields,
        target_fields,
    )
    from soft_arm_common.schema import PARAMETER_SET, parse_parameter_set
    from soft_arm_control.controller import Controller
    from soft_arm_control.targets import TargetSample
    from soft_arm_model.rod import RodKinematics

    from .bag.read import ACTUATION, COMMAND, STATE, TARGET, BagData, graph_messages, read_messages
    from .bag.typestore import typestore_of
    from .graph import node_parameters

    params = graph_params_of(bag)
    outer_p, inner_p = node_parameters(params, names.OUTER_LOOP), node_parameters(params, names.INNER_LOOP)
    controller = {**outer_p["controller"], **inner_p["controller"]}   # each declares part of physical
    controller["physical"] = {**outer_p["controller"].get("physical", {}),
                              **inner_p["controller"].get("physical", {})}
    ctl = Controller.from_sections(outer_p["rod"], controller, inner_p.get("allocation"), outer_p["control_period"])
    n = ctl.model.n_nodes
    data = BagData(bag, {}, {})
    with open_bag(bag) as reader:
        _, picked = graph_messages(bag, read_messages(reader, typestore_of(reader.connections), data))
    changes = sorted((stamp, source, *parse_parameter_set(text)) for stamp, _, source, code, text in data.events
                     if code == PARAMETER_SET and source in (names.OUTER_LOOP, names.INNER_LOOP))
    applied = []

    def apply_changes(before_ns: int) -> None:
        """Every change stamped before `before_ns` not applied yet, as the node applied it."""
        while changes and changes[0][0] < before_ns:
            _, source, name, value = changes.pop(0)
            node_p = outer_p if source == names.OUTER_LOOP else inner_p
            *path, key = name.split(".")
            d = node_p
            for part in path:
                d = d.setdefault(part, {})
            d[key] = value
            merged = {**outer_p["controller"], **inner_p["controller"]}
            merged["physical"] = {**outer_p["controller"].get("physical", {}),
                                  **inner_p["controller"].get("physical", {})}
            new = Controller.from_sections(outer_p["rod"], merged, inner_p.get("allocation"),
                                           outer_p["control_period"])
            if source == names.OUTER_LOOP:
                ctl.outer.retune(new.settings)
            else:
                ctl.inner = new.inner.keep_learnt(ctl.inner)
            applied.append((source, name, value))
    msgs = {topic: {k: m for k, (m, _) in by_step.items()} for topic, by_step in picked.items()}
    worst = dict.fromkeys(FIELDS, 0.0)

    def gap(name, mine, recorded):
        if mine is None or recorded is None:   # an optional field (n_c): absent on both sides, or a difference
            worst[name] = max(worst[name], 0.0 if mine is recorded else math.inf)
            return
        worst[name] = max(worst[name], float(np.abs(mine - recorded).max()))
    steps = sorted(set(msgs[STATE]) & set(msgs[COMMAND]) & set(msgs[TARGET]))
    for k in steps:
        apply_changes(stamp_to_ns(msgs[STATE][k].header.stamp))
        state = RodKinematics(*state_fields(msgs[STATE][k], n), stamp_to_ns(msgs[STATE][k].header.stamp) * 1e-9)
        cmd = ctl.outer.step(state, TargetSample(*target_fields(msgs[TARGET][k], n)))
        rec = msgs[COMMAND][k]
        for name, recorded in zip(FIELDS[:3], command_fields(rec, n), strict=True):
            gap(name, getattr(cmd, name), recorded)
        gap("k_v", cmd.result.k_v, command_k_v(rec, n))
        gap("n_c_star", cmd.n_c_star, command_n_c(rec, n) if hasattr(rec, "n_c_star") else None)  # older bags: none
        if k in msgs[ACTUATION]:
            act, recorded = ctl.inner.step(state, cmd), msgs[ACTUATION][k]
            gap("m_c_design", act.m_c_design, array(recorded, "m_c_design", n - 1))
            gap("m_c", act.m_c, array(recorded, "m_c", n - 1))
            gap("n_c", act.n_c, actuation_fields(recorded, n)[1])
            if act.allocation is not None:
                gap("pressures", act.allocation.pressures.ravel(), np.asarray(recorded.pressures, dtype=float))
    return {"steps": len(steps), "max_abs_difference": worst, "passed": all(v <= tol for v in worst.values()),
            "changes": applied}


def check_topics(bag: Path, topics: list[str]) -> None:
    """BagContentError naming every topic of `topics` that the bag does not hold."""
    with open_bag(bag) as reader:
        held = sorted({c.topic for c in reader.connections})
    missing = [t for t in topics if t not in held]
    if missing:
        raise BagContentError(f"--topics {' '.join(missing)}: not in {bag}; it holds {' '.join(held)}")


def republish(bag: Path, rate: float, topics: list[str] | None, clock: bool, wait_subscribers: int = 0) -> dict:
    import rclpy
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from rosgraph_msgs.msg import Clock

    reliable = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)

    from soft_arm_common.node import message_class

    rclpy.init()
    node = rclpy.create_node("soft_arm_replay")
    pubs, sent = {}, {}
    with open_bag(bag) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics or c.topic == "/clock"]
        has_clock = any(c.topic == "/clock" for c in conns)
        for c in conns:
            if c.topic == "/clock" and not clock:
                continue
            pubs[c.topic] = node.create_publisher(message_class(c.msgtype), c.topic, reliable)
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
    if not (math.isfinite(args.rate) and args.rate >= MIN_RATE):  # nan included; 1e-300 overflowed a sleep
        ap.error(f"--rate {args.rate}: must be a finite number >= {MIN_RATE:g} (a thousand times slower than "
                 f"recorded)")
    try:
        require_bag(args.bag)
        if args.topics is not None:
            check_topics(args.bag, args.topics)
        if args.regression:
            r = regression(args.bag)
        else:
            sent = republish(args.bag, args.rate, args.topics, not args.no_clock, args.wait_for_subscribers)
    except BagError as e:
        print(f"replay: {e}", file=sys.stderr)
        return 2
    if args.regression:
        for source, name, value in r["changes"]:
            print(f"  applied {source}'s run-time change {name} = {value} at its stamp")
        for k, v in r["max_abs_difference"].items():
            print(f"  {k:<14} max |recomputed - recorded| = {v:.3e}")
        print(f"regression over {r['steps']} steps: {'PASSED (bitwise equal)' if r['passed'] else 'FAILED'}")
        return 0 if r["passed"] else 1
    print(f"replayed {sum(sent.values())} messages: {sent}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
