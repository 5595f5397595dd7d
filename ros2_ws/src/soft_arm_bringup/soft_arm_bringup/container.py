"""graph_container: the graph's nodes composed in one process, on one executor, as ROS users
compose nodes in a container (launch_graph --composed starts it in place of one process a node).

    graph_container --nodes soft_arm_recorder,soft_arm_target,...,soft_arm_sim --ros-args ...

The nodes, their topics, parameters (the same --params-file, keyed by each node's name), events,
heartbeats and end-of-run reports are the multi-process graph's; messages between them stay in
the process's DDS participant. The run ends when the simulator's run is over (or the recorder
cannot write), and the recorder stops last, after draining what is in flight. The exit code is
the node's that ended the run (the simulator's 3 on a blow-up), 2 on refused parameters; which
node that was goes to $SOFT_ARM_REPORT_DIR/<CONTAINER>.json.
"""
from __future__ import annotations

import argparse
import importlib
import sys

from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_common.report import write_report
from soft_arm_common.spin import run_nodes

from .graph import CONTAINER


def factory(name: str):
    """The node class of the graph's node `name` (graph.GraphNode.node_class, 'module:Class')."""
    from .graph import BY_NAME

    if name not in BY_NAME:
        raise ParameterError(f"--nodes: {name!r} is not a node of the graph; known: {sorted(BY_NAME)}")
    module, cls = BY_NAME[name].node_class.split(":")
    return getattr(importlib.import_module(module), cls)


def main(argv=None) -> int:
    argv = list(sys.argv if argv is None else argv)
    split = argv.index("--ros-args") if "--ros-args" in argv else len(argv)
    ap = argparse.ArgumentParser(prog="graph_container", description=__doc__.split("\n\n")[0])
    ap.add_argument("--nodes", required=True, help="comma list of the graph's node names, in start order")
    args = ap.parse_args(argv[1:split])
    try:
        factories = {name: factory(name) for name in args.nodes.split(",") if name}
    except ParameterError as e:
        print(f"graph_container: {e}", file=sys.stderr)
        return 2
    from .bag.errors import BagError

    code, ended = run_nodes(factories, last=(names.RECORDER,), argv=[argv[0], *argv[split:]],
                            refused=(ParameterError, BagError))
    write_report(CONTAINER, {"node": CONTAINER, "ended_by": ended, "exit_code": code})
    return code


if __name__ == "__main__":
    sys.exit(main())
