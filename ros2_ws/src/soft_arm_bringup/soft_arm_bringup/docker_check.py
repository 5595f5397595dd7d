"""The check of make docker-test (scripts/docker_test.sh), run on the host: the bag the graph wrote
in containers (one per node, docker/compose.yaml) against the containers' own published counts and
against a host run of the same scenario.

    python -m soft_arm_bringup.docker_check BAG COMPOSE_LOG HOST_RUN_DIR

Passes (exit 0) when every message the nodes published is in the bag and the tracking metrics
equal the host run's to the last digit; else it names what differs (exit 1).
"""
from __future__ import annotations

import json
import re
import sys
import tempfile
from pathlib import Path

from .bag.analyze import analyze
from .graph import NODES
from .launch_graph import published_counts

EXACT = ("steps", "p_err_0", "p_err_final", "p_err_ratio", "v_err_peak", "v_err_final", "theta_err_final")


def split_compose_log(text: str, logs: Path) -> None:
    """compose's merged output ("sim_1  | line", "soft_arm_docker_test-sim-1  | line") into one
    log per node, named as the launcher names them (logs/<node>.log)."""
    services = {n.name.removeprefix("soft_arm_"): n.name for n in NODES}
    per: dict[str, list[str]] = {}
    for line in text.splitlines():
        m = re.match(r"^(\S+)\s+\|\s?(.*)$", line)
        if not m:
            continue
        base = re.sub(r"[-_]\d+$", "", m.group(1))   # the container name without its replica number
        hits = [svc for svc in services if base == svc or base.endswith(("_" + svc, "-" + svc))]
        if hits:
            per.setdefault(services[max(hits, key=len)], []).append(m.group(2))
    logs.mkdir(parents=True, exist_ok=True)
    for node, lines in per.items():
        (logs / f"{node}.log").write_text("\n".join(lines) + "\n")
        # A container has no report folder of the launcher's: its report is the JSON of the
        # "published counts" line it logs when it stops (SoftArmNode.close).
        found = [re.search(r"published counts: (\{.*\})", line) for line in lines]
        found = [f.group(1) for f in found if f]
        if found:
            (logs / f"{node}.json").write_text(json.dumps({"node": node, "published": json.loads(found[-1])}))


def check(bag: Path, compose_log: Path, host_run: Path) -> list[str]:
    """What differs (empty: passed)."""
    problems = []
    with tempfile.TemporaryDirectory() as tmp:
        logs = Path(tmp) / "logs"
        split_compose_log(compose_log.read_text(errors="replace"), logs)
        published, silent = published_counts(logs)
        m = analyze(bag, Path(tmp) / "analysis")
    if silent:
        problems.append(f"no published counts in the containers' logs of {', '.join(silent)}")
    recorded = m["counts"]
    for topic, n in sorted(published.items()):
        if recorded.get(topic, 0) != n:
            problems.append(f"{topic}: {n} published, {recorded.get(topic, 0)} recorded")
    host = json.loads((host_run / "metrics.json").read_text())
    for key in EXACT:
        if m[key] != host[key]:
            problems.append(f"{key}: {m[key]!r} in containers, {host[key]!r} on the host")
    print(f"[docker-check] containers: {sum(published.values())} published, {sum(recorded.values())} recorded; "
          f"||p~||(end) = {m['p_err_final']!r} (host {host['p_err_final']!r}), ratio {100 * m['p_err_ratio']:.4f} %")
    return problems


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 3:
        print(__doc__.split("\n\n")[1], file=sys.stderr)
        return 2
    problems = check(Path(args[0]), Path(args[1]), Path(args[2]))
    for p in problems:
        print(f"[docker-check] DIFFERS: {p}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
