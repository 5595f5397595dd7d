"""The node graph, one definition: its nodes (name, package, executable, the schema sections each
declares), the order they start in, and the parameter file a scenario gives them.

Made from it: the launcher's processes (launcher.py), the parameter file of every run (stored in
the bag for replay --regression), the launch file (launch/soft_arm.launch.py builds its nodes from
NODES), and, by graph_files.py, docker/compose.yaml and docker/compose.ros.yaml (`python -m
soft_arm_bringup.graph compose [ros]`; a test checks the files are current) and docs/parameters.md
(`python -m soft_arm_bringup.graph docs`; checked likewise).
ROS-free: nothing here imports a node.

    python -m soft_arm_bringup.graph params SCENARIO.yaml [--record]   the parameter file (stdout)
    python -m soft_arm_bringup.graph compose [ros]                     docker/compose[.ros].yaml (stdout)
    python -m soft_arm_bringup.graph docs                              docs/parameters.md (stdout)
"""
from __future__ import annotations

import sys
from dataclasses import dataclass

import yaml
from soft_arm_common import names
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_control.allocation import ALLOCATION
from soft_arm_control.controller import controller_rod
from soft_arm_control.gains import FILTER, INNER, LAWS, OUTER
from soft_arm_control.node_sections import INNER_NODE_SECTIONS, OUTER_NODE_SECTIONS, TARGET_NODE_SECTIONS
from soft_arm_control.physical import PHYSICAL
from soft_arm_control.targets import TARGET
from soft_arm_estimation.cosserat_ekf import COSSERAT_EKF
from soft_arm_estimation.estimator import ESTIMATION, SUBSECTIONS, estimation_in_loop, estimation_settings
from soft_arm_estimation.node_sections import ESTIMATOR_NODE_SECTIONS
from soft_arm_estimation.shape_fit import SHAPE_FIT
from soft_arm_model.rod_params import ROD
from soft_arm_sim.config import SIM
from soft_arm_sim.lockstep import SIM_NODE_SECTIONS
from soft_arm_sim.mocap import MOCAP, MOCAP_NODE_SECTIONS, mocap_settings
from soft_arm_sim.safety import SAFETY, Envelope

# What a foreign topic (one the graph does not publish: a stranger's) may cost the bag; a
# scenario's `recording:` section, given to the recorder node (recorder_node.py).
RECORDING = Section("recording", (
    Param("foreign_max_topics", 20, doc="foreign topics recorded at most; the rest are set aside with an event",
          integer=True, low=0),
    Param("foreign_max_messages", 10000, doc="messages of one foreign topic recorded at most (then an event)",
          integer=True, low=0),
    Param("foreign_max_bytes", 50_000_000, "B", "bytes of one foreign topic recorded at most (then an event)",
          integer=True, low=0),
), "What a foreign topic may cost the bag (launch_graph's recorder)")

RECORDER = Section("", (
    Param("output", "soft_arm_bag", doc="bag directory (must not exist)"),
    Param("topics", ("all",), doc="[all]: every topic in the graph's namespace and /clock; or a list of names"),
    Param("flush_period", 1.0, "s", "close and flush the MCAP chunk this often (bounds what a SIGKILL loses)",
          low=1e-3, any_type=True),
    Param("discovery_period", 0.2, "s", "look for new topics this often", low=1e-3, any_type=True),
    Param("take_period", 0.0, "s", "take queued messages in batches this often", low=0.0, any_type=True,
          note="(0: a callback per message)"),
    Param("params_file", "", doc="a parameter file stored in the bag's metadata (soft_arm.graph_params)"),
    Param("graph_sources", True, doc="a graph topic's messages from a publisher outside the graph are recorded "
          "apart, on <namespace>/foreign/<topic> (false: on the topic, as they come; so does take_period > 0)"),
    *RECORDING.params,
), "The recorder node")


LIVE = Section("", (
    Param("host", "127.0.0.1", doc="address the Foxglove WebSocket server binds (0.0.0.0: every interface)"),
    Param("port", 8765, doc="its port (Foxglove's default; 0: any free one, logged)", integer=True, low=0,
          high=65535),
    Param("every", 1, doc="serve every this many steps", integer=True, low=1),
), "The live view node (launch_graph --live): the run over the Foxglove WebSocket protocol")


@dataclass(frozen=True)
class GraphNode:
    name: str
    package: str
    executable: str
    sections: tuple
    publishes: tuple = ()   # the topics it publishes (relative names), for the launcher's counts
    subscribes: tuple = ()  # an optional node's subscriptions: they count in the sim's start condition
    node_class: str = ""    # "module:Class" of its rclpy node, for the composed graph (container.py)

    @property
    def fqn(self) -> str:
        """The node's fully qualified name, the key of its parameters in the file."""
        return f"{names.NAMESPACE}/{self.name}"


SIM_NODE = GraphNode(names.SIM, "soft_arm_sim", "sim_node", SIM_NODE_SECTIONS,
                     (names.STATE, names.CLOCK, names.MARKERS, names.EVENTS),
                     node_class="soft_arm_sim.sim_node:SimNode")
TARGET_NODE = GraphNode(names.TARGET_NODE, "soft_arm_control", "target_node", TARGET_NODE_SECTIONS,
                        (names.TARGET, names.MARKERS, names.EVENTS),
                        node_class="soft_arm_control.target_node:TargetNode")
OUTER_NODE = GraphNode(names.OUTER_LOOP, "soft_arm_control", "outer_loop_node", OUTER_NODE_SECTIONS,
                       (names.OUTER_COMMAND, names.EVENTS),
                       node_class="soft_arm_control.outer_loop_node:OuterLoopNode")
INNER_NODE = GraphNode(names.INNER_LOOP, "soft_arm_control", "inner_loop_node", INNER_NODE_SECTIONS,
                       (names.ACTUATION, names.EVENTS),
                       node_class="soft_arm_control.inner_loop_node:InnerLoopNode")
RECORDER_NODE = GraphNode(names.RECORDER, "soft_arm_bringup", "recorder_node", (RECORDER,),
                          node_class="soft_arm_bringup.recorder_node:RecorderNode")
# Start order: the recorder first, the simulator last (it waits for the rest anyway); the
# launcher stops them in reverse, the recorder last.
NODES = (RECORDER_NODE, TARGET_NODE, OUTER_NODE, INNER_NODE, SIM_NODE)
# Started only when asked for (launch_graph --live); not part of the loop.
LIVE_NODE = GraphNode(names.LIVE_VIEW, "soft_arm_bringup", "live_view_node", (LIVE,),
                      subscribes=(names.STATE, names.TARGET, names.ACTUATION),
                      node_class="soft_arm_bringup.live_view_node:LiveViewNode")
# Started when the scenario's mocap: section says enabled, or its estimation: section (Step 18): the
# sensor model (it reads the simulator's true state).
MOCAP_NODE = GraphNode(names.MOCAP_NODE, "soft_arm_sim", "mocap_node", MOCAP_NODE_SECTIONS,
                       (names.MOCAP, names.EVENTS), subscribes=(names.STATE,),
                       node_class="soft_arm_sim.mocap_node:MocapNode")
# Started when the scenario's estimation: section says enabled: the estimator on the markers. With
# estimation.feedback (the default) the outer and inner loops read its estimate instead of the true
# state (their state_source parameter); otherwise it runs beside the loop.
ESTIMATOR_NODE = GraphNode(names.ESTIMATOR_NODE, "soft_arm_estimation", "estimator_node", ESTIMATOR_NODE_SECTIONS,
                           (names.STATE_ESTIMATE, names.EVENTS),
                           subscribes=(names.CLOCK, names.MOCAP, names.ACTUATION),
                           node_class="soft_arm_estimation.estimator_node:EstimatorNode")
BY_NAME = {n.name: n for n in (*NODES, LIVE_NODE, MOCAP_NODE, ESTIMATOR_NODE)}
CONTAINER = "soft_arm_graph"   # the composed graph's process (container.py): its log, its report
# The loop's answers to a state, in the order they are made (node, the topic of its answer, stamped
# with the state's time): the launcher's watchdog names the first that is behind the simulator.
# The sensor model is not in it: its samples come at its own rate.
LOOP_CHAIN = ((TARGET_NODE.name, names.TARGET), (ESTIMATOR_NODE.name, names.STATE_ESTIMATE),
              (OUTER_NODE.name, names.OUTER_COMMAND), (INNER_NODE.name, names.ACTUATION))


def graph_nodes(sc) -> tuple:
    """The nodes a scenario runs, in start order: NODES, with the sensor model (mocap.enabled, or
    estimation.enabled: the estimator reads its markers) and the estimator (estimation.enabled)
    before the simulator."""
    optional = ()
    estimator = estimation_settings(sc.sections.get("estimation"))["enabled"]
    if estimator or mocap_settings(sc.sections.get("mocap")).enabled:
        optional += (MOCAP_NODE,)
    if estimator:
        optional += (ESTIMATOR_NODE,)
    return (*NODES[:-1], *optional, NODES[-1])


def wait_for(record: bool, extra_state_subscribers: int = 0, extra_subscribers: tuple = (),
             extra_topics: tuple = (), feedback: bool = False) -> list[str]:
    """The sim's start condition, as "topic:min_subscribers:min_publishers": every link of the loop
    (state -> outer, inner; clock -> target; target -> outer; command -> inner; actuation -> sim;
    markers from the sim and the target), when recording the recorder on every topic, and the
    subscriptions of optional nodes (extra_subscribers: a topic once per subscriber; without them a
    live view could make up a count the recorder has not joined yet, and its messages be lost), and
    the topics optional nodes publish (extra_topics: the recorder on them, and their publisher).
    feedback: the outer and inner loops read the estimate (state_estimate), not the state."""
    r = 1 if record else 0
    loop = 0 if feedback else 2
    base = {names.STATE: loop + r + extra_state_subscribers, names.TARGET: 1 + r, names.OUTER_COMMAND: 1 + r,
            names.ACTUATION: 1 + r, names.CLOCK: 1 + r, names.MARKERS: r, names.EVENTS: r,
            **{t: r for t in extra_topics}}
    if feedback:
        base[names.STATE_ESTIMATE] = 2 + r
    publishers = {names.MARKERS: 2}
    return [f"{t}:{n + extra_subscribers.count(t)}:{publishers.get(t, 1)}" for t, n in base.items()]


def _nest(flat: list) -> dict:
    """[("controller.outer", {...}), ("", {...})] -> the nested mapping of a ROS parameter file."""
    out: dict = {}
    for section, values in flat:
        d = out
        for part in section.split(".") if section else []:
            d = d.setdefault(part, {})
        d.update(values)
    return out


def parameters(sc, extra_state_subscribers: int = 0, record: bool = False, bag=None, params_file=None,
               check: bool = False, extra_subscribers: tuple = ()) -> dict:
    """The graph's parameter file for a loaded scenario (soft_arm_bringup.scenario.Scenario): every
    parameter of every node, typed as the node declares it. Keys: the nodes' fully qualified names.
    check: every value against its rule too (ParameterError naming the first bad one)."""
    d = sc.sections
    ctl = d.get("controller") or {}
    alloc = d.get("allocation") or {}
    estimation = d.get("estimation") or {}
    given = {ROD.name: d.get("rod"), SIM.name: d.get("sim"), TARGET.name: d.get("target"), MOCAP.name: d.get("mocap"),
             ESTIMATION.name: {k: v for k, v in estimation.items() if k not in SUBSECTIONS},
             SHAPE_FIT.name: estimation.get("shape_fit"), COSSERAT_EKF.name: estimation.get("cosserat_ekf"),
             OUTER.name: ctl.get("outer"), FILTER.name: ctl.get("filter"), INNER.name: ctl.get("inner"),
             ALLOCATION.name: {"enabled": bool(alloc), **alloc}, LAWS.name: {"law": ctl.get("law", "paper")},
             PHYSICAL.name: ctl.get("physical"), SAFETY.name: d.get("safety")}
    model = controller_rod(d.get("rod"), ctl)  # the controllers' own rod (model mismatch)
    nodes = graph_nodes(sc)
    extra_topics = tuple(t for n in nodes if n not in NODES for t in n.publishes if t != names.EVENTS)
    feedback = estimation_in_loop(d)
    source = {"state_source": "estimator" if feedback else "sim"}
    node_own = {
        SIM_NODE.name: {"initial": sc.initial,
                        "wait_for": wait_for(record, extra_state_subscribers, extra_subscribers, extra_topics,
                                             feedback)},
        TARGET_NODE.name: {"initial": sc.initial}, OUTER_NODE.name: dict(source), INNER_NODE.name: dict(source),
        MOCAP_NODE.name: {},
        ESTIMATOR_NODE.name: {"initial": sc.initial},
        RECORDER_NODE.name: {"output": str(bag or "soft_arm_bag"), "params_file": str(params_file or ""),
                             **RECORDING.merge(d.get("recording"))},
    }
    for n in (TARGET_NODE, OUTER_NODE, INNER_NODE, ESTIMATOR_NODE):  # the controllers run at the simulator's period
        node_own[n.name]["control_period"] = SIM.merge(d.get("sim"))["control_period"]
    out = {}
    for node in nodes if record else nodes[1:]:
        own = node_own[node.name]
        # the controllers' and the estimator's own rod model (model mismatch)
        mine = {**given, ROD.name: model} if node in (OUTER_NODE, INNER_NODE, ESTIMATOR_NODE) else given
        flat = []
        for sec in node.sections:
            # a node may declare part of a section (node_sections.py): it gets that part
            source = own if sec.name == "" else mine.get(sec.name)
            given_here = None if source is None else {k: v for k, v in source.items() if k in sec.names()}
            if check:
                sec.check(sec.merge(given_here))
            flat.append((sec.name, sec.to_ros(given_here)))
        out[node.fqn] = {"ros__parameters": _nest(flat)}
    return out


def check_scenario(sc) -> None:
    """Everything a node would refuse, refused before any node starts (ParameterError naming the
    field and the value): every node's parameters against their rules, then what the nodes build
    from them, with the factories the in-process loop uses: the simulator (stability limit), its
    envelope, the target (its static solve and envelope), the controllers on their model rod and
    the chamber geometry."""
    from soft_arm_control.controller import Controller
    from soft_arm_control.targets import Target
    from soft_arm_sim.stepper import Simulator

    parameters(sc, record=True, check=True)
    mocap_settings(sc.sections.get("mocap")).marker_arc_lengths(sc.sim.rod.length)   # markers on the arm
    Envelope.from_scenario(sc)
    Simulator.from_scenario(sc, initial_state=False)
    Target.from_scenario(sc)
    Controller.from_scenario(sc)


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's YAML parser refuses anchors and aliases: write every section out in full."""

    def ignore_aliases(self, data):
        return True


def dump(params: dict) -> str:
    return yaml.dump(params, Dumper=_NoAliasDumper, sort_keys=False)


def node_parameters(params: dict, node_name: str) -> dict:
    """A node's ros__parameters in a parameter file (keyed by FQN, or by bare name in bags
    recorded before the graph was namespaced)."""
    for key, value in params.items():
        if key.rsplit("/", 1)[-1] == node_name:
            return value["ros__parameters"]
    raise KeyError(node_name)


def main(argv=None) -> int:
    args = sys.argv[1:] if argv is None else argv
    from .graph_files import IMAGES, compose, parameters_doc

    if args[:1] == ["compose"] and (args[1:] or ["pip"])[0] in IMAGES:
        print(compose((args[1:] or ["pip"])[0]), end="")
        return 0
    if args[:1] == ["docs"]:
        print(parameters_doc(), end="")
        return 0
    if args[:1] == ["params"] and len(args) >= 2:
        from soft_arm_bringup.scenario import load_scenario
        try:
            print(dump(parameters(load_scenario(args[1]), record="--record" in args)), end="")
        except ParameterError as e:
            print(f"graph: {e}", file=sys.stderr)
            return 2
        return 0
    print(__doc__.split("\n\n")[-1], file=sys.stderr)
    return 2


if __name__ == "__main__":
    raise SystemExit(main())
