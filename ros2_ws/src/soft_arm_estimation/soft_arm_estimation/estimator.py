"""Which estimator a scenario runs (its `estimation:` section), how it is built, and the sensor and
the estimator in one process (Observer: the in-process loop's, as mocap_node and estimator_node
run them in the graph). ROS-free."""
from __future__ import annotations

import numpy as np
from soft_arm_common.schema import Param, Section
from soft_arm_sim.config import SIM
from soft_arm_sim.mocap import MocapSensor, mocap_settings

from .cosserat_ekf import COSSERAT_EKF, CosseratEKF, CosseratEKFSettings, model_simulator
from .shape_fit import SHAPE_FIT, ShapeFitEstimator, ShapeFitSettings

METHODS = ("shape_fit", "cosserat_ekf")
SUBSECTIONS = ("shape_fit", "cosserat_ekf")   # the estimators' own settings: estimation.<method>.*

ESTIMATION = Section("estimation", (
    Param("enabled", False, doc="run the estimator (estimator_node) on the sensor model's markers (the sensor "
          "model, mocap.*, runs with it)"),
    Param("feedback", True, doc="the controllers read the estimate instead of the simulator's true state (false: "
          "the estimator runs beside the loop, which reads the true state)"),
    Param("method", "cosserat_ekf", doc="shape_fit: a Kirchhoff fit of the markers with a Kalman filter on its "
          "coefficients (shape_fit.py); cosserat_ekf: the EKF on the controller's Cosserat rod model, driven by the "
          "commands sent (cosserat_ekf.py)", choices=METHODS),
    Param("wait", 1.0, "s", "in lockstep, how long (wall time) the node waits for a sample the sensor's clock "
          "says is delivered by a step, before it estimates that step without it (with an event)", low=0.0,
          low_open=True),
), "The state estimator (soft_arm_estimation/estimator.py)")


def estimator_of(method: str, sections: dict | None, s_nodes: np.ndarray, s_markers: np.ndarray, model=None):
    """The estimator `method` with its settings (sections: {"shape_fit": estimation.shape_fit.*,
    "cosserat_ekf": ...}) on nodes at s_nodes (N,) [m] and markers at s_markers (K,) [m]; the
    Cosserat EKF on `model`, a model Simulator (cosserat_ekf.model_simulator)."""
    sections = sections or {}
    if method == "shape_fit":
        return ShapeFitEstimator(ShapeFitSettings(**SHAPE_FIT.merge(sections.get("shape_fit"))), s_nodes, s_markers)
    if method == "cosserat_ekf":
        if model is None:
            raise ValueError("estimation.method = 'cosserat_ekf': needs the rod model's simulator")
        return CosseratEKF(CosseratEKFSettings(**COSSERAT_EKF.merge(sections.get("cosserat_ekf"))), model, s_markers)
    raise ValueError(f"estimation.method = {method!r}: must be one of {', '.join(METHODS)}")


def estimation_settings(section: dict | None) -> dict:
    """The `estimation:` section's own values (enabled, feedback, method, wait), checked, and the
    estimators' sections (shape_fit:, cosserat_ekf:) checked too (ParameterError naming the field)."""
    d = dict(section or {})
    subs = {k: d.pop(k, None) for k in SUBSECTIONS}
    out = ESTIMATION.check(ESTIMATION.merge(d))
    ShapeFitSettings(**SHAPE_FIT.merge(subs["shape_fit"], "estimation.shape_fit"))
    CosseratEKFSettings(**COSSERAT_EKF.merge(subs["cosserat_ekf"], "estimation.cosserat_ekf"))
    return out


def estimation_in_loop(sections: dict) -> bool:
    """Whether a scenario's controllers read the estimate (estimation.enabled and .feedback)."""
    own = estimation_settings(sections.get("estimation"))
    return bool(own["enabled"] and own["feedback"])


class Observer:
    """What a lab measures and estimates of the arm, in one process: the sensor model (MocapSensor)
    on the true centreline and the scenario's estimator on its samples, in the order the graph's
    mocap_node and estimator_node run them (the estimate of the state at t uses exactly the samples
    delivered by t, oldest first, and the commands sent before t). `observe(t, p)` with the true
    centreline p (N, 2) [m] of the state at t [s] gives the estimate at t (a ShapeEstimate: p, v,
    theta, omega on the grid); `apply(step, m_c, n_c)` tells it the command sent at a step."""

    def __init__(self, mocap: dict | None, estimation: dict | None, s_nodes: np.ndarray, model=None):
        self.sensor = MocapSensor(mocap_settings(mocap), s_nodes)
        self.method = estimation_settings(estimation)["method"]
        self.estimator = estimator_of(self.method, estimation, np.asarray(s_nodes, float), self.sensor.s, model)
        self.samples: list = []   # every sample delivered, in order (MocapSample)

    @classmethod
    def from_scenario(cls, scenario, s_nodes: np.ndarray) -> Observer:
        """The scenario's sensor and estimator; the Cosserat EKF on the controller's rod model."""
        d = scenario.sections
        model = None
        if estimation_settings(d.get("estimation"))["method"] == "cosserat_ekf":
            model = model_simulator(model_rod(d), scenario.sim.control_period, SIM.merge(d.get("sim")),
                                    scenario.initial)
        return cls(d.get("mocap"), d.get("estimation"), s_nodes, model)

    def apply(self, step: int, m_c=None, n_c=None) -> None:
        if getattr(self.estimator, "needs_commands", False):
            self.estimator.apply(step, m_c, n_c)

    def observe(self, t: float, p: np.ndarray):
        self.sensor.sample(t, p)
        for sample in self.sensor.ready(t):
            self.estimator.update(sample.t, sample.p, sample.visible, sample.noise)
            self.samples.append(sample)
        return self.estimator.estimate(t)


def model_rod(sections: dict) -> dict:
    """The rod model an estimator on the model uses: the controller's (controller.model), as the
    graph gives the estimator node."""
    from soft_arm_control.controller import controller_rod

    return controller_rod(sections.get("rod"), sections.get("controller"))
