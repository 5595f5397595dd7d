"""Message <-> array conversions (ROS-free: plain objects stand in for the messages' fields)."""
import array
from types import SimpleNamespace

import numpy as np
import pytest
from soft_arm_common.convert import InputError, actuation_fields, check_grid, state_fields, state_to_msg


class RodState(SimpleNamespace):
    """The fields of soft_arm_msgs/RodState (the real message is checked in tests/test_msgs.py)."""

    def __init__(self):
        super().__init__(header=SimpleNamespace(stamp=SimpleNamespace(sec=0, nanosec=0), frame_id=""), step=0,
                         s=[], s_theta=[], p_y=[], p_z=[], v_y=[], v_z=[], theta=[], omega=[], energy=0.0)


class Actuation(SimpleNamespace):
    def __init__(self, m_c, n_c_2=(), n_c_3=()):
        super().__init__(m_c=np.asarray(m_c, float), n_c_2=np.asarray(n_c_2, float), n_c_3=np.asarray(n_c_3, float))


def test_a_state_goes_through_a_message_bit_for_bit():
    rng = np.random.default_rng(1)
    grid = SimpleNamespace(s_nodes=np.linspace(0, 0.5, 6), s_elements=np.linspace(0.05, 0.45, 5))
    st = SimpleNamespace(p=rng.normal(size=(6, 2)), v=rng.normal(size=(6, 2)), theta=rng.normal(size=5),
                         omega=rng.normal(size=5))
    msg = state_to_msg(RodState(), st, grid, 7, 35_000_001, energy=1.5)
    assert isinstance(msg.p_y, array.array) and msg.step == 7 and msg.header.frame_id == "base"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 35_000_001)
    p, v, theta, omega = state_fields(msg, 6)
    for a, b in ((p, st.p), (v, st.v), (theta, st.theta), (omega, st.omega)):
        assert np.array_equal(a, b)
    check_grid(msg, grid.s_nodes)


def test_bad_fields_are_named_with_their_value():
    msg = state_to_msg(RodState(), SimpleNamespace(p=np.zeros((6, 2)), v=np.zeros((6, 2)), theta=np.zeros(5),
                                                   omega=np.zeros(5)),
                       SimpleNamespace(s_nodes=np.linspace(0, 0.5, 6), s_elements=np.zeros(5)), 0, 0)
    msg.theta = array.array("d", [0, 0, np.nan, 0, 0])
    with pytest.raises(InputError, match=r"RodState.theta\[2\] = nan: must be finite"):
        state_fields(msg, 6)
    msg.theta = array.array("d", [0.0] * 4)
    with pytest.raises(InputError, match="RodState.theta: length 4, expected 5"):
        state_fields(msg, 6)
    with pytest.raises(InputError, match=r"RodState.s: grid with N = 6 \[0 .. 0.5\] differs from this node's N = 11"):
        check_grid(msg, np.linspace(0, 0.5, 11))


def test_actuation_inputs_empty_n_c_components_are_zero():
    m_c, n_c = actuation_fields(Actuation(np.ones(4)), 5)
    assert np.array_equal(m_c, np.ones(4)) and n_c is None
    m_c, n_c = actuation_fields(Actuation(np.ones(4), n_c_3=[1, 2, 3, 4]), 5)
    assert np.array_equal(n_c, [[0, 1], [0, 2], [0, 3], [0, 4]])
    with pytest.raises(InputError, match="Actuation.n_c_2: length 2, expected 4"):
        actuation_fields(Actuation(np.ones(4), n_c_2=[1, 2]), 5)
