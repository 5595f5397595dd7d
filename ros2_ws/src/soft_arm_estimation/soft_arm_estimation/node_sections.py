"""The estimator node's parameters (ROS-free, for the graph's parameter file): the rod's grid (the
controller's rod model: the Cosserat EKF's model), the control period, the sensor's settings (its
clock: the samples a step waits for), the estimators', and for the Cosserat EKF the model's stepping
(sim.*'s substeps, cfl, lag and dead time, as the target node's response) and the initial state."""
from soft_arm_common.schema import Section
from soft_arm_common.sources import SOURCES
from soft_arm_common.timing import CONTROL_PERIOD, INITIAL_PARAM
from soft_arm_control.node_sections import RESPONSE
from soft_arm_model.rod_params import ROD
from soft_arm_sim.mocap import MOCAP

from .cosserat_ekf import COSSERAT_EKF
from .estimator import ESTIMATION
from .shape_fit import SHAPE_FIT

ESTIMATOR_OWN = Section("", (INITIAL_PARAM,), "The arm's initial state (as the simulator's): the Cosserat EKF's "
                        "initial mean, on its model")
ESTIMATOR_NODE_SECTIONS = (ROD, CONTROL_PERIOD, MOCAP, ESTIMATION, SHAPE_FIT, COSSERAT_EKF, RESPONSE, ESTIMATOR_OWN,
                           SOURCES)
