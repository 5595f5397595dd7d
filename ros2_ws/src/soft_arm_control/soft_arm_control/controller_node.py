"""What the controller-side nodes share: the rod model (rod.*) and control_period, read-only;
stamp pairing of two inputs, and the checks every state and target goes through."""
from __future__ import annotations

from soft_arm_common import names
from soft_arm_common.convert import InputError, check_grid, command_fields, stamp_to_ns, state_fields, target_fields
from soft_arm_common.node import SoftArmNode
from soft_arm_common.timing import CONTROL_PERIOD
from soft_arm_model.grid import Grid
from soft_arm_model.rod import RodKinematics
from soft_arm_model.rod_params import ROD, rod_from_dict
from soft_arm_msgs.msg import RodState, StateEstimate

from .matching import StampMatcher
from .node_sections import STATE_INPUT
from .targets import TargetSample, check_envelope


class ControllerNode(SoftArmNode):
    """Declares rod.* and control_period; pairs a left input (the state, or the clock for the
    target node) with a right one of the same stamp and calls on_pair(stamp, left, right)."""

    def __init__(self, name: str, sections, **kwargs):
        """sections: all the node declares, rod.* and control_period first (parameters.py)."""
        super().__init__(name, sections, **kwargs)
        self.rod = rod_from_dict(self.values(ROD))
        self.control_period = CONTROL_PERIOD.check(self.values(CONTROL_PERIOD))["control_period"]
        self.dt_ns = round(self.control_period * 1e9)
        self.grid = Grid(self.rod.length, self.rod.n_nodes)
        self.matcher = StampMatcher()
        self.last_stamp = -1
        self.last_output = None   # the message published for last_stamp
        self.pub = None           # the node's output publisher (republished for a repeated stamp)

    def sim_time_ns(self) -> int:
        return max(self.last_stamp, 0)

    def state_input(self, callback) -> None:
        """The lockstep state input (state_source): RodState on state from the simulator, or the
        RodState inside a StateEstimate on state_estimate from the estimator (Step 18)."""
        if self.values(STATE_INPUT)["state_source"] == "estimator":
            self.lockstep_input(StateEstimate, names.STATE_ESTIMATE, lambda msg: callback(msg.state),
                                (names.ESTIMATOR_NODE,))
        else:
            self.lockstep_input(RodState, names.STATE, callback, (names.SIM,))

    # --- conversions of the inputs --------------------------------------------------------------
    def state_of(self, msg) -> tuple[int, RodKinematics]:
        p, v, theta, omega = state_fields(msg, self.rod.n_nodes)
        return int(msg.step), RodKinematics(p, v, theta, omega, stamp_to_ns(msg.header.stamp) * 1e-9)

    def target_of(self, msg) -> TargetSample:
        sample = TargetSample(*target_fields(msg, self.rod.n_nodes))
        check_envelope(sample, self.rod.length)
        return sample

    def command_of(self, msg):
        return command_fields(msg, self.rod.n_nodes)

    # --- pairing ------------------------------------------------------------------------------
    def step_matches(self, msg, stamp: int) -> bool:
        """A message's step must be its stamp divided by the control period (the graph's clock)."""
        if int(msg.step) * self.dt_ns != stamp:
            self.reject(f"{type(msg).__name__}.step = {int(msg.step)} does not match its stamp {stamp} ns "
                        f"(control_period {self.control_period} s)", stamp)
            return False
        return True

    def on_pair_input(self, msg, side: str, convert) -> None:
        """Validate one input and hand it to the matcher; `convert(msg)` turns the message into
        core objects (raising InputError). States must also be fresh (see fresh())."""
        stamp = stamp_to_ns(msg.header.stamp)
        if side == "left" and (not self.step_matches(msg, stamp) or not self.fresh(stamp, type(msg).__name__)):
            return
        try:
            check_grid(msg, self.grid.s_nodes)
            item = convert(msg)
        except InputError as e:
            self.reject(str(e), stamp)
            return
        (self.matcher.put_left if side == "left" else self.matcher.put_right)(stamp, item)
        pair = self.matcher.pop_pair(stamp)
        if pair is not None:
            self.last_stamp = stamp
            self.on_pair(stamp, *pair)

    def on_pair(self, stamp: int, left, right) -> None:
        raise NotImplementedError

    def fresh(self, stamp: int, what: str) -> bool:
        """True for a stamp newer than the last one acted on. The same stamp again (the simulator
        re-offers a state when a command went missing) gets the cached answer republished; older
        stamps are rejected as stale or out of order."""
        if stamp == self.last_stamp and self.last_output is not None:
            self.pub.publish(self.last_output)
            return False
        if stamp <= self.last_stamp:
            self.reject(f"{what} stamp {stamp} ns is older than the last processed {self.last_stamp} ns "
                        f"(stale or out of order)", stamp)
            return False
        return True
