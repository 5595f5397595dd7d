"""Turn a scenario into the ROS parameter file of the node graph (one section per node), with
every value cast to the type its node declares (rclpy refuses an int for a double parameter)."""
from __future__ import annotations

import yaml
from soft_arm_control.inner_loop_node import ALLOC_DEFAULTS, INNER_DEFAULTS
from soft_arm_control.outer_loop_node import FILTER_DEFAULTS, OUTER_DEFAULTS
from soft_arm_control.target_node import TARGET_DEFAULTS
from soft_arm_sim.config import ROD_FIELDS, SIM_FIELDS
from soft_arm_sim.params import ParameterError
from soft_arm_sim.scenario import Scenario


class _NoAliasDumper(yaml.SafeDumper):
    """rcl's YAML parser refuses anchors and aliases: write every section out in full."""

    def ignore_aliases(self, data):
        return True


def dump(params: dict) -> str:
    return yaml.dump(params, Dumper=_NoAliasDumper, sort_keys=False)


NODES = ("soft_arm_sim", "soft_arm_target", "soft_arm_outer_loop", "soft_arm_inner_loop")


def _cast(section: str, defaults: dict, given: dict) -> dict:
    unknown = set(given) - set(defaults)
    if unknown:
        raise ParameterError(f"{section}: unknown field(s) {sorted(unknown)}; known: {sorted(defaults)}")
    out = {}
    for key, default in defaults.items():
        v = given.get(key, default)
        if isinstance(v, (list, tuple)) and len(v) == 0:
            v = default
        if isinstance(default, tuple):
            v = [float(x) for x in (v if isinstance(v, (list, tuple)) else (v, v))]
        elif isinstance(default, list):
            v = [float(x) for x in v]
        elif isinstance(default, bool):
            v = bool(v)
        elif isinstance(default, float):
            v = float(v)
        elif key == "substeps":
            v = str(v)
        elif v is None:
            v = ""
        out[key] = v
    return out


def wait_for(record: bool, extra_state_subscribers: int) -> list[str]:
    """The sim's start condition, as "topic:min_subscribers:min_publishers": every link of the loop
    (state -> outer, inner; clock -> target; target -> outer; command -> inner; actuation -> sim;
    markers from the sim and the target) and, when recording, the recorder on every topic."""
    r = 1 if record else 0
    return [f"/soft_arm/state:{2 + r + extra_state_subscribers}:1", f"/soft_arm/target:{1 + r}:1",
            f"/soft_arm/outer_command:{1 + r}:1", f"/soft_arm/actuation:{1 + r}:1",
            f"/clock:{1 + r}:1", f"/soft_arm/markers:{r}:2", f"/soft_arm/events:{r}:1"]


def graph_parameters(sc: Scenario, extra_state_subscribers: int = 0, record: bool = False) -> dict:
    d = sc.sections
    rod = _cast("rod", ROD_FIELDS, d.get("rod", {}))
    sim = _cast("sim", SIM_FIELDS, d.get("sim", {}))
    dt = float(sim["control_period"])
    ctl = d.get("controller", {}) or {}
    target = dict(d.get("target", {}) or {})
    common = {"rod": rod, "control_period": dt}
    return {
        "soft_arm_sim": {"ros__parameters": {
            "rod": rod, "sim": sim, "initial": sc.initial, "wait_for": wait_for(record, extra_state_subscribers)}},
        "soft_arm_target": {"ros__parameters": {**common, "target": _cast("target", TARGET_DEFAULTS, target)}},
        "soft_arm_outer_loop": {"ros__parameters": {**common, "controller": {
            "outer": _cast("controller.outer", OUTER_DEFAULTS, ctl.get("outer", {}) or {}),
            "filter": _cast("controller.filter", FILTER_DEFAULTS, ctl.get("filter", {}) or {})}}},
        "soft_arm_inner_loop": {"ros__parameters": {**common, "controller": {
            "inner": _cast("controller.inner", INNER_DEFAULTS, ctl.get("inner", {}) or {})},
            "allocation": _cast("allocation", ALLOC_DEFAULTS,
                                {**(d.get("allocation") or {}), "enabled": bool(d.get("allocation"))})}},
    }


def main(argv=None) -> int:
    """python -m soft_arm_bringup.graph_params SCENARIO.yaml [--record] > graph_params.yaml"""
    import sys

    from soft_arm_sim.scenario import load_scenario

    args = sys.argv[1:] if argv is None else argv
    if not args:
        print(main.__doc__, file=sys.stderr)
        return 2
    params = graph_parameters(load_scenario(args[0]), record="--record" in args)
    print(dump(params), end="")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
