"""The simulator's time step compiled with numba: the velocity-Verlet sub-steps of one control
period, on the rod's compiled accelerations (soft_arm_model/kernels.py). The same IEEE operations,
in the same order, as the numpy stepper; a test checks that they agree bit for bit
(soft_arm_sim/test/test_sim_kernels.py)."""
from __future__ import annotations

from numba import njit
from soft_arm_model.kernels import accelerations


@njit(cache=True)
def _substep(p, v, theta, omega, acc_p, acc_th, dt, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads,
             ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """One velocity-Verlet step of dt in place (kick, drift, the new accelerations, kick); returns
    the new accelerations."""
    half = 0.5 * dt
    v += half * acc_p
    omega += half * acc_th
    p += dt * v
    theta += dt * omega
    acc_p, acc_th = accelerations(p, v, theta, omega, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads, ds,
                                  k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths,
                                  gravity)
    v += half * acc_p
    omega += half * acc_th
    return acc_p, acc_th


@njit(cache=True)
def verlet(p, v, theta, omega, acc_p, acc_th, substeps, dt, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads,
           ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """`substeps` velocity-Verlet steps of dt in place on p, v, theta, omega, starting from the
    accelerations (acc_p, acc_th) of the current state; returns the final accelerations."""
    for _ in range(substeps):
        acc_p, acc_th = _substep(p, v, theta, omega, acc_p, acc_th, dt, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext,
                                 has_loads, ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia,
                                 hinge_lengths, gravity)
    v[0, 0] = 0.0   # rod.clamp_base
    v[0, 1] = 0.0
    return acc_p, acc_th


@njit(cache=True)
def verlet_lagged(p, v, theta, omega, acc_p, acc_th, substeps, dt, lag_a, use_lag, m_app, n_app,
                  m_late, n_late, m_early, n_early, early_until, f_ext, tau_ext, has_loads,
                  ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """One control period of `substeps` velocity-Verlet steps through the actuator (stepper's
    _step_lagged, in one call): sub-step j takes the dead time's command (m_early, n_early) for
    j < early_until, else (m_late, n_late); with use_lag the first-order lag's applied fields
    (m_app, n_app, updated in place) move towards it by a = exp(-dt / tau) = lag_a first
    (actuator.FirstOrderLag.advance: applied = cmd + (applied - cmd) a), and act in the
    accelerations that close the sub-step; v at the base is clamped after every sub-step. The same
    IEEE operations, in the same order, as the per-sub-step calls it replaces."""
    for j in range(substeps):
        if j < early_until:
            cm, cn = m_early, n_early
        else:
            cm, cn = m_late, n_late
        if use_lag:
            for e in range(m_app.shape[0]):
                m_app[e] = cm[e] + (m_app[e] - cm[e]) * lag_a
                n_app[e, 0] = cn[e, 0] + (n_app[e, 0] - cn[e, 0]) * lag_a
                n_app[e, 1] = cn[e, 1] + (n_app[e, 1] - cn[e, 1]) * lag_a
            mc, nc = m_app, n_app
        else:
            mc, nc = cm, cn
        acc_p, acc_th = _substep(p, v, theta, omega, acc_p, acc_th, dt, mc, True, nc, True, f_ext, tau_ext, has_loads,
                                 ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths,
                                 gravity)
        v[0, 0] = 0.0   # rod.clamp_base
        v[0, 1] = 0.0
    return acc_p, acc_th
