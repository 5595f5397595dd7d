"""The estimator node's parameters (ROS-free, for the graph's parameter file): the rod's grid,
the control period, the sensor's settings (its clock: the samples a step waits for), and the
estimator's."""
from soft_arm_common.sources import SOURCES
from soft_arm_common.timing import CONTROL_PERIOD
from soft_arm_model.rod_params import ROD
from soft_arm_sim.mocap import MOCAP

from .estimator import ESTIMATION
from .shape_fit import SHAPE_FIT

ESTIMATOR_NODE_SECTIONS = (ROD, CONTROL_PERIOD, MOCAP, ESTIMATION, SHAPE_FIT, SOURCES)
