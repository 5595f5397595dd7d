"""Declarative parameter schema: one `Section` per scenario section / node parameter group.

Each `Param` has its default, unit, documentation, the simple range or choice it must satisfy,
and whether it is dynamic (applied when set at run time) or read-only once the node runs. From
a section come:
  - the scenario checks: unknown keys refused by name, values cast to the declared type
    (`Section.merge`), simple ranges checked (`Section.check`);
  - the ROS 2 side (soft_arm_common.node): `declare_parameter` with a ParameterDescriptor
    (description with the unit, read_only, the constraint text), and reading a group back;
  - the values of the graph's parameter file (`Section.to_ros`), and `--set` casting;
  - the parameter tables of docs/parameters.md (`markdown_table`, checked by a test).
Rules that couple several fields (p_min < p_max, the stability limit of the sub-steps) stay with
the core object they belong to, which raises ParameterError too. ROS-free.
"""
from __future__ import annotations

import json as _json
import math
from dataclasses import dataclass, fields

from .errors import ParameterError


@dataclass(frozen=True)
class Param:
    """One parameter. `default` fixes the type: bool, int, float, str, or a tuple of floats
    (a float array; a scalar given for a pair is broadcast) or of strings (a string array)."""

    name: str
    default: object
    unit: str = "-"
    doc: str = ""
    dynamic: bool = False        # False: read-only once the node runs (set it in the parameter file)
    low: float | None = None
    low_open: bool = False       # True: value > low, else value >= low
    high: float | None = None
    high_open: bool = False
    choices: tuple | None = None
    integer: bool = False
    note: str = ""               # appended to the rule text, e.g. "(0: a callback per message)"
    either: tuple = ()           # extra accepted strings besides a number, e.g. ("auto",)
    any_type: bool = False       # the ROS parameter takes any type (the check names a wrong one)

    @property
    def rule(self) -> str:
        """The constraint as the error message and the descriptor state it ("" when free)."""
        if self.choices is not None:
            text = "one of " + ", ".join(repr(c) for c in self.choices)
        elif self.low is not None and self.high is not None:
            text = (f"in {'(' if self.low_open else '['}{self.low:g}, {self.high:g}"
                    f"{')' if self.high_open else ']'}")
        elif self.low is not None:
            text = f"{'> ' if self.low_open else '>= '}{self.low:g}"
        elif self.high is not None:
            text = f"{'< ' if self.high_open else '<= '}{self.high:g}"
        else:
            text = ""
        if self.integer:
            text = f"an integer {text}".strip()
        if self.either and text:
            text = " or ".join(repr(e) for e in self.either) + f" or {text}"
        return f"must be {text} {self.note}".strip() if text else self.note

    def check(self, value, label: str) -> None:
        """Raise ParameterError `label = value: rule` unless value satisfies this parameter's rule
        (each entry of an array against the rule, named label[i])."""
        if isinstance(value, str) and value in self.either:
            return
        if isinstance(value, (tuple, list)) and isinstance(self.default, tuple):
            for i, x in enumerate(value):
                if not isinstance(x, str):
                    self.check(x, f"{label}[{i}]")
            return
        if self.choices is not None:
            if value not in self.choices:
                raise ParameterError(f"{label} = {value!r}: {self.rule}")
            return
        if self.low is None and self.high is None and not self.integer:
            return
        ok = isinstance(value, (int, float)) and not isinstance(value, bool)
        if ok and self.integer:
            ok = isinstance(value, int)
        if ok:
            ok = math.isfinite(value)
            if self.low is not None:
                ok = ok and (value > self.low if self.low_open else value >= self.low)
            if self.high is not None:
                ok = ok and (value < self.high if self.high_open else value <= self.high)
        if not ok:
            raise ParameterError(f"{label} = {value!r}: {self.rule}")

    def cast(self, value, label: str):
        """A scenario value in this parameter's type (YAML 1.1 reads '5.0e5' as text: a number then)."""
        d = self.default
        if isinstance(value, str) and value in self.either:
            return value
        if self.any_type:
            return value
        try:
            if isinstance(d, bool):
                if not isinstance(value, bool):
                    raise ParameterError(f"{label} = {value!r}: must be true or false")
                return value
            if isinstance(d, float):
                if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                    raise ValueError
                return float(value)
            if isinstance(d, int):
                return value
            if isinstance(d, str):
                return value if isinstance(value, str) else str(value)
            if isinstance(d, tuple):
                if d and isinstance(d[0], str):
                    return tuple(str(x) for x in (value if isinstance(value, (list, tuple)) else [value]))
                if isinstance(value, (list, tuple)):
                    if any(isinstance(x, bool) for x in value):
                        raise ValueError
                    return tuple(float(x) for x in value)
                if isinstance(value, bool) or not isinstance(value, (int, float, str)):
                    raise ValueError
                return (float(value),) * len(d) if len(d) == 2 else (float(value),)
            return value
        except (TypeError, ValueError):
            raise ParameterError(f"{label} = {value!r}: must be {_type_text(d)}") from None


def _type_text(d) -> str:
    if isinstance(d, tuple):
        return "a list of strings" if d and isinstance(d[0], str) else "a number or a list of numbers"
    return {bool: "true or false", float: "a number", int: "an integer", str: "a string"}.get(type(d), "valid")


@dataclass(frozen=True)
class Section:
    """A group of parameters named `<name>.<param>` (name "" for a node's own top-level ones)."""

    name: str
    params: tuple
    doc: str = ""

    def __post_init__(self):
        object.__setattr__(self, "_by_name", {p.name: p for p in self.params})

    def __getitem__(self, key: str) -> Param:
        return self._by_name[key]

    def __iter__(self):
        return iter(self.params)

    def only(self, names, doc: str = "") -> Section:
        """The same section with these parameters only (a node declares what it applies)."""
        return Section(self.name, tuple(self[n] for n in names), doc or self.doc)

    def names(self) -> list[str]:
        return [p.name for p in self.params]

    def label(self, key: str) -> str:
        return f"{self.name}.{key}" if self.name else key

    def defaults(self) -> dict:
        return {p.name: p.default for p in self.params}

    def refuse_unknown(self, d: dict, where: str | None = None) -> None:
        unknown = set(d) - set(self._by_name)
        if unknown:
            raise ParameterError(f"{where or self.name or 'parameters'}: unknown field(s) "
                                 f"{sorted(map(str, unknown))}; known: {sorted(self._by_name)}")

    def merge(self, d: dict | None, where: str | None = None) -> dict:
        """d over the defaults, unknown keys refused, every value cast to its declared type."""
        d = {} if d is None else d
        if not isinstance(d, dict):
            raise ParameterError(f"{where or self.name}: must be a mapping, got {d!r}")
        self.refuse_unknown(d, where)
        out = self.defaults()
        for k, v in d.items():
            out[k] = self[k].cast(v, self.label(k))
        return out

    def check(self, values: dict) -> dict:
        """Every value against its rule (ParameterError naming the first bad one); returns values."""
        for k, v in values.items():
            if k in self._by_name:
                self[k].check(v, self.label(k))
        return values

    def to_ros(self, d: dict | None) -> dict:
        """Values as the node declares them (a parameter file): arrays as lists; an empty array,
        which a ROS parameter file cannot type, as the default."""
        merged = self.merge(d)
        return {k: ros_value(self[k].default if v == () else v) for k, v in merged.items()}

    def dynamic(self) -> set[str]:
        return {self.label(p.name) for p in self.params if p.dynamic}


def ros_value(v):
    """A schema value as a ROS parameter value (rclpy takes lists, not tuples)."""
    if isinstance(v, tuple):
        return [x if isinstance(x, str) else float(x) for x in v]
    return v


def from_dataclass(cls, name: str, extra=(), doc: str = "") -> Section:
    """A section whose parameters are the fields of a frozen dataclass (its defaults, with
    unit/doc/dynamic/ranges from each field's metadata), plus `extra` Params."""
    params = []
    for f in fields(cls):
        meta = dict(f.metadata)
        params.append(Param(f.name, f.default, **meta))
    return Section(name, tuple(params) + tuple(extra), doc or (cls.__doc__ or "").split("\n")[0])


def spec(unit: str = "-", doc: str = "", **rule) -> dict:
    """dataclasses.field(metadata=spec(...)): a dataclass field's schema entry."""
    return {"unit": unit, "doc": doc, **rule}


def check_fields(obj) -> None:
    """Check every field of a dataclass instance against the rule in its metadata (the same rule
    that from_dataclass puts in the schema). ParameterError names the field and the value."""
    for f in fields(obj):
        if f.metadata:
            Param(f.name, f.default, **f.metadata).check(getattr(obj, f.name), f.name)


def markdown_table(section: Section) -> str:
    """The section as a Markdown table (docs/parameters.md is made of these)."""
    rows = [f"| `{section.label(p.name)}` | `{_show(p.default)}` | {p.unit} | {p.rule or '-'} | "
            f"{'dynamic' if p.dynamic else 'read-only'} | {p.doc} |" for p in section.params]
    head = "| parameter | default | unit | rule | at run time | meaning |\n|---|---|---|---|---|---|"
    return "\n".join([head, *rows])


def _show(v) -> str:
    if isinstance(v, tuple):
        return "[" + ", ".join(repr(x) if isinstance(x, str) else f"{x:g}" for x in v) + "]"
    if isinstance(v, float):
        return f"{v:g}"
    return repr(v) if isinstance(v, str) else str(v).lower() if isinstance(v, bool) else str(v)


# --- run-time changes, as the nodes record them (node.py) and replay --regression applies them ---
PARAMETER_SET = "parameter_set"   # the event code of an accepted run-time parameter change


def plain(value):
    """A parameter value as JSON takes it (ROS arrays as lists)."""
    if isinstance(value, (list, tuple)) or type(value).__name__ == "array":
        return [x if isinstance(x, str) else float(x) if isinstance(x, float) else x for x in value]
    return value


def parameter_set_text(name: str, old, new) -> str:
    return f"{name} = {_json.dumps(new)} (was {_json.dumps(old)})"


def parse_parameter_set(text: str) -> tuple[str, object]:
    """(name, new value) of a parameter_set event's text (parameter_set_text)."""
    name, rest = text.split(" = ", 1)
    return name, _json.loads(rest.rsplit(" (was ", 1)[0])
