"""The rod's accelerations compiled with numba (the simulator's hot path; its time step,
soft_arm_sim/kernels.py, calls this).

These are loops over nodes that perform the same IEEE operations, in the same order, as the
vectorised reference `Rod.accelerations` (rod.py) and the numpy stepper; no fastmath. A test
checks that they agree bit for bit (tests/test_sim_kernels.py). A numpy call on an (N, 2) array
costs about 1 us whatever N is, and one acceleration evaluation makes about 35 of them; compiled,
it costs a few us, so the gain is largest at small N and at many sub-steps (the silicone rod).
External loads (forcing.ExternalLoads) enter both paths at the same point of the sums.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def accelerations(p, v, theta, omega, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads, ds, k1, k1_t,
                  k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """(p_tt (N, 2), theta_tt (N-1,)) as Rod.accelerations(state, m_c, n_c, loads).

    m_c (N-1,) [N m], n_c (N-1, 2) [N] and the external loads f_ext (N, 2) [N] (global nodal
    forces), tau_ext (N-1,) [N m] (element moments) are used only when has_m_c / has_n_c /
    has_loads (else pass any array of the right dtype). k1, k1_t, gravity: (2,); node_mass (N,);
    inertia and hinge_lengths (N-1,)."""
    n_el = theta.shape[0]
    n_nodes = n_el + 1
    big_n = np.empty((n_el, 2))
    q = np.empty((n_el, 2))
    n_t = np.empty((n_el, 2))
    m = np.empty(n_el)
    ekk0, ekk1 = eta * k1[0], eta * k1[1]
    ekt0, ekt1 = eta * k1_t[0], eta * k1_t[1]
    ek2 = eta * k2
    for e in range(n_el):
        c, s = math.cos(theta[e]), math.sin(theta[e])
        a0 = (p[e + 1, 0] - p[e, 0]) / ds
        a1 = (p[e + 1, 1] - p[e, 1]) / ds
        q0 = c * a0 + s * a1
        q1 = -s * a0 + c * a1
        e0, e1 = q0 - 0.0, q1 - 1.0   # q - Q_BAR
        n0, n1 = k1[0] * e0, k1[1] * e1
        t0, t1 = (n0, n1) if k1_t_is_k1 else (k1_t[0] * e0, k1_t[1] * e1)
        u = theta[e] / hinge_lengths[e] if e == 0 else (theta[e] - theta[e - 1]) / hinge_lengths[e]
        me = k2 * u
        if eta > 0.0:
            at0 = (v[e + 1, 0] - v[e, 0]) / ds
            at1 = (v[e + 1, 1] - v[e, 1]) / ds
            qt0 = c * at0 + s * at1 + omega[e] * q1
            qt1 = -s * at0 + c * at1 - omega[e] * q0
            ut = omega[e] / hinge_lengths[e] if e == 0 else (omega[e] - omega[e - 1]) / hinge_lengths[e]
            n0, n1 = n0 + ekk0 * qt0, n1 + ekk1 * qt1
            if k1_t_is_k1:
                t0, t1 = n0, n1
            else:
                t0, t1 = t0 + ekt0 * qt0, t1 + ekt1 * qt1
            me = me + ek2 * ut
        if has_n_c:
            n0, n1 = n0 - n_c[e, 0], n1 - n_c[e, 1]
            if k1_t_is_k1:
                t0, t1 = n0, n1
            else:
                t0, t1 = t0 - n_c[e, 0], t1 - n_c[e, 1]
        if has_m_c:
            me = me - m_c[e]
        big_n[e, 0] = c * n0 - s * n1
        big_n[e, 1] = s * n0 + c * n1
        q[e, 0], q[e, 1] = q0, q1
        n_t[e, 0], n_t[e, 1] = t0, t1
        m[e] = me
    acc_p = np.empty((n_nodes, 2))
    for j in range(n_nodes):
        for k in range(2):
            # node_divergence: 0 + N_j - N_{j-1} (N = 0 beyond both ends)
            f = 0.0
            if j < n_el:
                f = f + big_n[j, k]
            if j > 0:
                f = f - big_n[j - 1, k]
            if has_loads:
                f = f + f_ext[j, k]
            a = f / node_mass[j] + gravity[k]
            if c_lin > 0.0:
                a = a - c_lin * v[j, k]
            acc_p[j, k] = a
    acc_p[0, 0] = 0.0   # rod.clamp_base
    acc_p[0, 1] = 0.0
    acc_th = np.empty(n_el)
    for e in range(n_el):
        tau = -m[e]
        if e + 1 < n_el:
            tau = tau + m[e + 1]   # hinge_divergence: m_{e+1} - m_e, m = 0 beyond the tip
        tau = tau + ds * (q[e, 0] * n_t[e, 1] - q[e, 1] * n_t[e, 0])
        if has_loads:
            tau = tau + tau_ext[e]
        a = tau / inertia[e]
        if c_ang > 0.0:
            a = a - c_ang * omega[e]
        acc_th[e] = a
    return acc_p, acc_th


@njit(cache=True)
def strain_positions(z, p, theta, ds):
    """The static solve's unknowns z = (theta_e, q_e,0, q_e,1) (3(N-1),) to the rod's nodes in
    place: p_(e+1) = p_e + ds R(theta_e) q_e from the base p_0 (statics.py's set_z, the same
    operations: the sums are numpy's cumsum, the first node's step taken as it is)."""
    n_el = theta.shape[0]
    for e in range(n_el):
        th, q0, q1 = z[e], z[n_el + e], z[2 * n_el + e]
        c, s = math.cos(th), math.sin(th)
        d0 = ds * (c * q0 - s * q1)
        d1 = ds * (s * q0 + c * q1)
        if e == 0:
            p[1, 0], p[1, 1] = d0, d1
        else:
            p[e + 1, 0], p[e + 1, 1] = p[e, 0] + d0, p[e, 1] + d1
        theta[e] = th


@njit(cache=True)
def static_residual(z, p, v, theta, omega, weight, out, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads, ds,
                    k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """The static solve's residual (statics.py) into out (3(N-1),): the accelerations of the rod
    at z (strain_positions; v, omega zero), (p_tt,0 | p_tt,1 of nodes 1..N-1 | theta_tt) x weight."""
    n_el = theta.shape[0]
    strain_positions(z, p, theta, ds)
    ap, at = accelerations(p, v, theta, omega, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads, ds, k1, k1_t,
                           k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity)
    for e in range(n_el):
        out[e] = ap[e + 1, 0] * weight[e]
        out[n_el + e] = ap[e + 1, 1] * weight[n_el + e]
        out[2 * n_el + e] = at[e] * weight[2 * n_el + e]


@njit(cache=True)
def static_jacobian(z, r, h, p, v, theta, omega, weight, jac, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads,
                    ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity):
    """The static solve's forward-difference Jacobian into jac (n, n), n = 3(N-1): column k is
    (residual(z + h e_k) - r) / h with r = residual(z), in one call (statics._newton's loop of
    n residual calls, the same operations). p and theta are left at the last column's point."""
    n = z.size
    zp = z.copy()
    col = np.empty(n)
    for k in range(n):
        zp[k] = z[k] + h
        static_residual(zp, p, v, theta, omega, weight, col, m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext, has_loads,
                        ds, k1, k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity)
        for i in range(n):
            jac[i, k] = (col[i] - r[i]) / h
        zp[k] = z[k]


_ZERO1, _ZERO2 = np.zeros(1), np.zeros((1, 2))  # placeholders for absent inputs (never read)


def input_arrays(n_el: int, m_c=None, n_c=None, loads=None) -> tuple:
    """The inputs as `accelerations` takes them: (m_c, has_m_c, n_c, has_n_c, f_ext, tau_ext,
    has_loads) for a rod of n_el elements (placeholders for absent inputs)."""
    mc = _ZERO1 if m_c is None else np.ascontiguousarray(m_c, dtype=float).reshape(n_el)
    nc = _ZERO2 if n_c is None else np.ascontiguousarray(n_c, dtype=float).reshape(n_el, 2)
    if loads is None:
        return mc, m_c is not None, nc, n_c is not None, _ZERO2, _ZERO1, False
    f = np.ascontiguousarray(loads.node_forces, dtype=float).reshape(n_el + 1, 2)
    tau = np.ascontiguousarray(loads.element_moments, dtype=float).reshape(n_el)
    return mc, m_c is not None, nc, n_c is not None, f, tau, True


def constants(rod) -> tuple:
    """The rod's arguments of `accelerations` after the inputs, from a Rod (rod.py): ds, k1,
    k1_t, k1_t_is_k1, k2, eta, c_lin, c_ang, node_mass, inertia, hinge_lengths, gravity."""
    return (rod.ds, np.asarray(rod.k1, dtype=float), np.asarray(rod.k1_t, dtype=float), rod.k1_t is rod.k1,
            float(rod.k2), float(rod.eta), float(rod.c_lin), float(rod.c_ang), rod.node_mass, rod.element_inertia,
            np.asarray(rod.hinge_lengths, dtype=float), np.asarray(rod.gravity, dtype=float))
