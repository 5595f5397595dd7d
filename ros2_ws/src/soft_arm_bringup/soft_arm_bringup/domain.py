"""A ROS_DOMAIN_ID of the run's own, which no stranger's node shares: domain_coordinator reserves
a domain among
cooperating launchers (a port lock per domain), and a probe makes sure nothing else lives there,
e.g. the nodes of a run whose launcher was killed before parent-death signals existed, or a
stranger's graph. A domain with other participants is skipped, with a line saying which.
"""
from __future__ import annotations

import contextlib
import os
import sys
import time

# [s] how long the probe looks. Discovery on localhost mostly answers within 0.1 s, but 1 probe in
# 6 waited for the next periodic announcement (2.8 s; Fast DDS announces every 3 s), so the
# default covers one period. $SOFT_ARM_DOMAIN_PROBE overrides it (the test suite uses 0.5 s except
# in the test of the probe itself).
PROBE_TIME = 3.5


def participants(domain: int, wait: float | None = None) -> list[str]:
    """The ROS nodes alive in `domain` (localhost discovery, as the graph runs), found by a probe
    node in a process of its own: rclpy's threads must not live in the launcher, which forks the
    nodes (with them there, the recorder sometimes died without closing its bag on the launcher's
    death)."""
    import json
    import subprocess

    wait = float(os.environ.get("SOFT_ARM_DOMAIN_PROBE", PROBE_TIME)) if wait is None else wait
    if wait <= 0:
        return []
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    res = subprocess.run([sys.executable, "-m", "soft_arm_bringup.domain", str(wait)], env=env,
                         capture_output=True, text=True, timeout=60)
    if res.returncode != 0:
        raise RuntimeError(f"probe of ROS_DOMAIN_ID={domain} failed: {res.stderr.strip()[-500:]}")
    return json.loads(res.stdout.strip().splitlines()[-1])


def _probe(wait: float) -> list[str]:
    """In the probe process: the other nodes seen within `wait` seconds."""
    import rclpy

    rclpy.init(signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("soft_arm_domain_probe", enable_rosout=False, start_parameter_services=False)
    end = time.monotonic() + wait
    others: list[str] = []
    while time.monotonic() < end and not others:
        time.sleep(0.05)
        others = [f"{ns.rstrip('/')}/{name}" for name, ns in node.get_node_names_and_namespaces()
                  if name != "soft_arm_domain_probe"]
    node.destroy_node()
    rclpy.try_shutdown()
    return sorted(set(others))


def reserved(domain: int) -> bool:
    """Whether a cooperating launcher holds the domain (domain_coordinator's port lock)."""
    import socket

    from domain_coordinator.impl import PORT_BASE

    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        try:
            s.bind(("", PORT_BASE + domain))
        except OSError:
            return True
    return False


class _EmptyDomains:
    """A domain_coordinator selector: domains 1..100 in turn, skipping those with participants."""

    def __init__(self, probe=participants):
        self.next, self.probe, self.skipped = 1, probe, {}

    def __call__(self) -> int:
        while self.next <= 100:
            d, self.next = self.next, self.next + 1
            if reserved(d):
                continue   # another launcher's: domain_coordinator would refuse it anyway
            alive = self.probe(d)
            if not alive:
                return d
            self.skipped[d] = alive
            print(f"[main] ROS_DOMAIN_ID={d} skipped: {len(alive)} node(s) alive there "
                  f"({', '.join(alive[:4])}{' ...' if len(alive) > 4 else ''})", file=sys.stderr, flush=True)
        raise RuntimeError(f"no ROS_DOMAIN_ID in 1..100 is free of other participants ({len(self.skipped)} busy)")


@contextlib.contextmanager
def empty_domain(probe=participants):
    """A domain reserved against other launchers (domain_coordinator) and empty when handed out."""
    import domain_coordinator

    with domain_coordinator.domain_id(_EmptyDomains(probe)) as domain:
        yield domain


if __name__ == "__main__":
    import json

    print(json.dumps(_probe(float(sys.argv[1]) if len(sys.argv) > 1 else PROBE_TIME)))
