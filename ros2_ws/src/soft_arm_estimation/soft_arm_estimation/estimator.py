"""Which estimator a scenario runs (its `estimation:` section) and how it is built. ROS-free."""
from __future__ import annotations

import numpy as np
from soft_arm_common.schema import Param, Section

from .shape_fit import SHAPE_FIT, ShapeFitEstimator, ShapeFitSettings

METHODS = ("shape_fit",)

ESTIMATION = Section("estimation", (
    Param("enabled", False, doc="run the estimator (estimator_node) on the sensor model's markers (needs "
          "mocap.enabled); the controllers still read the true state"),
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
