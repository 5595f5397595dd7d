"""Which estimator a scenario runs (its `estimation:` section), how it is built, and the sensor and
the estimator in one process (Observer: the in-process loop's, as mocap_node and estimator_node
run them in the graph). ROS-free."""
from __future__ import annotations

import numpy as np
from soft_arm_common.schema import Param, Section
from soft_arm_sim.mocap import MocapSensor, mocap_settings

from .shape_fit import SHAPE_FIT, ShapeFitEstimator, ShapeFitSettings

METHODS = ("shape_fit",)

ESTIMATION = Section("estimation", (
    Param("enabled", False, doc="run the estimator (estimator_node) on the sensor model's markers (the sensor "
          "model, mocap.*, runs with it)"),
    Param("feedback", True, doc="the controllers read the estimate instead of the simulator's true state (false: "
          "the estimator runs beside the loop, which reads the true state)"),
    Param("method", "shape_fit", doc="shape_fit: a Kirchhoff fit of the markers with a Kalman filter on its "
          "coefficients (shape_fit.py)", choices=METHODS),
    Param("wait", 1.0, "s", "in lockstep, how long (wall time) the node waits for a sample the sensor's clock "
          "says is delivered by a step, before it estimates that step without it (with an event)", low=0.0,
          low_open=True),
), "The state estimator (soft_arm_estimation/estimator.py)")


def estimator_of(method: str, shape_fit: dict | None, s_nodes: np.ndarray, s_markers: np.ndarray):
    """The estimator `method` with its settings (estimation.shape_fit.*) on nodes at s_nodes (N,)
    [m] and markers at s_markers (K,) [m]."""
    if method == "shape_fit":
        return ShapeFitEstimator(ShapeFitSettings(**SHAPE_FIT.merge(shape_fit)), s_nodes, s_markers)
    raise ValueError(f"estimation.method = {method!r}: must be one of {', '.join(METHODS)}")


def estimation_settings(section: dict | None) -> dict:
    """The `estimation:` section's own values (enabled, method, wait), checked, and its shape_fit:
    checked too (ParameterError naming the field)."""
    d = dict(section or {})
    shape_fit = d.pop("shape_fit", None)
    out = ESTIMATION.check(ESTIMATION.merge(d))
    ShapeFitSettings(**SHAPE_FIT.merge(shape_fit, "estimation.shape_fit"))
    return out


def estimation_in_loop(sections: dict) -> bool:
    """Whether a scenario's controllers read the estimate (estimation.enabled and .feedback)."""
    own = estimation_settings(sections.get("estimation"))
    return bool(own["enabled"] and own["feedback"])


class Observer:
    """What a lab measures and estimates of the arm, in one process: the sensor model (MocapSensor)
    on the true centreline and the scenario's estimator on its samples, in the order the graph's
    mocap_node and estimator_node run them (the estimate of the state at t uses exactly the samples
    delivered by t, oldest first). `observe(t, p)` with the true centreline p (N, 2) [m] of the
    state at t [s] gives the estimate at t (a ShapeEstimate: p, v, theta, omega on the grid)."""

    def __init__(self, mocap: dict | None, estimation: dict | None, s_nodes: np.ndarray):
        sensor = mocap_settings(mocap)
        own = estimation_settings(estimation)
        self.sensor = MocapSensor(sensor, s_nodes)
        self.method = own["method"]
        self.estimator = estimator_of(self.method, (estimation or {}).get("shape_fit"), np.asarray(s_nodes, float),
                                      self.sensor.s)
        self.samples: list = []   # every sample delivered, in order (MocapSample)

    @classmethod
    def from_sections(cls, sections: dict, s_nodes: np.ndarray) -> Observer:
        return cls(sections.get("mocap"), sections.get("estimation"), s_nodes)

    def observe(self, t: float, p: np.ndarray):
        self.sensor.sample(t, p)
        for sample in self.sensor.ready(t):
            self.estimator.update(sample.t, sample.p, sample.visible, sample.noise)
            self.samples.append(sample)
        return self.estimator.estimate(t)
