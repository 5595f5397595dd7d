"""Rod parameters as frozen, validated dataclasses (SI units), and the scenario's `rod:` section
(ROD: defaults, units, rules) that builds them (rod_from_dict).

The planar model is paper eq. (task representation 2D). Its physical content is
    rho_sigma  [kg/m]    mass per unit length            (rho * sigma)
    rho_j      [kg m]    rotational inertia per length   (rho * J, about x)
    k1         [N]       diag(shear, axial) stiffness K_1 (local b_2, b_3)
    k2         [N m^2]   bending stiffness K_2
The paper's normalised constants are K_3 = K_1/(rho sigma), K_4 = K_2/(rho J) and
K_5 = K_1/(rho J). `RodParams.paper()` maps them onto the physical fields (see its docstring for
the reading of the scalar K_5 = 1.5) and `RodParams.physical()` derives everything from
material and cross-section data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

from soft_arm_common.errors import ParameterError
from soft_arm_common.schema import Param, Section

# The largest grid the simulator takes. Its explicit step shrinks as 1/N (the stability limit,
# stability.py), so one control period costs O(N^2): at N = 2001 a silicone arm (L = 0.25 m,
# E = 1 MPa, r = 1 cm) needs 1529 sub-steps per 5 ms and runs 19x slower than real time; N = 5000
# would be about 120x. ROD's n_nodes rule is made from it, and RodParams checks that rule.
MAX_NODES = 2001

ROD = Section("rod", (
    Param("model", "paper", doc="'paper': the normalised K_3, K_4, K_5; 'physical': from material data",
          choices=("paper", "physical")),
    Param("n_nodes", 11, doc="N: nodes of the grid (N - 1 elements)", integer=True, low=3, high=MAX_NODES,
          note="(MAX_NODES: a control period costs O(N^2) sub-step work)"),
    Param("length", 0.5, "m", "l: undeformed length", low=0.0, low_open=True),
    Param("gravity", (0.0, 0.0), "m/s^2", "(g_y, g_z); +z along the straight arm"),
    Param("k3", (1.0, 1.5), "m^2/s^2", "paper model: K_3 = K_1 / (rho sigma), (shear, axial)", low=0.0,
          low_open=True),
    Param("k4", 1.0, "m^2/s^2", "paper model: K_4 = K_2 / (rho J)", low=0.0, low_open=True),
    Param("k5", 1.5, "1/s^2", "paper model: K_5 = K_1 / (rho J), read as k5_reading says (a pair for matrix)",
          any_type=True, note="> 0 (each entry of a pair)"),
    Param("k5_reading", "proportional", doc="paper model: how the scalar K_5 is read (RodParams.paper)",
          choices=("proportional", "isotropic", "matrix")),
    Param("density", 1070.0, "kg/m^3", "physical model: rho", low=0.0, low_open=True),
    Param("youngs_modulus", 1.0e6, "Pa", "physical model: E", low=0.0, low_open=True),
    Param("poisson_ratio", 0.5, "-", "physical model: nu (G = E / (2 (1 + nu)))", low=-1.0, low_open=True,
          high=0.5),
    Param("radius", 0.01, "m", "physical model: solid circular cross-section", low=0.0, low_open=True),
    Param("viscous_linear", 0.0, "1/s", "viscous damping of V: force -c rho sigma V", low=0.0),
    Param("viscous_angular", 0.0, "1/s", "viscous damping of w: moment -c rho J w", low=0.0),
    Param("kelvin_voigt", 0.0, "s", "Kelvin-Voigt retardation time eta: n += eta K_1 q_t, m += eta K_2 u_t",
          low=0.0),
), "The rod (the rules are RodParams' own)")


def _require(cond: bool, name: str, value, rule: str) -> None:
    if not cond:
        raise ParameterError(f"{name} = {value!r}: {rule}")


def _finite(name: str, value: float) -> None:
    _require(isinstance(value, (int, float)) and math.isfinite(value), name, value, "must be a finite number")


@dataclass(frozen=True)
class Damping:
    """Optional material damping (all default to zero: the paper's undamped model).

    viscous_linear   [1/s]  distributed force  -viscous_linear * rho_sigma * V
    viscous_angular  [1/s]  distributed moment -viscous_angular * rho_j * w
    kelvin_voigt     [s]    retardation time eta: n += eta K_1 q_t, m += eta K_2 u_t
    """

    viscous_linear: float = 0.0
    viscous_angular: float = 0.0
    kelvin_voigt: float = 0.0

    def __post_init__(self):
        for f in fields(self):
            v = getattr(self, f.name)
            _finite(f"damping.{f.name}", v)
            _require(v >= 0.0, f"damping.{f.name}", v, "must be >= 0")


@dataclass(frozen=True)
class RodParams:
    """A uniform, initially straight planar Cosserat rod clamped at s = 0 and free at s = l.

    Discretisation (see rod.py): n_nodes nodes carry p and V; the n_nodes - 1 elements between
    them carry theta and w.
    """

    length: float                      # l [m]
    n_nodes: int                       # N >= 3
    rho_sigma: float                   # [kg/m]
    rho_j: float                       # [kg m]
    k1: tuple[float, float]            # (shear, axial) [N]
    k2: float                          # [N m^2]
    gravity: tuple[float, float] = (0.0, 0.0)   # (g_y, g_z) [m/s^2]; the paper's F = rho sigma g e_3
    damping: Damping = field(default_factory=Damping)
    # rho_j * K_5: the stiffness in the torque of the shear/stretch forces. None means k1 (the
    # only choice consistent with one elastic energy; see paper()).
    k1_torque: tuple[float, float] | None = None
    name: str = "custom"

    def __post_init__(self):
        ROD["n_nodes"].check(self.n_nodes, "n_nodes")
        for name in ("length", "rho_sigma", "rho_j", "k2"):
            v = getattr(self, name)
            _finite(name, v)
            _require(v > 0.0, name, v, "must be > 0")
        object.__setattr__(self, "k1", _pair("k1", self.k1, positive=True))
        object.__setattr__(self, "gravity", _pair("gravity", self.gravity, positive=False))
        if self.k1_torque is not None:
            object.__setattr__(self, "k1_torque", _pair("k1_torque", self.k1_torque, positive=True))
        _require(isinstance(self.damping, Damping), "damping", self.damping, "must be a Damping")

    @property
    def ds(self) -> float:
        """Element length [m]."""
        return self.length / (self.n_nodes - 1)

    @property
    def k1_t(self) -> tuple[float, float]:
        return self.k1 if self.k1_torque is None else self.k1_torque

    def with_nodes(self, n_nodes: int) -> RodParams:
        from dataclasses import replace

        return replace(self, n_nodes=n_nodes)

    # --- constructors -----------------------------------------------------------------------
    @classmethod
    def paper(cls, n_nodes: int = 11, length: float = 0.5, k3=(1.0, 1.5), k4: float = 1.0, k5=1.5,
              k5_reading: str = "proportional", gravity=(0.0, 0.0), damping: Damping | None = None) -> RodParams:
        """The paper's normalised rod (Section IV: l = 0.5, K_3 = diag[1, 1.5], K_4 = 1, K_5 = 1.5).

        Mass is normalised: rho_sigma = 1 kg/m, so k1 = K_3 in N. K_5 = K_1/(rho J) is a 2x2
        matrix but the paper quotes a scalar. Readings (k5_reading):
          "proportional" (default): K_5 = (sigma/J) K_3, the only form that follows from one
             rod (K_1 enters both equations). The scalar is K_5's axial entry: sigma/J =
             K_5 / K_3[axial] = 1, so K_5 = diag[1, 1.5], rho_j = 1, and the model conserves energy.
          "isotropic": K_5 = 1.5 I taken literally (rho_j as above). The torque then uses a shear
             stiffness that differs from the force's, so there is no conserved energy.
          "matrix": k5 is a pair (K_5[shear], K_5[axial]); rho_j from the axial entry.
        """
        k3 = _pair("k3", k3, positive=True)
        _finite("k4", k4)
        _require(k4 > 0, "k4", k4, "must be > 0")
        if k5_reading in ("proportional", "isotropic"):
            _finite("k5", k5)
            _require(k5 > 0, "k5", k5, "must be > 0")
            sigma_over_j = k5 / k3[1]
            k5_pair = (k5 * k3[0] / k3[1], k5) if k5_reading == "proportional" else (k5, k5)
        elif k5_reading == "matrix":
            k5_pair = _pair("k5", k5, positive=True)
            sigma_over_j = k5_pair[1] / k3[1]
        else:
            raise ParameterError(f"k5_reading = {k5_reading!r}: must be 'proportional', 'isotropic' or 'matrix'")
        rho_sigma = 1.0
        rho_j = rho_sigma / sigma_over_j
        k1 = k3  # times rho_sigma = 1
        k1_torque = (rho_j * k5_pair[0], rho_j * k5_pair[1])
        consistent = all(math.isclose(a, b, rel_tol=1e-12) for a, b in zip(k1_torque, k1, strict=True))
        return cls(length=length, n_nodes=n_nodes, rho_sigma=rho_sigma, rho_j=rho_j, k1=k1, k2=k4 * rho_j,
                   gravity=gravity, damping=damping or Damping(), k1_torque=None if consistent else k1_torque,
                   name=f"paper-{k5_reading}")

    @classmethod
    def physical(cls, n_nodes: int, length: float, density: float, youngs_modulus: float,
                 radius: float | None = None, area: float | None = None, second_moment: float | None = None,
                 shear_modulus: float | None = None, poisson_ratio: float | None = 0.5,
                 shear_coefficient: float | None = None, gravity=(0.0, -9.81),
                 damping: Damping | None = None, name: str = "physical") -> RodParams:
        """Derive the rod from material and cross-section data.

        Cross-section: `radius` (solid circle) or `area` and `second_moment`.
        Shear: `shear_modulus`, or G = E / (2 (1 + poisson_ratio)). The shear coefficient
        defaults to Cowper's value for a solid circle, 6 (1 + nu) / (7 + 6 nu).
        """
        for name_, v in (("density", density), ("youngs_modulus", youngs_modulus), ("length", length)):
            _finite(name_, v)
            _require(v > 0, name_, v, "must be > 0")
        if radius is not None:
            _finite("radius", radius)
            _require(radius > 0, "radius", radius, "must be > 0")
            _require(area is None and second_moment is None, "area", area, "give radius or area+second_moment")
            area, second_moment = math.pi * radius**2, math.pi * radius**4 / 4.0
        else:
            _require(area is not None and second_moment is not None, "radius", radius,
                     "give radius, or area and second_moment")
            for name_, v in (("area", area), ("second_moment", second_moment)):
                _finite(name_, v)
                _require(v > 0, name_, v, "must be > 0")
        if shear_modulus is None:
            _finite("poisson_ratio", poisson_ratio)
            _require(-1.0 < poisson_ratio <= 0.5, "poisson_ratio", poisson_ratio, "must be in (-1, 0.5]")
            shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio))
        _finite("shear_modulus", shear_modulus)
        _require(shear_modulus > 0, "shear_modulus", shear_modulus, "must be > 0")
        nu = poisson_ratio if poisson_ratio is not None else youngs_modulus / (2 * shear_modulus) - 1
        if shear_coefficient is None:
            shear_coefficient = 6.0 * (1.0 + nu) / (7.0 + 6.0 * nu)
        _finite("shear_coefficient", shear_coefficient)
        _require(shear_coefficient > 0, "shear_coefficient", shear_coefficient, "must be > 0")
        return cls(length=length, n_nodes=n_nodes, rho_sigma=density * area, rho_j=density * second_moment,
                   k1=(shear_coefficient * shear_modulus * area, youngs_modulus * area),
                   k2=youngs_modulus * second_moment, gravity=gravity, damping=damping or Damping(), name=name)

    @classmethod
    def silicone(cls, n_nodes: int = 51, youngs_modulus: float = 1.0e6, **kw) -> RodParams:
        """Realistic silicone arm: L = 0.5 m, r = 1 cm, rho = 1070 kg/m^3, nu = 0.5, g = 9.81 m/s^2."""
        kw.setdefault("gravity", (0.0, -9.81))
        return cls.physical(n_nodes=n_nodes, length=0.5, density=1070.0, youngs_modulus=youngs_modulus,
                            radius=0.01, poisson_ratio=0.5, name=f"silicone-E{youngs_modulus:g}", **kw)


def _pair(name: str, value, positive: bool) -> tuple[float, float]:
    try:
        a, b = (float(x) for x in value)
    except (TypeError, ValueError):
        raise ParameterError(f"{name} = {value!r}: must be a pair of numbers") from None
    for i, v in enumerate((a, b)):
        _finite(f"{name}[{i}]", v)
        if positive:
            _require(v > 0, f"{name}[{i}]", v, "must be > 0")
    return (a, b)


def rod_from_dict(d: dict) -> RodParams:
    """A scenario's `rod:` section (or the rod.* parameters) as RodParams."""
    v = ROD.check(ROD.merge(d))
    damping = Damping(viscous_linear=v["viscous_linear"], viscous_angular=v["viscous_angular"],
                      kelvin_voigt=v["kelvin_voigt"])
    try:
        if v["model"] == "paper":
            return RodParams.paper(n_nodes=v["n_nodes"], length=v["length"], k3=v["k3"], k4=v["k4"], k5=v["k5"],
                                   k5_reading=v["k5_reading"], gravity=v["gravity"], damping=damping)
        return RodParams.physical(n_nodes=v["n_nodes"], length=v["length"], density=v["density"],
                                  youngs_modulus=v["youngs_modulus"], radius=v["radius"],
                                  poisson_ratio=v["poisson_ratio"], gravity=v["gravity"], damping=damping)
    except ParameterError as e:   # RodParams names its own field: say which section it is in
        raise ParameterError(f"rod.{e}") from None
