"""A node's end-of-run report as JSON: what it published, how much input it rejected. The
launcher sets SOFT_ARM_REPORT_DIR for every node it starts, and each node writes
<dir>/<node>.json when it stops (SoftArmNode.close); launch_graph reads the files to compare the
counts with the bag. A node that was killed writes none: its counts are unknown."""
from __future__ import annotations

import json
import os
from pathlib import Path

REPORT_DIR = "SOFT_ARM_REPORT_DIR"


def write_report(node_name: str, report: dict) -> Path | None:
    """Write report to $SOFT_ARM_REPORT_DIR/<node_name>.json (atomically); None when unset."""
    folder = os.environ.get(REPORT_DIR)
    if not folder:
        return None
    path = Path(folder) / f"{node_name}.json"
    tmp = path.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(report, sort_keys=True) + "\n")
    tmp.replace(path)
    return path


def read_report(folder: Path, node_name: str) -> dict | None:
    """The report node_name wrote in folder, or None (it wrote none: killed, or not started)."""
    path = Path(folder) / f"{node_name}.json"
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
