"""Deterministic, realistic instances of every soft_arm_msgs type, built from introspection."""
import numpy as np

N_NODES = 201          # the largest grid the simulator supports
N_SEGMENTS, N_CHAMBERS = 16, 4


def message_types():
    from soft_arm_msgs import msg

    return [msg.RodState, msg.Target, msg.OuterLoopCommand, msg.Actuation, msg.SimEvent, msg.MocapMarkers,
            msg.StateEstimate]


def _length(field):
    if field == "visible":   # MocapMarkers: one per marker, as its s, p_y, p_z (N_NODES of them here)
        return N_NODES
    if field in ("pressures", "saturated"):
        return N_SEGMENTS * N_CHAMBERS
    if field in ("s_m", "s_n", "s_theta", "theta", "omega", "theta_star", "theta_star_t", "theta_star_tt",
                 "m_c_design", "m_c", "n_c_2", "n_c_3", "n_c_star"):
        return N_NODES - 1
    return N_NODES


def make(msg_type, seed=0):
    """Fill every field of msg_type with seeded values of its declared type."""
    rng = np.random.default_rng(seed)
    msg = msg_type()
    for field, ftype in msg_type.get_fields_and_field_types().items():
        if ftype == "soft_arm_msgs/RodState":   # StateEstimate's estimate
            from soft_arm_msgs.msg import RodState

            setattr(msg, field, make(RodState, seed + 1))
        elif ftype == "std_msgs/Header":
            msg.header.stamp.sec = int(rng.integers(0, 2**31 - 1))
            msg.header.stamp.nanosec = int(rng.integers(0, 10**9))
            msg.header.frame_id = "base"
        elif ftype == "sequence<double>":
            setattr(msg, field, rng.standard_normal(_length(field)))
        elif ftype == "sequence<uint8>":
            setattr(msg, field, rng.integers(0, 3, _length(field)).astype(np.uint8).tolist())
        elif ftype == "sequence<boolean>":
            setattr(msg, field, [bool(x) for x in rng.integers(0, 2, _length(field))])
        elif ftype == "double":
            setattr(msg, field, float(rng.standard_normal()))
        elif ftype in ("uint8", "uint32", "uint64"):
            setattr(msg, field, int(rng.integers(0, 3)))
        elif ftype == "string":
            setattr(msg, field, f"{field}-{seed}")
        else:
            raise AssertionError(f"msg_factory does not know field type {ftype} ({msg_type.__name__}.{field})")
    return msg


def assert_equal(a, b):
    """Field-by-field equality, exact for floats (CDR keeps float64 bit patterns)."""
    assert type(a) is type(b)
    for field in type(a).get_fields_and_field_types():
        va, vb = getattr(a, field), getattr(b, field)
        if field == "header":
            assert (va.stamp.sec, va.stamp.nanosec, va.frame_id) == (vb.stamp.sec, vb.stamp.nanosec, vb.frame_id)
        elif hasattr(va, "__len__") and not isinstance(va, str):
            np.testing.assert_array_equal(np.asarray(va), np.asarray(vb), err_msg=field)
        else:
            assert va == vb, field
