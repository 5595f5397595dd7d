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
    from soft_arm_sim.sim_node import SimNode
    return {"soft_arm_sim": SimNode, "soft_arm_target": TargetNode, "soft_arm_outer_loop": OuterLoopNode,
            "soft_arm_inner_loop": InnerLoopNode, "soft_arm_recorder": RecorderNode}


def test_every_declared_parameter_follows_its_schema_entry(ros_context, tmp_path):
    from soft_arm_bringup.graph import NODES

    classes = _node_classes()
    checked = 0
    for spec in NODES:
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
    print(f"\n{checked} parameters of {len(NODES)} nodes follow the schema")
    assert checked > 80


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
    from soft_arm_bringup import graph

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
