"""Declare and read groups of ROS parameters named `<prefix>.<field>` from a defaults dict,
and validate every change through one builder (the parameter-set callback)."""
from __future__ import annotations

from rcl_interfaces.msg import SetParametersResult

from .params import ParameterError


def _ros_value(v):
    if isinstance(v, tuple):
        return [float(x) for x in v]
    if v is None:
        return ""
    return v


def declare_group(node, prefix: str, defaults: dict) -> None:
    for key, value in defaults.items():
        node.declare_parameter(f"{prefix}.{key}", _ros_value(value))


def read_group(node, prefix: str, defaults: dict, overrides: dict | None = None) -> dict:
    out = {}
    for key in defaults:
        name = f"{prefix}.{key}"
        v = (overrides or {}).get(name, node.get_parameter(name).value)
        if isinstance(v, (list, tuple)) or type(v).__name__ == "array":
            v = [float(x) for x in v]
        out[key] = v
    return out


def validating_callback(builder, on_valid):
    """A parameter-set callback: builder(overrides) -> config (raises ParameterError); on_valid(config)."""
    def callback(params):
        overrides = {p.name: p.value for p in params}
        try:
            cfg = builder(overrides)
        except (ParameterError, TypeError, ValueError) as e:
            return SetParametersResult(successful=False, reason=str(e))
        reason = on_valid(cfg)
        return SetParametersResult(successful=reason is None, reason=reason or "")
    return callback
