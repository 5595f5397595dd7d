"""Scenario files (YAML): a complete description of a run, loaded and validated here, once.

Every user of a scenario goes through `load_scenario` (the launcher's pre-flight check and the
graph's parameter file, the in-process closed loop, run_scenario, replay's bags, the studies), and
builds what it runs with the factories `Simulator.from_scenario`, `Controller.from_scenario` and
`Target.from_scenario`, so the graph and the in-process loop cannot disagree about what a scenario
means.

Sections (SECTIONS; anything else is refused by name), each checked against its schema section:
unknown keys refused by name, values cast to their type and checked against their rule.
  name, description   strings
  rod                 the rod (soft_arm_model.rod_params.ROD)
  sim                 time stepping and the run (soft_arm_sim.config.SIM)
  initial             {type: straight} (paper eq. (IC)) or {type: static} (equilibrium under gravity)
  actuation           a prescribed open-loop m_c(s, t) (soft_arm_sim.prescribed.ACTUATION)
  safety              the simulator's envelope on what it applies (soft_arm_sim.safety.SAFETY)
  target              p*(s, t) (soft_arm_control.targets: only the fields of its type)
  controller          {law, outer, inner, filter, physical, model} (soft_arm_control.controller;
                      model: the controller's own rod, fields of rod:)
  allocation          the chambers and their allocation (soft_arm_control.allocation.ALLOCATION)
  output              {dir: runs/<name>, trajectory: trajectory.npz}
  preflight           the launcher's check of the physical law's closed-loop margin (preflight.PREFLIGHT)
  mocap               the motion-capture sensor model, run by the graph when enabled (soft_arm_sim.mocap.MOCAP)
  estimation          the state estimator on its markers, run when enabled (soft_arm_estimation.estimator)
The YAML is read safely: aliases (anchors) and duplicate keys are refused by name.
"""
from __future__ import annotations

import copy
from dataclasses import dataclass, field
from pathlib import Path

import yaml
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_control.allocation import ALLOCATION, allocation_on
from soft_arm_control.controller import check_controller_section
from soft_arm_control.physical import design_settings
from soft_arm_control.targets import check_target_section
from soft_arm_estimation.estimator import estimation_settings
from soft_arm_model.rod_params import ROD, RodParams
from soft_arm_sim.config import SIM, SimConfig, sim_config_from_dicts
from soft_arm_sim.mocap import mocap_settings
from soft_arm_sim.prescribed import moment_fn
from soft_arm_sim.safety import SAFETY

from .graph import RECORDING
from .preflight import PREFLIGHT

INITIAL = Section("initial", (
    Param("type", "straight", doc="straight (paper eq. (IC)) or static (the equilibrium under gravity)",
          choices=("straight", "static")),
), "The initial state of the rod")
OUTPUT = Section("output", (
    Param("dir", "", doc="the run's folder (default runs/<name>)"),
    Param("trajectory", "trajectory.npz", doc="run_scenario: the trajectory's file name in it"),
), "Where a run writes")
STRINGS = ("name", "description")


def _schema(section: Section):
    def check(d: dict) -> None:
        section.check(section.merge(d))
    return check


# Each section's validator: refuses unknown keys and bad values by name (ParameterError). sim's
# rules are SimConfig's own (substeps "auto" or an integer; the stability limit), built right after.
SECTIONS = {
    "rod": _schema(ROD), "sim": SIM.merge, "initial": _schema(INITIAL), "actuation": moment_fn,
    "safety": _schema(SAFETY), "target": check_target_section, "controller": check_controller_section,
    "allocation": _schema(ALLOCATION), "output": _schema(OUTPUT), "recording": _schema(RECORDING),
    "preflight": _schema(PREFLIGHT), "mocap": mocap_settings, "estimation": estimation_settings,
}


class ScenarioError(ParameterError):
    pass


class _StrictLoader(yaml.SafeLoader):
    """yaml.SafeLoader that refuses duplicate keys (the last would win silently) and aliases (an
    alias bomb expands a small file into gigabytes)."""

    def compose_node(self, parent, index):
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            raise ScenarioError(f"line {event.start_mark.line + 1}: YAML aliases (*{event.anchor}) are not "
                                f"accepted in a scenario; write the value out")
        return super().compose_node(parent, index)

    def construct_mapping(self, node, deep=False):
        seen = set()
        for key_node, _ in node.value:
            key = self.construct_object(key_node, deep=deep)
            try:
                hash(key)
            except TypeError:
                continue   # SafeLoader refuses an unhashable key itself
            if key in seen:
                raise ScenarioError(f"line {key_node.start_mark.line + 1}: duplicate key {short(key)}; "
                                    f"each key may appear once")
            seen.add(key)
        return super().construct_mapping(node, deep)


_StrictLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _StrictLoader.construct_mapping)


def short(value, limit: int = 80) -> str:
    """repr(value), cut to `limit` characters (an error message never prints a huge value)."""
    text = repr(value)
    return text if len(text) <= limit else f"{text[:limit]}... ({len(text)} characters)"


def read_yaml(path: Path) -> dict:
    origin = str(path)
    try:
        data = yaml.load(Path(path).read_text(), Loader=_StrictLoader) or {}  # noqa: S506 (a SafeLoader)
    except OSError as e:
        raise ScenarioError(f"scenario {origin}: cannot read ({e.strerror})") from None
    except UnicodeDecodeError as e:
        raise ScenarioError(f"scenario {origin}: not a text file (byte {e.start} is not UTF-8)") from None
    except ScenarioError as e:
        raise ScenarioError(f"scenario {origin}: {e}") from None
    except yaml.YAMLError as e:
        why = " ".join(str(e).split())
        raise ScenarioError(f"scenario {origin}: invalid YAML ({why})") from None
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {origin}: top level must be a mapping")
    return data


def parse_overrides(items) -> dict:
    """--set section.key=value items as {"section.key": value} (each value read as YAML)."""
    out = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or "." not in key:
            raise ScenarioError(f"--set {item!r}: expected section.key=value")
        try:
            out[key] = yaml.load(value, Loader=_StrictLoader)  # noqa: S506 (a SafeLoader)
        except (yaml.YAMLError, ScenarioError) as e:
            why = getattr(e, "problem", None) or str(e).splitlines()[0]
            raise ScenarioError(f"--set {key}={value}: not a YAML value ({why})") from None
    return out


def apply_overrides(data: dict, overrides: dict | None) -> dict:
    for k, v in (overrides or {}).items():
        *path, key = k.split(".")
        d = data
        for i, part in enumerate(path):
            d = d.setdefault(part, {})
            if not isinstance(d, dict):
                raise ScenarioError(f"--set {k}: {'.'.join(path[:i + 1])} is not a section")
        d[key] = v
    return data


@dataclass(frozen=True)
class Scenario:
    """A loaded, validated scenario. `sections` is the file as given (after --set), for the
    factories; `sim` the simulator's validated configuration."""

    name: str
    sim: SimConfig
    initial: str = "straight"
    actuation: dict = field(default_factory=lambda: {"type": "none"})
    sections: dict = field(default_factory=dict)
    output_dir: Path = Path("runs/scenario")
    trajectory_file: str = "trajectory.npz"

    @property
    def rod(self) -> RodParams:
        """The true arm (the simulator's rod)."""
        return self.sim.rod


MAX_NAME = 120   # [characters] a scenario's name names its run folder (runs/<name>-<time>)


def check_name(name: str) -> str:
    """A scenario's name, which names its run's folder: at most MAX_NAME characters, no path
    separator, not starting with a dot (so that it cannot point outside runs/)."""
    if not name or len(name) > MAX_NAME or "/" in name or "\\" in name or "\0" in name or name.startswith("."):
        raise ScenarioError(f"name = {short(name)}: must be 1 to {MAX_NAME} characters without '/' and not "
                            f"starting with '.' (it names the run's folder)")
    return name


def validate(data: dict, origin: str) -> None:
    """Every section against its schema (ScenarioError naming the section, field and value)."""
    unknown = set(data) - set(SECTIONS) - set(STRINGS)
    if unknown:
        known = sorted([*SECTIONS, *STRINGS])
        raise ScenarioError(f"scenario {origin}: unknown section(s) {sorted(map(str, unknown))}; known: {known}")
    for sec in STRINGS:
        if sec in data and not isinstance(data[sec], (str, int, float)):
            raise ScenarioError(f"scenario {origin}: '{sec}' must be a string, got {short(data[sec])}")
    for sec, check in SECTIONS.items():
        value = data.get(sec)
        if value is None:
            continue
        if not isinstance(value, dict):
            raise ScenarioError(f"scenario {origin}: section '{sec}' must be a mapping, got {short(value)}")
        try:
            check(value)
        except ScenarioError:
            raise
        except ParameterError as e:
            raise ScenarioError(str(e)) from None


def check_rest_offset(data: dict, initial: str) -> None:
    """controller.physical.rest_offset takes the model's hold of the first state as its error: the
    arm must start at rest with no input (initial: static, no prescribed actuation)."""
    physical = ((data.get("controller") or {}).get("physical") or {})
    if not physical.get("rest_offset"):
        return
    actuation = (data.get("actuation") or {}).get("type", "none")
    if initial != "static" or actuation != "none":
        raise ScenarioError(f"controller.physical.rest_offset = True needs the arm to start at rest with no input "
                            f"(initial.type: static, actuation.type: none), got initial.type = {initial!r}, "
                            f"actuation.type = {actuation!r}")


def with_design(data: dict, initial: str) -> dict:
    """The physical law's design (controller.physical.design, soft_arm_control.physical.DESIGNS)
    written into the scenario where it gives none, once, so that every user of the scenario (the
    graph's parameters, the pre-flight, the in-process loop) runs the same settings; other laws
    unchanged."""
    if (data.get("controller") or {}).get("law") != "physical":
        return data
    at_rest = initial == "static" and (data.get("actuation") or {}).get("type", "none") == "none"
    try:
        added = design_settings(data, allocation_on(data.get("allocation")), at_rest)
    except ParameterError as e:
        raise ScenarioError(str(e)) from None
    return apply_overrides(data, added)


def load_scenario(path_or_dict, overrides: dict | None = None) -> Scenario:
    """A scenario file (or an already parsed mapping) with --set overrides, validated."""
    if isinstance(path_or_dict, dict):
        data, origin = copy.deepcopy(path_or_dict), "<dict>"
    else:
        data, origin = read_yaml(Path(path_or_dict)), str(path_or_dict)
    apply_overrides(data, overrides)
    validate(data, origin)
    name = check_name(str(data.get("name", Path(origin).stem)))
    alloc = data.get("allocation")
    sim = sim_config_from_dicts(data.get("rod") or {}, data.get("sim") or {}, alloc if allocation_on(alloc) else None)
    initial = INITIAL.merge(data.get("initial"))["type"]
    with_design(data, initial)
    check_rest_offset(data, initial)
    out = OUTPUT.merge(data.get("output"))
    return Scenario(name=name, sim=sim, initial=initial, actuation=data.get("actuation") or {"type": "none"},
                    sections=data, output_dir=Path(out["dir"] or f"runs/{name}"),
                    trajectory_file=out["trajectory"])
