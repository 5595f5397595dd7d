"""The rod's linearisation (soft_arm_model.linearise): the coloured Jacobian of the accelerations
is the one-at-a-time difference's, bit for bit, about a bent, moving and driven arm."""
import numpy as np
from soft_arm_model.linearise import acceleration_jacobian
from soft_arm_model.rod import Rod, RodKinematics
from soft_arm_model.rod_params import rod_from_dict

# paper_damped's rod (N = 11, Kelvin-Voigt damping, gravity); N = 11 spans two strides of blocks
ROD = {"model": "paper", "n_nodes": 11, "length": 0.5, "k3": [1.0, 1.5], "k4": 1.0, "k5": 1.5,
       "k5_reading": "proportional", "gravity": [0.0, 0.1], "kelvin_voigt": 0.1}


def test_the_coloured_jacobian_is_the_one_at_a_time_difference_about_a_bent_driven_arm():
    rod = Rod(rod_from_dict(ROD))
    st = RodKinematics.straight(rod.grid)
    s = rod.grid.s_nodes
    st.p[:] = np.stack([(np.cos(2.0 * s) - 1.0) / 2.0, np.sin(2.0 * s) / 2.0], axis=1)   # an arc, 2 1/m
    st.theta[:] = 2.0 * 0.5 * (s[1:] + s[:-1])
    st.v[1:, 0] = 0.1 * rod.grid.s_nodes[1:]
    st.omega[:] = 0.3
    m_c = np.full(10, 0.2)
    n1 = rod.grid.n_nodes - 1
    h = 1e-7 * 0.5

    def acc(x):
        ap, at = rod.accelerations(x, m_c)
        return np.r_[ap[1:].ravel(), at]

    for of, (lin, ang) in (("position", ("p", "theta")), ("velocity", ("v", "omega"))):
        jac = acceleration_jacobian(rod, st, m_c, of=of).toarray()
        direct = np.zeros_like(jac)
        for col in range(3 * n1):
            x = st.copy()
            if col < 2 * n1:
                getattr(x, lin)[1 + col // 2, col % 2] += h
                direct[:, col] = (acc(x) - acc(st)) / h
            else:
                getattr(x, ang)[col - 2 * n1] += h / 0.5
                direct[:, col] = (acc(x) - acc(st)) / (h / 0.5)
        assert np.array_equal(jac, direct), of
        assert np.abs(jac).max() > 0
