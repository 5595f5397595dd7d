"""The simulator's safety envelope: whatever arrives on the actuation topic, the rod gets nothing
outside it. This is what keeps a stranger on the domain (or a controller gone
wrong) from driving a real arm beyond its limits; DDS Security is not available on the pip path.

Per control period, on the inputs the simulator applies:
  |m_c,e| <= m_c_max                         [N m]  every hinge
  |m_c,e - m_c,e(previous period)| <= m_c_rate_max  [N m per control period]
  |n_c,e| <= n_c_max (each component)        [N]
and an actuation whose chamber pressures lie outside [p_min, p_max] [Pa] is refused (the
pressures are what a real arm's valves would get). "auto" bounds come from the rod:
  m_c_max = 4 M_turn, m_c_rate_max = M_turn per period, M_turn = K_2 2 pi / l (the moment that
  bends the whole arm into one full turn); n_c_max = the axial stiffness K_1,axial (the force of
  100 % strain). "unlimited" turns a bound off (the undamped paper study needs the raw law).
What is clipped is reported (the sim node records an event for it).
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from soft_arm_common.errors import InputError, ParameterError
from soft_arm_common.schema import Param, Section
from soft_arm_model.rod_params import RodParams

SAFETY = Section("safety", (
    Param("m_c_max", "auto", "N m", "bound on |m_c| at every hinge", either=("auto", "unlimited"), low=0.0,
          low_open=True, any_type=True),
    Param("m_c_rate_max", "auto", "N m", "bound on the change of m_c per control period",
          either=("auto", "unlimited"), low=0.0, low_open=True, any_type=True),
    Param("n_c_max", "auto", "N", "bound on each component of n_c", either=("auto", "unlimited"), low=0.0,
          low_open=True, any_type=True),
    Param("p_min", -101325.0, "Pa", "lowest chamber pressure (gauge) an actuation may carry"),
    Param("p_max", 1.0e6, "Pa", "highest chamber pressure (gauge) an actuation may carry"),
), "The simulator's safety envelope on what it applies (safety.py)")


@dataclass(frozen=True)
class Envelope:
    m_c_max: float       # [N m]
    m_c_rate_max: float  # [N m] per control period
    n_c_max: float       # [N]
    p_min: float         # [Pa]
    p_max: float         # [Pa]

    @classmethod
    def from_scenario(cls, scenario) -> Envelope:
        """The envelope of a loaded scenario's `safety:` section on its rod."""
        return cls.of(SAFETY.merge(scenario.sections.get("safety")), scenario.sim.rod)

    @classmethod
    def of(cls, values: dict, rod: RodParams) -> Envelope:
        """The envelope of SAFETY's values for this rod ("auto" from the rod, "unlimited" = inf)."""
        turn = rod.k2 * 2.0 * math.pi / rod.length
        auto = {"m_c_max": 4.0 * turn, "m_c_rate_max": turn, "n_c_max": float(rod.k1[1])}

        def value(key):
            v = values[key]
            return auto[key] if v == "auto" else math.inf if v == "unlimited" else float(v)

        SAFETY.check(values)
        if not values["p_min"] < values["p_max"]:
            raise ParameterError(f"safety.p_min = {values['p_min']!r}: must be below safety.p_max = "
                                 f"{values['p_max']!r}")
        return cls(value("m_c_max"), value("m_c_rate_max"), value("n_c_max"), float(values["p_min"]),
                   float(values["p_max"]))

    def check_pressures(self, pressures: np.ndarray) -> None:
        """InputError naming the first chamber pressure outside [p_min, p_max]."""
        p = np.asarray(pressures, dtype=float).ravel()
        bad = np.flatnonzero(~((p >= self.p_min) & (p <= self.p_max)))
        if bad.size:
            i = int(bad[0])
            raise InputError(f"Actuation.pressures[{i}] = {p[i]:.6g} Pa: outside the safety envelope "
                             f"[{self.p_min:.6g}, {self.p_max:.6g}] Pa (safety.p_min, safety.p_max)")

    def clip(self, m_c, n_c, m_c_prev):
        """(m_c, n_c, what) within the envelope; what lists what was clipped ("" when nothing).
        m_c_prev: the m_c applied in the previous period (None before the first)."""
        what = []
        if m_c is not None:
            m = np.clip(m_c, -self.m_c_max, self.m_c_max)
            if m_c_prev is not None:
                m = np.clip(m, m_c_prev - self.m_c_rate_max, m_c_prev + self.m_c_rate_max)
            if not np.array_equal(m, m_c):
                k = int(np.argmax(np.abs(m - m_c)))
                what.append(f"m_c[{k}] = {m_c[k]:.6g} N m applied as {m[k]:.6g} "
                            f"({int(np.count_nonzero(m != m_c))} hinge(s); |m_c| <= {self.m_c_max:.6g}, "
                            f"change <= {self.m_c_rate_max:.6g} per period)")
                m_c = m   # else the caller's array itself, untouched
        if n_c is not None:
            n = np.clip(n_c, -self.n_c_max, self.n_c_max)
            if not np.array_equal(n, n_c):
                what.append(f"n_c: {int(np.count_nonzero(n != n_c))} component(s) beyond {self.n_c_max:.6g} N")
                n_c = n
        return m_c, n_c, "; ".join(what)
