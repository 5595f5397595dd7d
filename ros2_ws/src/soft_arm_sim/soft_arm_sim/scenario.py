"""Scenario files (YAML): a complete description of a run.

Top-level sections (unknown ones are an error):
  name, description       strings
  rod                     see config.ROD_FIELDS
  sim                     see config.SIM_FIELDS
  initial                 {type: straight} or {type: static} (equilibrium under gravity)
  actuation               open-loop input when there is no controller:
                          {type: none} | {type: constant, m_c: 0.01} | {type: function, m_c: "0.01*sin(t)*(1-s)"}
                          (expressions in s [m] and t [s], numpy functions sin, cos, exp, pi, ...)
  safety                  the simulator's envelope on what it applies (safety.py)
  target, controller, allocation, graph   read by soft_arm_control / soft_arm_bringup
  output                  {dir: runs/<name>, trajectory: trajectory.npz}
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import yaml
from soft_arm_common.errors import ParameterError

from .config import SimConfig, sim_config_from_dicts

SECTIONS = {"name", "description", "rod", "sim", "initial", "actuation", "target", "controller", "allocation",
            "graph", "output", "safety"}
_EXPR_NAMES = {k: getattr(np, k) for k in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "pi",
                                           "minimum", "maximum", "where", "ones_like", "zeros_like", "clip")}


class ScenarioError(ParameterError):
    pass


def expression(text: str, where: str):
    """Compile an expression in s and t (numpy vectorised) into fn(s, t)."""
    try:
        code = compile(str(text), f"<{where}>", "eval")
    except SyntaxError as e:
        raise ScenarioError(f"{where} = {text!r}: not a valid expression ({e.msg})") from None
    allowed = set(_EXPR_NAMES) | {"s", "t"}
    bad = [n for n in code.co_names if n not in allowed]
    if bad:
        raise ScenarioError(f"{where} = {text!r}: unknown name(s) {bad}; allowed: s, t, {sorted(_EXPR_NAMES)}")

    def fn(s, t):
        return eval(code, {"__builtins__": {}}, {**_EXPR_NAMES, "s": s, "t": t})  # noqa: S307 (names checked)
    return fn


@dataclass(frozen=True)
class Scenario:
    name: str
    sim: SimConfig
    initial: str = "straight"
    actuation: dict = field(default_factory=lambda: {"type": "none"})
    sections: dict = field(default_factory=dict)   # the whole parsed file, for later consumers
    output_dir: Path = Path("runs/scenario")
    trajectory_file: str = "trajectory.npz"

    def moment_fn(self):
        """Open-loop m_c(s, t) [N m] or None."""
        kind = self.actuation.get("type", "none")
        if kind == "none":
            return None
        if kind == "constant":
            value = float(self.actuation.get("m_c", 0.0))
            return lambda s, t: np.full_like(s, value)
        if kind == "function":
            return expression(self.actuation.get("m_c", "0*s"), "actuation.m_c")
        raise ScenarioError(f"actuation.type = {kind!r}: must be 'none', 'constant' or 'function'")


def load_scenario(path_or_dict, overrides: dict | None = None) -> Scenario:
    if isinstance(path_or_dict, dict):
        data, origin = copy.deepcopy(path_or_dict), "<dict>"
    else:
        origin = str(path_or_dict)
        try:
            data = yaml.safe_load(Path(path_or_dict).read_text()) or {}
        except OSError as e:
            raise ScenarioError(f"scenario {origin}: cannot read ({e.strerror})") from None
        except UnicodeDecodeError as e:
            raise ScenarioError(f"scenario {origin}: not a text file (byte {e.start} is not UTF-8)") from None
        except yaml.YAMLError as e:
            why = " ".join(str(e).split())
            raise ScenarioError(f"scenario {origin}: invalid YAML ({why})") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {origin}: top level must be a mapping")
    for k, v in (overrides or {}).items():
        *path, key = k.split(".")
        d = data
        for i, part in enumerate(path):
            d = d.setdefault(part, {})
            if not isinstance(d, dict):
                raise ScenarioError(f"--set {k}: {'.'.join(path[:i + 1])} is not a section")
        d[key] = v
    unknown = set(data) - SECTIONS
    if unknown:
        raise ScenarioError(f"scenario {origin}: unknown section(s) {sorted(unknown)}; known: {sorted(SECTIONS)}")
    for sec in sorted(SECTIONS - {"name", "description"}):
        if data.get(sec) is not None and not isinstance(data[sec], dict):
            raise ScenarioError(f"scenario {origin}: section '{sec}' must be a mapping, got {data[sec]!r}")
    for sec in ("name", "description"):
        if sec in data and not isinstance(data[sec], (str, int, float)):
            raise ScenarioError(f"scenario {origin}: '{sec}' must be a string, got {data[sec]!r}")
    name = str(data.get("name", Path(origin).stem))
    sim = sim_config_from_dicts(data.get("rod") or {}, data.get("sim") or {})
    initial = (data.get("initial") or {}).get("type", "straight")
    if initial not in ("straight", "static"):
        raise ScenarioError(f"initial.type = {initial!r}: must be 'straight' or 'static'")
    out = data.get("output") or {}
    unknown_out = set(out) - {"dir", "trajectory"}
    if unknown_out:
        raise ScenarioError(f"output: unknown field(s) {sorted(unknown_out)}; known: ['dir', 'trajectory']")
    sc = Scenario(name=name, sim=sim, initial=initial, actuation=data.get("actuation") or {"type": "none"},
                  sections=data, output_dir=Path(out.get("dir", f"runs/{name}")),
                  trajectory_file=out.get("trajectory", "trajectory.npz"))
    sc.moment_fn()  # validate the actuation now, not at step 1
    return sc
