"""The parameter schema engine: rule texts, checks naming the field and the value, casting of
scenario values, unknown keys, and dataclass fields as schema entries."""
from dataclasses import dataclass, field

import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section, check_fields, from_dataclass, markdown_table, spec


def test_rule_texts_say_the_constraint():
    assert Param("a", 1.0, low=0.0).rule == "must be >= 0"
    assert Param("a", 1.0, low=0.0, low_open=True, high=1.0).rule == "must be in (0, 1]"
    assert Param("a", "auto", either=("auto",), integer=True, low=1).rule == "must be 'auto' or an integer >= 1"
    assert Param("a", "x", choices=("x", "y")).rule == "must be one of 'x', 'y'"
    assert Param("a", 0.0, low=0.0, note="(0: off)").rule == "must be >= 0 (0: off)"
    assert Param("a", 0.0).rule == ""


@pytest.mark.parametrize("param, value, text", [
    (Param("k", 1.0, low=0.0, low_open=True), 0.0, "x.k = 0.0: must be > 0"),
    (Param("k", 1.0, low=0.0, low_open=True), float("nan"), "x.k = nan: must be > 0"),
    (Param("k", 1.0, low=0.0, low_open=True), True, "x.k = True: must be > 0"),
    (Param("k", 1.0, low=0.0, low_open=True), "fast", "x.k = 'fast': must be > 0"),
    (Param("n", 10, integer=True, low=1), 2.5, "x.n = 2.5: must be an integer >= 1"),
    (Param("m", "a", choices=("a", "b")), "c", "x.m = 'c': must be one of 'a', 'b'"),
    (Param("g", (1.0, 1.0), low=0.0, low_open=True), (1.0, -4.0), "x.g[1] = -4.0: must be > 0"),
])
def test_check_names_the_field_and_the_value(param, value, text):
    with pytest.raises(ParameterError) as e:
        Section("x", (param,)).check({param.name: value})
    assert str(e.value) == text


def test_values_that_satisfy_the_rule_pass():
    s = Section("x", (Param("k", 1.0, low=0.0, low_open=True), Param("s", "auto", either=("auto",), integer=True,
                                                                     low=1)))
    assert s.check({"k": 1e-9, "s": "auto"}) == {"k": 1e-9, "s": "auto"}
    s.check({"s": 3})


def test_merge_casts_scenario_values_and_refuses_unknown_keys():
    s = Section("rod", (Param("length", 0.5), Param("gravity", (0.0, 0.0)), Param("n", 11), Param("on", False),
                        Param("name", "x")))
    v = s.merge({"length": "5.0e-1", "gravity": 9.81, "n": 21, "on": True, "name": 3})
    assert v == {"length": 0.5, "gravity": (9.81, 9.81), "n": 21, "on": True, "name": "3"}
    assert s.merge({"gravity": [0, 1]})["gravity"] == (0.0, 1.0)
    with pytest.raises(ParameterError, match=r"rod: unknown field\(s\) \['bogus'\]; known: \["):
        s.merge({"bogus": 1})
    with pytest.raises(ParameterError, match=r"rod.length = \[1, 2\]: must be a number"):
        s.merge({"length": [1, 2]})
    with pytest.raises(ParameterError, match="rod.on = 'yes': must be true or false"):
        s.merge({"on": "yes"})
    with pytest.raises(ParameterError, match="rod: must be a mapping"):
        s.merge([1, 2])


def test_to_ros_writes_lists_and_replaces_an_empty_array_by_the_default():
    s = Section("a", (Param("b", (-1.0,)), Param("g", (0.0, 1.0))))
    assert s.to_ros({"b": []}) == {"b": [-1.0], "g": [0.0, 1.0]}


@dataclass(frozen=True)
class Gains:
    """Example gains."""

    k: float = field(default=2.0, metadata=spec("1/s", "a gain", dynamic=True, low=0.0, low_open=True))
    free: float = 1.0

    def __post_init__(self):
        check_fields(self)


def test_dataclass_fields_are_schema_entries_and_validate_instances():
    sec = from_dataclass(Gains, "ctl", extra=(Param("mode", "a", choices=("a",)),))
    assert sec.names() == ["k", "free", "mode"] and sec.defaults() == {"k": 2.0, "free": 1.0, "mode": "a"}
    assert sec["k"].unit == "1/s" and sec["k"].dynamic and not sec["mode"].dynamic
    assert sec.dynamic() == {"ctl.k"}
    with pytest.raises(ParameterError, match="k = -1.0: must be > 0"):
        Gains(k=-1.0)
    table = markdown_table(sec)
    assert "| `ctl.k` | `2` | 1/s | must be > 0 | dynamic | a gain |" in table
    assert "| `ctl.mode` | `'a'` | - | must be one of 'a' | read-only |  |" in table
