"""Every parameter of every node comes from the schema and behaves as the schema says: a dynamic
one is accepted when set (and applied), a read-only one is refused by name. The files made from
the graph definition (docs/parameters.md, docker/compose.yaml) and from the benchmark results
(docs/benchmarks.md) are current."""
from pathlib import Path

import pytest
from rclpy.parameter import Parameter

ROOT = Path(__file__).resolve().parents[1]
pytestmark = pytest.mark.ros
RCLPY_OWN = {"use_sim_time", "start_type_description_service"}  # every rclpy node declares these


def _node_classes():
    from soft_arm_bringup.recorder_node import RecorderNode
    from soft_arm_control.inner_loop_node import InnerLoopNode
    from soft_arm_control.outer_loop_node import OuterLoopNode
    from soft_arm_control.target_node import TargetNode
    from soft_arm_estimation.estimator_node import EstimatorNode
    from soft_arm_sim.mocap_node import MocapNode
    from soft_arm_sim.sim_node import SimNode
    return {"soft_arm_sim": SimNode, "soft_arm_target": TargetNode, "soft_arm_outer_loop": OuterLoopNode,
            "soft_arm_inner_loop": InnerLoopNode, "soft_arm_recorder": RecorderNode, "soft_arm_mocap": MocapNode,
            "soft_arm_estimator": EstimatorNode}


def test_every_declared_parameter_follows_its_schema_entry(ros_context, tmp_path):
    from soft_arm_bringup.graph import ESTIMATOR_NODE, MOCAP_NODE, NODES

    classes = _node_classes()
    checked = 0
    for spec in (*NODES, MOCAP_NODE, ESTIMATOR_NODE):
        kwargs = {"parameter_overrides": [Parameter("output", value=str(tmp_path / "bag"))]} \
            if spec.name == "soft_arm_recorder" else {}
        node = classes[spec.name](context=ros_context, **kwargs)
        try:
            schema = {s.label(p.name): p for s in spec.sections for p in s}
            declared = set(node._parameters) - RCLPY_OWN
            assert declared == set(schema), (spec.name, declared ^ set(schema))
            for name, p in schema.items():
                value = node.get_parameter(name).value
                res = node.set_parameters([Parameter(name, value=value)])[0]
                assert res.successful == p.dynamic, (spec.name, name, res.reason)
                if not p.dynamic:
                    assert f"read-only parameter: {name}" in res.reason
                desc = node.describe_parameter(name)
                assert desc.read_only == (not p.dynamic) and desc.additional_constraints == p.rule
                checked += 1
        finally:
            if hasattr(node, "bag"):
                node.close()
            node.destroy_node()
    print(f"\n{checked} parameters of {len(NODES) + 2} nodes follow the schema")
    assert checked > 80


def test_the_target_node_makes_a_pressure_program_as_the_in_process_run_does(ros_context, tmp_path):
    """A pressure_program is the simulator's response; the target node computes it from the graph's
    parameters (the true arm, its stepping, lag and initial state): bitwise the in-process target."""
    import numpy as np
    from soft_arm_bringup.graph import TARGET_NODE, parameters
    from soft_arm_bringup.launch_graph import resolve
    from soft_arm_bringup.scenario import load_scenario
    from soft_arm_control.target_node import TargetNode
    from soft_arm_control.targets import Target

    sc = load_scenario(resolve("silicone_hanging"), {"rod.n_nodes": 11, "sim.actuator_tau": 0.05, "target": {
        "type": "pressure_program", "fraction": 0.6, "seed": 4, "frequency": 1.0, "duration": 1.5}})
    given = _flat(parameters(sc, record=True, bag=tmp_path / "b")[TARGET_NODE.fqn]["ros__parameters"])
    assert given["initial"] == "static" and given["sim.actuator_tau"] == 0.05
    node = TargetNode(context=ros_context, parameter_overrides=[Parameter(k, value=v) for k, v in given.items()])
    try:
        ref = Target.from_scenario(sc)
        for t in (0.0, 0.25, 1.0, 1.5, 2.0):
            a, b = node.target(t), ref(t)
            assert np.array_equal(a.p, b.p) and np.array_equal(a.p_t, b.p_t) and np.array_equal(a.p_tt, b.p_tt), t
        assert np.abs(ref(1.0).p - ref(0.0).p).max() > 1e-3
    finally:
        node.destroy_node()


def test_a_dynamic_change_is_applied_from_the_next_step(ros_context):
    from soft_arm_control.inner_loop_node import InnerLoopNode
    from soft_arm_control.target_node import TargetNode

    target, inner = TargetNode(context=ros_context), InnerLoopNode(context=ros_context)
    try:
        assert target.target(0.0).p[-1, 0] < 0  # bent by the default curvature 2 1/m
        assert target.set_parameters([Parameter("target.curvature", value=0.0)])[0].successful
        assert abs(target.target(0.0).p[-1, 0]) < 1e-12
        assert inner.set_parameters([Parameter("controller.inner.k_w", value=3.0)])[0].successful
        assert inner.stage.inner.gains.k_w == 3.0
        assert inner.set_parameters([Parameter("allocation.enabled", value=True)])[0].successful
        assert inner.stage.allocator is not None
    finally:
        target.destroy_node()
        inner.destroy_node()


@pytest.mark.parametrize("verb, path", [("docs", "docs/parameters.md"), ("compose", "docker/compose.yaml"),
                                        ("compose ros", "docker/compose.ros.yaml")])
def test_files_made_from_the_graph_are_current(verb, path):
    from soft_arm_bringup import graph_files as graph

    made = graph.parameters_doc() if verb == "docs" else graph.compose(*verb.split()[1:])
    assert (ROOT / path).read_text() == made, f"run: python -m soft_arm_bringup.graph {verb} > {path}"


@pytest.mark.parametrize("path, start", [("docker/compose.yaml", "ros2_ws/install/{p}/lib/{p}/{e}"),
                                         ("docker/compose.ros.yaml", "ros2 run {p} {e}")])
def test_compose_parses_and_has_one_service_per_node(path, start):
    import yaml
    from soft_arm_bringup.graph import NODES

    compose = yaml.safe_load((ROOT / path).read_text())
    assert sorted(compose["services"]) == sorted(n.name.removeprefix("soft_arm_") for n in NODES)
    for n in NODES:
        cmd = compose["services"][n.name.removeprefix("soft_arm_")]["command"]
        assert cmd.startswith(start.format(p=n.package, e=n.executable) + " --ros-args -r __ns:=/soft_arm")
        assert "$" not in cmd   # compose would interpolate it (a `$"` once broke the whole file)


def test_benchmarks_page_is_made_from_the_results():
    import sys
    sys.path.insert(0, str(ROOT))
    from bench.common import DOCS_MD, RESULTS_MD, benchmarks_doc

    assert DOCS_MD.read_text() == benchmarks_doc(RESULTS_MD.read_text())


# --- every declared parameter, set at run time to another valid value ---------------------------
# Scenarios that between them run every code path a parameter can act on: the paper's law, the
# physical law with chambers (account), antagonistic chambers (cancel), an arc sweep, a pressure sweep,
# a pressure program (the arm's response, which the target node computes).
# The silicone arm on N = 11 keeps the static solves behind its pressure targets short.
SMALL = {"rod.n_nodes": 11}
BASES = {"paper_damped": {}, "silicone_hanging": SMALL, "paper_chambers": {}, "sweep": {},
         "silicone_hanging pressure_sweep": {**SMALL, "target.type": "pressure_sweep"},
         "silicone_hanging pressure_program": {**SMALL, "target": {"type": "pressure_program", "duration": 2.0}},
         "silicone_hanging axial": {**SMALL, "allocation.n_c_mode": "design", "controller.physical.axial": True}}
SPECIAL = {  # parameters whose valid alternatives depend on others, or must be picked to act
    "controller.outer.k_v_max": lambda v, ps: [0.5], "controller.outer.k_v_min": lambda v, ps: [3.0],
    "controller.outer.tolerance": lambda v, ps: [1e-14, 0.5], "target.chamber": lambda v, ps: [1 - v],
    "target.chamber_b": lambda v, ps: [1 - v], "allocation.p_min": lambda v, ps: [-60000.0, 0.0],
    "allocation.p_max": lambda v, ps: [0.5 * v], "allocation.n_segments": lambda v, ps: [v // 2],
    "allocation.boundaries": lambda v, ps: [_unequal(ps)],
    "wait_for": lambda v, ps: [[*v, "events:0:1"]],
    # A random pressure pattern or program on the paper's normalised rod, with chambers sized for no
    # arm of it, leaves the target envelope (2 lengths from the base) and is refused by name (as the
    # message says); the physical arms take them.
    "target.type": lambda v, ps: [c for c in _target_types() if c != v and (
        c not in ("pressure_pattern", "pressure_program") or ps["rod.model"] == "physical")],
}


def _target_types():
    from soft_arm_control.targets import TARGET

    return TARGET["type"].choices


def _unequal(ps):
    n, length = ps["allocation.n_segments"], ps["rod.length"]
    b = [length * k / n for k in range(n + 1)]
    b[1] = 0.5 * b[1]
    return b


def _alternatives(p, value):
    """Other valid values of schema parameter p, whose current value is `value`."""
    if p.choices is not None:
        return [c for c in p.choices if c != value]
    if isinstance(value, bool):
        return [not value]
    if isinstance(value, list):
        if value and isinstance(value[0], str):
            return [[*value, value[0]]]
        return [[1.5 * x if x else 0.5 for x in value]]
    if isinstance(value, int):
        return [value + 1]
    if isinstance(value, float):
        alt = 2.0 * value if value else 0.5
        return [alt if p.high is None or alt <= p.high else 0.5 * (value + (p.low or 0.0))]
    if isinstance(value, str):
        return [value + "_other"]
    raise AssertionError(f"no alternative for {p.name} = {value!r}")


def _flat(d, prefix=""):
    out = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def _fingerprint(node):
    """What the node computes next, from a copy of its core (its own state is left alone)."""
    import copy

    import numpy as np
    from soft_arm_control.controller import OuterCommand
    from soft_arm_control.targets import Target
    from soft_arm_model.rod import RodKinematics

    kind = type(node).__name__
    if kind == "TargetNode":
        return np.concatenate([np.concatenate([s.p.ravel(), s.p_t.ravel()]) for s in map(node.target, (0.0, 0.3, 1.1))]
                              + [np.array([node.marker_every])])
    if kind == "SimNode":   # the run policy the lockstep driver applies
        c, t = node.driver.config, node.driver.timing
        return (c.duration, c.command_timeout, c.timeout_policy, t.settle_time, t.start_retry, t.log_every,
                node.node_params["marker_every"], tuple(node.node_params["wait_for"]))
    if kind == "RecorderNode":
        return ()
    rod, grid = node.rod, node.grid
    state = RodKinematics.straight(grid)
    state.p[:, 0] += 0.02 * rod.length * (grid.s_nodes / rod.length) ** 2
    state.v[:, 0] += 0.01 * grid.s_nodes
    state.theta[:] = -0.05 * grid.s_elements / rod.length
    stage = copy.deepcopy(node.stage)
    if kind == "OuterLoopNode":
        target = Target.from_sections({"type": "static_shape", "curvature": 1.0}, rod, None)(0.0)
        out = []
        for k in range(2):
            state.t = k * node.control_period
            cmd = stage.step(state, target)
            out += [cmd.theta_star, cmd.theta_star_t, cmd.result.k_v.ravel(), [cmd.result.status]]
        return np.concatenate(out)
    theta_star = -0.2 * grid.s_elements / rod.length
    # the physical law's outer loop sends an n_c* (axial) when the chambers can realise it
    axial = stage.takes_n_c and type(stage.inner).__name__ == "PhysicalInnerLoop"
    cmd = OuterCommand(None, theta_star, 0.1 * theta_star, 0.01 * theta_star,
                       np.full(grid.n_nodes - 1, 0.05) if axial else None)
    out = []
    for _ in range(2):
        act = stage.step(state, cmd)
        out += [act.m_c, act.m_c_design] + ([] if act.n_c is None else [act.n_c.ravel()])
        out += [] if act.allocation is None else [act.allocation.pressures.ravel()]
    return np.concatenate(out)


def _same(a, b) -> bool:
    import numpy as np

    if isinstance(a, tuple):
        return a == b
    return a.shape == b.shape and np.array_equal(a, b)


def test_every_parameter_set_at_run_time_is_refused_by_name_or_changes_what_the_node_computes(ros_context,
                                                                                             tmp_path):
    """Nodes declare only what they apply: each declared parameter of each node, set by another
    process's `ros2 param set` to another valid value, is either read-only and refused by name, or
    accepted and changes what the node computes next, in at least one of the scenarios BASES."""
    from soft_arm_bringup.graph import NODES, parameters
    from soft_arm_bringup.launch_graph import resolve
    from soft_arm_bringup.scenario import load_scenario

    classes = _node_classes()
    acts, refused, checked = {}, {}, 0
    for base, sets in BASES.items():
        params = parameters(load_scenario(resolve(base.split()[0]), sets), record=True, bag=tmp_path / base)
        for spec in NODES:
            given = _flat(params[spec.fqn]["ros__parameters"])
            node = classes[spec.name](context=ros_context, parameter_overrides=[
                Parameter(k, value=v) for k, v in given.items()])
            try:
                for sec in spec.sections:
                    for p in sec:
                        name = sec.label(p.name)
                        value = node.get_parameter(name).value
                        value = list(value) if not isinstance(value, (bool, int, float, str)) else value
                        key = (spec.name, name)
                        before = _fingerprint(node)
                        alts = SPECIAL[name](value, given) if name in SPECIAL else _alternatives(p, value)
                        for alt in alts:
                            res = node.set_parameters([Parameter(name, value=alt)])[0]
                            checked += 1
                            if not p.dynamic:
                                assert not res.successful and f"read-only parameter: {name}" in res.reason, key
                                refused[key] = True
                                continue
                            assert res.successful, (key, alt, res.reason)
                            acts[key] = acts.get(key, False) or not _same(_fingerprint(node), before)
                            assert node.set_parameters([Parameter(name, value=value)])[0].successful, key
            finally:
                if hasattr(node, "bag"):
                    node.close()
                node.destroy_node()
    idle = sorted(k for k, v in acts.items() if not v)
    print(f"\n{checked} run-time sets: {len(refused)} read-only parameters refused by name, "
          f"{len(acts) - len(idle)} dynamic ones applied")
    assert not idle, f"declared dynamic, accepted, and changing nothing the node computes: {idle}"
    assert len(acts) > 30 and len(refused) > 40
