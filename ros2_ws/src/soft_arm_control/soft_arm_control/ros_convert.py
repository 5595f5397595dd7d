"""soft_arm_msgs <-> controller core, with validation (InputError names the field and value)."""
from __future__ import annotations

import numpy as np
from soft_arm_sim.ros_convert import InputError, array, f64, set_time

from .targets import TargetSample

__all__ = ["InputError", "target_to_msg", "msg_to_target", "command_to_msg", "msg_to_command_arrays"]


def target_to_msg(msg, sample: TargetSample, s_nodes, step: int, t_ns: int):
    set_time(msg.header.stamp, t_ns)
    msg.header.frame_id = "base"
    msg.step = int(step)
    msg.s = f64(s_nodes)
    msg.p_y, msg.p_z = f64(sample.p[:, 0]), f64(sample.p[:, 1])
    msg.v_y, msg.v_z = f64(sample.p_t[:, 0]), f64(sample.p_t[:, 1])
    msg.a_y, msg.a_z = f64(sample.p_tt[:, 0]), f64(sample.p_tt[:, 1])
    return msg


def msg_to_target(msg, n: int) -> TargetSample:
    def pair(a, b):
        return np.stack([array(msg, a, n), array(msg, b, n)], axis=1)
    return TargetSample(pair("p_y", "p_z"), pair("v_y", "v_z"), pair("a_y", "a_z"))


def command_to_msg(msg, cmd, grid, step: int, t_ns: int):
    r = cmd.result
    set_time(msg.header.stamp, t_ns)
    msg.header.frame_id = "base"
    msg.step = int(step)
    msg.s, msg.s_theta = f64(grid.s_nodes), f64(grid.s_elements)
    msg.theta_star, msg.theta_star_t = f64(cmd.theta_star), f64(cmd.theta_star_t)
    msg.theta_star_tt = f64(cmd.theta_star_tt)
    msg.k_v_y, msg.k_v_z = f64(r.k_v[:, 0]), f64(r.k_v[:, 1])
    msg.residual, msg.residual_abs = float(r.residual_rel), float(r.residual_abs)
    msg.iterations, msg.solve_time = int(r.iterations), float(r.solve_time)
    msg.solver, msg.status, msg.message = r.solver, int(r.status), r.message
    return msg


def msg_to_command_arrays(msg, n: int):
    """(theta*, theta*_t, theta*_tt) each (N-1,) from an OuterLoopCommand."""
    return (array(msg, "theta_star", n - 1), array(msg, "theta_star_t", n - 1), array(msg, "theta_star_tt", n - 1))


def check_grid(msg, s_expected) -> None:
    s = np.frombuffer(msg.s, dtype=np.float64) if len(msg.s) else np.zeros(0)
    if s.shape != s_expected.shape or np.max(np.abs(s - s_expected)) > 1e-9 * max(1.0, float(s_expected[-1])):
        raise InputError(f"{type(msg).__name__}.s: grid with N = {s.size} "
                         f"[{s[0] if s.size else float('nan'):.6g} .. {s[-1] if s.size else float('nan'):.6g}] "
                         f"differs from this node's N = {s_expected.size} [0 .. {s_expected[-1]:.6g}]")
