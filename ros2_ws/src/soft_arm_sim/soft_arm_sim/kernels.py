"""The simulator's time step compiled with numba: the velocity-Verlet sub-steps of one control
period, on the rod's compiled accelerations (soft_arm_model/kernels.py). The same IEEE operations,
in the same order, as the numpy stepper; a test checks that they agree bit for bit
(soft_arm_sim/test/test_sim_kernels.py)."""
from __future__ import annotations

from numba import njit
from soft_arm_model.kernels import accelerations


@njit(cache=True)
def verlet(p, v, theta, omega, acc_p, acc_th, substeps, dt, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads,
           ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """`substeps` velocity-Verlet steps of dt in place on p, v, theta, omega, starting from the
    accelerations (acc_p, acc_th) of the current state; returns the final accelerations."""
    half = 0.5 * dt
    for _ in range(substeps):
        v += half * acc_p
        omega += half * acc_th
        p += dt * v
        theta += dt * omega
        acc_p, acc_th = accelerations(p, v, theta, omega, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads, ds,
                                      k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths,
                                      gravity)
        v += half * acc_p
        omega += half * acc_th
    v[0, 0] = 0.0   # rod.clamp_base
    v[0, 1] = 0.0
    return acc_p, acc_th
