"""A prescribed (open-loop) m_c(s, t), the simulator's input when no controller runs: a
scenario's `actuation:` section.

    {type: none} | {type: constant, m_c: 0.01} | {type: function, m_c: "0.01*sin(t)*(1-s)"}

m_c [N m] on the hinges; an expression is in s [m] and t [s] with numpy's sin, cos, exp, pi, ...
(vectorised; no other name is allowed).
"""
from __future__ import annotations

import numpy as np
from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section

ACTUATION = Section("actuation", (
    Param("type", "none", doc="none, constant (m_c everywhere) or function (an expression of s and t)",
          choices=("none", "constant", "function")),
    Param("m_c", 0.0, "N m", "constant: the value; function: an expression in s [m] and t [s]", any_type=True),
), "A prescribed open-loop m_c(s, t) (prescribed.py); read when no controller runs (run_scenario)")
_EXPR_NAMES = {k: getattr(np, k) for k in ("sin", "cos", "tan", "exp", "log", "sqrt", "abs", "tanh", "pi",
                                           "minimum", "maximum", "where", "ones_like", "zeros_like", "clip")}


def expression(text: str, where: str):
    """Compile an expression in s and t (numpy vectorised) into fn(s, t)."""
    try:
        code = compile(str(text), f"<{where}>", "eval")
    except SyntaxError as e:
        raise ParameterError(f"{where} = {text!r}: not a valid expression ({e.msg})") from None
    allowed = set(_EXPR_NAMES) | {"s", "t"}
    bad = [n for n in code.co_names if n not in allowed]
    if bad:
        raise ParameterError(f"{where} = {text!r}: unknown name(s) {bad}; allowed: s, t, {sorted(_EXPR_NAMES)}")

    def fn(s, t):
        return eval(code, {"__builtins__": {}}, {**_EXPR_NAMES, "s": s, "t": t})  # noqa: S307 (names checked)
    return fn


def moment_fn(section: dict | None):
    """The `actuation:` section as m_c(s, t) [N m], or None (type none). Unknown keys and a bad
    value are refused by name."""
    v = ACTUATION.check(ACTUATION.merge(section))
    if v["type"] == "none":
        return None
    if v["type"] == "constant":
        try:   # (YAML 1.1 reads 1e-3 as text)
            value = float(v["m_c"]) if not isinstance(v["m_c"], bool) else None
        except (TypeError, ValueError):
            value = None
        if value is None or not np.isfinite(value):
            raise ParameterError(f"actuation.m_c = {v['m_c']!r}: type constant needs a finite number [N m]")
        return lambda s, t: np.full_like(s, value)
    return expression((section or {}).get("m_c", "0*s"), "actuation.m_c")
