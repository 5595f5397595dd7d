"""Inner-loop node: RodState + OuterLoopCommand (same stamp) -> Actuation (m_c, eq. (m_c)).

  sub /soft_arm/state          soft_arm_msgs/RodState
  sub /soft_arm/outer_command  soft_arm_msgs/OuterLoopCommand
  pub /soft_arm/actuation      soft_arm_msgs/Actuation  (stamped with the state's stamp)
Parameters: rod.*, control_period, controller.inner.{k_u, k_theta, k_w, midpoint}.
"""
from __future__ import annotations

import sys
import time

import numpy as np
from soft_arm_msgs.msg import Actuation, OuterLoopCommand, RodState
from soft_arm_sim.counting import counted
from soft_arm_sim.grid import Grid
from soft_arm_sim.ros_convert import f64, msg_to_state, set_time
from soft_arm_sim.ros_params import declare_group, read_group, validating_callback

from .allocation import ALLOCATION_FIELDS, Allocator, allocate, geometry_from_section
from .gains import InnerLoopGains
from .inner_loop import InnerLoop
from .matching import StampMatcher
from .node_common import RELIABLE, ControllerNode, dataclass_defaults, spin
from .ros_convert import msg_to_command_arrays
from .setup_from_scenario import controller_settings

INNER_DEFAULTS = {**dataclass_defaults(InnerLoopGains), "midpoint": True}
# allocation.enabled = false: ideal m_c. Otherwise the chamber geometry of allocation.ALLOCATION_FIELDS.
# boundaries = [-1.0] means equal segments (ROS parameters cannot be empty arrays).
ALLOC_DEFAULTS = {"enabled": False, **{k: (tuple(v) if isinstance(v, list) else v)
                                       for k, v in ALLOCATION_FIELDS.items()}, "boundaries": (-1.0,)}


class InnerLoopNode(ControllerNode):
    def __init__(self, **kwargs):
        super().__init__("soft_arm_inner_loop", **kwargs)
        declare_group(self, "controller.inner", INNER_DEFAULTS)
        declare_group(self, "allocation", ALLOC_DEFAULTS)
        self.grid = Grid(self.rod.length, self.rod.n_nodes)
        self._apply(self._settings({}))
        self.add_on_set_parameters_callback(validating_callback(self._settings, self._apply))
        self.matcher = StampMatcher()
        self.pub = counted(self, Actuation, "/soft_arm/actuation", RELIABLE)
        self.create_subscription(RodState, "/soft_arm/state", self._on_state, RELIABLE)
        self.create_subscription(OuterLoopCommand, "/soft_arm/outer_command", self._on_command, RELIABLE)

    def _settings(self, overrides):
        """(controller settings, allocator or None); the chamber geometry is validated even when off."""
        settings = controller_settings({"inner": read_group(self, "controller.inner", INNER_DEFAULTS, overrides)})
        d = read_group(self, "allocation", ALLOC_DEFAULTS, overrides)
        enabled = d.pop("enabled")
        if list(d["boundaries"]) == [-1.0]:
            d.pop("boundaries")
        allocator = Allocator(geometry_from_section(d, self.rod.length), self.grid)
        return settings, allocator if enabled else None

    def _apply(self, settings_and_allocator):
        settings, self.allocator = settings_and_allocator
        self.inner = InnerLoop(self.rod, settings.inner, self.control_period, settings.midpoint)

    def _on_state(self, msg: RodState):
        self.on_pair_input(msg, "left", lambda m: (m.step, msg_to_state(m, self.rod.n_nodes)))

    def _on_command(self, msg: OuterLoopCommand):
        self.on_pair_input(msg, "right", lambda m: msg_to_command_arrays(m, self.rod.n_nodes))

    def on_pair(self, stamp: int, step_state, command):
        (step, st), (th, th_t, th_tt) = step_state, command
        t0 = time.perf_counter()
        m_c = self.inner.m_c(st.p, st.theta, st.omega, th, th_t, th_tt, v=st.v)
        out = Actuation(step=step, s_m=f64(self.grid.s_hinges), m_c_design=f64(m_c), m_c=f64(m_c),
                        n_segments=0, n_chambers=0, status=Actuation.STATUS_OK)
        if self.allocator is not None:
            a = allocate(self.allocator, m_c)
            out.m_c = f64(a.m_c)
            out.s_n = f64(self.grid.s_elements)
            out.n_c_2, out.n_c_3 = f64(a.n_c[:, 0]), f64(a.n_c[:, 1])
            out.n_segments, out.n_chambers = a.pressures.shape
            out.pressures = f64(a.pressures.ravel())
            out.saturated = a.saturated.ravel().tobytes()
            out.allocation_residual, out.allocation_residual_rel = a.residual, a.residual_rel
            if a.saturated.any():
                out.status = Actuation.STATUS_SATURATED
                out.message = f"{int(np.count_nonzero(a.saturated))} chamber(s) at a pressure bound"
        set_time(out.header.stamp, stamp)
        out.header.frame_id = "base"
        out.compute_time = time.perf_counter() - t0
        self.last_output = out
        self.pub.publish(out)


def main(argv=None):
    return spin(InnerLoopNode, argv)


if __name__ == "__main__":
    sys.exit(main())
