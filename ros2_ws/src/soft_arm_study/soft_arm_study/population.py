"""A population of planar soft arms (Step 16), seeded: arm i of seed s is the same in every
population of that seed, whatever its size. Each arm is a complete scenario (physical model,
chambers, gravity, damping, control rate, actuator lag and a mismatched controller model) for
each of its tasks. The ranges, the resolution rule and the criteria: docs/population.md.

    scripts/with_env.sh python -m soft_arm_study.population --seed 16 --index 3 --task static > arm.yaml
"""
from __future__ import annotations

import argparse
import math
import sys
from dataclasses import asdict, dataclass

import numpy as np
from soft_arm_common.errors import ParameterError

G = 9.81                   # [m/s^2]
ORIENTATIONS = ("hanging", "sideways", "upright")
RATES = (50, 100, 200)     # [Hz] control rates
# task -> (target type, program content [Hz] or None, run length [s]); static runs 30 s for growth
TASKS = {"static": ("pressure_pattern", None, 30.0),
         "program_0.5": ("pressure_program", 0.5, 10.0),
         "program_1": ("pressure_program", 1.0, 10.0)}
TARGET_FRACTION = 0.6      # targets within 60 % of the chambers' bounds
STANDING = 0.7             # upright only where L < STANDING * the self-buckling length
ELEMENT_PER_RADIUS = 1.5   # resolution rule: ds <= 1.5 r ...
ELEMENTS_PER_SEGMENT = 3   # ... and at least 3 elements a segment
MAX_ELEMENTS = 60


def buckling_length(youngs_modulus: float, density: float, radius: float, g: float = G) -> float:
    """[m] Greenhill's self-buckling length of a clamped-free solid rod of circular section under
    its own weight: (7.837 E I / (rho g A))^(1/3), I / A = r^2 / 4."""
    return (7.837 * youngs_modulus * radius**2 / (4.0 * density * g)) ** (1.0 / 3.0)


def n_nodes_for(length: float, radius: float, n_segments: int) -> int:
    """The resolution rule: N - 1 = max(ceil(L / (1.5 r)), 3 n_seg) elements, at most 60."""
    return min(max(math.ceil(length / (ELEMENT_PER_RADIUS * radius)), ELEMENTS_PER_SEGMENT * n_segments),
               MAX_ELEMENTS) + 1


@dataclass(frozen=True)
class Arm:
    """One arm of the population, in SI units."""

    seed: int
    index: int
    youngs_modulus: float   # [Pa]
    density: float          # [kg/m^3]
    poisson_ratio: float    # [-]
    radius: float           # [m]
    length: float           # [m]
    n_nodes: int
    n_segments: int
    offset: float           # [m] chambers at +-offset from the axis
    area: float             # [m^2] each chamber's
    p_max: float            # [Pa] gauge
    p_min: float            # [Pa] gauge: 0, or vacuum
    orientation: str
    viscous: float          # [1/s] viscous damping (linear and angular)
    kelvin_voigt: float     # [s]
    rate: int               # [Hz] control rate
    actuator_tau: float     # [s] first-order lag
    model_e_ratio: float    # the controller model's E / the arm's
    model_rho_ratio: float  # the controller model's rho / the arm's
    target_seed: int

    @property
    def gravity(self) -> list:
        """(g_y, g_z) [m/s^2]: +z runs along the straight arm from its base."""
        return {"hanging": [0.0, G], "sideways": [G, 0.0], "upright": [0.0, -G]}[self.orientation]

    def labels(self) -> dict:
        """The arm's columns in a study's table (and the groups of its report)."""
        d = asdict(self)
        d["arm"] = d.pop("index")
        d.pop("seed")
        d["vacuum"] = self.p_min < 0
        d["slenderness"] = self.length / self.radius
        d["damping_decade"] = int(math.floor(math.log10(self.viscous)))
        d["model_e_error"] = self.model_e_ratio - 1.0
        return d

    def scenario(self, task: str = "static") -> dict:
        """The arm's complete scenario for a task of TASKS."""
        if task not in TASKS:
            raise ParameterError(f"task = {task!r}: must be one of {', '.join(TASKS)}")
        kind, content, duration = TASKS[task]
        target = {"type": kind, "fraction": TARGET_FRACTION, "seed": self.target_seed}
        if content is not None:
            target.update(frequency=content, duration=duration)
        return {
            "name": f"arm_{self.seed}_{self.index}_{task}",
            "description": f"population arm {self.index} of seed {self.seed} ({self.orientation}), task {task}",
            "rod": {"model": "physical", "n_nodes": self.n_nodes, "length": self.length, "density": self.density,
                    "youngs_modulus": self.youngs_modulus, "poisson_ratio": self.poisson_ratio,
                    "radius": self.radius, "gravity": self.gravity, "viscous_linear": self.viscous,
                    "viscous_angular": self.viscous, "kelvin_voigt": self.kelvin_voigt},
            "sim": {"control_period": 1.0 / self.rate, "duration": duration, "actuator_tau": self.actuator_tau},
            "initial": {"type": "static"},
            "target": target,
            "controller": {"law": "physical",
                           "model": {"youngs_modulus": self.model_e_ratio * self.youngs_modulus,
                                     "density": self.model_rho_ratio * self.density}},
            "allocation": {"n_segments": self.n_segments, "offsets": [self.offset, -self.offset],
                           "areas": [self.area, self.area], "p_min": self.p_min, "p_max": self.p_max,
                           "n_c_mode": "design", "pressure_weight": 1.0e-6},
        }


def draw_arm(seed: int, index: int) -> Arm:
    """Arm `index` of the population of `seed` (its own generator: numpy's SeedSequence of the pair)."""
    rng = np.random.default_rng([seed, index])
    orientation = ORIENTATIONS[int(rng.integers(3))]
    for _ in range(10000):   # geometry and material, redrawn until L/r fits (and, upright, the arm stands)
        e = float(math.exp(rng.uniform(math.log(0.05e6), math.log(2.0e6))))
        rho = float(rng.uniform(1000.0, 1250.0))
        r, length = float(rng.uniform(0.005, 0.025)), float(rng.uniform(0.15, 0.6))
        if not 10.0 <= length / r <= 60.0:
            continue
        if orientation == "upright" and length >= STANDING * buckling_length(e, rho, r):
            continue
        break
    else:   # pragma: no cover (the acceptance rate is far above 1e-4)
        raise RuntimeError(f"arm {index} of seed {seed}: no geometry accepted")
    n_seg = int(rng.integers(3, 11))
    offset = float(rng.uniform(0.3, 0.8)) * r
    # A circular chamber of radius a at offset d fits the section with a wall on both sides: it
    # stays off the axis (a < d, so the two do not meet) and inside the rod (a < r - d).
    a = float(rng.uniform(0.4, 0.8)) * min(offset, r - offset)
    vacuum = bool(rng.random() < 0.5)
    return Arm(seed=seed, index=index, youngs_modulus=e, density=rho, poisson_ratio=float(rng.uniform(0.45, 0.5)),
               radius=r, length=length, n_nodes=n_nodes_for(length, r, n_seg), n_segments=n_seg, offset=offset,
               area=math.pi * a * a, p_max=float(rng.uniform(20e3, 150e3)),
               p_min=-float(rng.uniform(20e3, 80e3)) if vacuum else 0.0, orientation=orientation,
               viscous=float(math.exp(rng.uniform(math.log(0.05), math.log(2.0)))),
               kelvin_voigt=float(rng.uniform(0.0, 2e-4)), rate=RATES[int(rng.integers(3))],
               actuator_tau=float(rng.uniform(0.01, 0.06)), model_e_ratio=float(rng.uniform(0.8, 1.2)),
               model_rho_ratio=float(rng.uniform(0.9, 1.1)), target_seed=int(rng.integers(2**31)))


def population(seed: int, size: int) -> list[Arm]:
    return [draw_arm(seed, i) for i in range(size)]


def main(argv=None) -> int:
    import yaml

    ap = argparse.ArgumentParser(prog="python -m soft_arm_study.population",
                                 description="print one arm of the population as a scenario (YAML)")
    ap.add_argument("--seed", type=int, default=16)
    ap.add_argument("--index", type=int, default=0)
    ap.add_argument("--task", default="static", help=", ".join(TASKS))
    args = ap.parse_args(argv)
    try:
        if args.seed < 0 or args.index < 0:
            raise ParameterError(f"--seed {args.seed} --index {args.index}: must be >= 0")
        sys.stdout.write(yaml.safe_dump(draw_arm(args.seed, args.index).scenario(args.task), sort_keys=False))
    except ParameterError as e:
        print(f"population: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
