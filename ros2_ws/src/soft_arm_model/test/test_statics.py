"""hold_inputs (statics.py), the inverse of solve_static: it recovers the chamber-like inputs that
made an equilibrium, the equilibrium of its inputs is the centreline it was given, and the
section at the base of a sideways arm turns from the tangent by the shear angle of the weight.
solve_static keeps a stable equilibrium where full Newton steps find an unstable coil. Its compiled
residual and Jacobian are the numpy reference's bit for bit."""
from dataclasses import replace

import numpy as np
import pytest
from soft_arm_model import kernels
from soft_arm_model.forcing import ExternalLoads
from soft_arm_model.grid import Grid
from soft_arm_model.linearise import is_stable
from soft_arm_model.rod import Rod, RodKinematics
from soft_arm_model.rod_params import RodParams
from soft_arm_model.statics import StaticResidual, _solve_static, distal_weight, hold_inputs, solve_static

G = 9.81
GRAVITY = {"hanging": (0.0, G), "sideways": (G, 0.0), "upright": (0.0, -G)}


def soft_arm(orientation, n=25):
    """A soft silicone arm (0.3 m, r = 1 cm, E = 0.15 MPa): its weight bends it far sideways."""
    return RodParams.physical(n_nodes=n, length=0.3, density=1100.0, youngs_modulus=0.15e6, radius=0.01,
                              poisson_ratio=0.48, gravity=GRAVITY[orientation])


def chamber_like_inputs(params, seed):
    """m_c (N-1,) constant on 4 segments and n_c (N-1, 2) along b_3 only, as chambers make them."""
    rng = np.random.default_rng(seed)
    seg = np.minimum((np.arange(params.n_nodes - 1) * 4) // (params.n_nodes - 1), 3)
    m_c = rng.uniform(-0.5, 0.5, 4)[seg] * params.k2 / params.length
    n_c = np.zeros((params.n_nodes - 1, 2))
    n_c[:, 1] = rng.uniform(0.0, 0.05, 4)[seg] * params.k1[1]
    return m_c, n_c


@pytest.mark.parametrize("orientation", sorted(GRAVITY))
def test_hold_inputs_recovers_the_inputs_of_an_equilibrium(orientation):
    params = soft_arm(orientation)
    m_c, n_c = chamber_like_inputs(params, 3)
    eq = solve_static(params, m_c=m_c, n_c=n_c)
    held = hold_inputs(params, eq.p)
    scale_m, scale_n = np.abs(m_c).max(), np.abs(n_c[:, 1]).max()
    assert np.abs(held.m_c - m_c).max() <= 1e-8 * scale_m, np.abs(held.m_c - m_c).max() / scale_m
    assert np.abs(held.n_c - n_c[:, 1]).max() <= 1e-8 * scale_n, np.abs(held.n_c - n_c[:, 1]).max() / scale_n
    assert np.abs(held.theta - eq.theta).max() <= 1e-9


def test_the_equilibrium_of_the_held_inputs_is_the_centreline_given():
    params = soft_arm("sideways")
    m_c, n_c = chamber_like_inputs(params, 5)
    p = solve_static(params, m_c=m_c, n_c=n_c).p
    held = hold_inputs(params, p)
    n_held = np.zeros((params.n_nodes - 1, 2))
    n_held[:, 1] = held.n_c
    again = solve_static(params, m_c=held.m_c, n_c=n_held).p
    err = np.abs(again - p).max() / params.length
    assert err <= 1e-9, err


def test_a_sideways_bases_section_turns_from_the_tangent_by_the_weights_shear_angle():
    """The base element carries the weight beyond it across the arm: its shear strain is that
    force over K_1,2 (the shear stiffness), so theta and the tangent's rotation differ by it there,
    and a straight, unloaded rod needs no input at all."""
    params = soft_arm("sideways")
    eq = solve_static(params)
    held = hold_inputs(params, eq.p)
    a = (eq.p[1] - eq.p[0]) / Grid(params.length, params.n_nodes).ds
    tangent = np.arctan2(-a[0], a[1])
    weight = distal_weight(params, Grid(params.length, params.n_nodes))[0]
    across = abs(weight[0] * np.cos(tangent) + weight[1] * np.sin(tangent))   # the base's local shear force
    shear_angle = across / params.k1[0]
    assert abs(abs(held.theta[0] - tangent) - shear_angle) <= 0.05 * shear_angle, (held.theta[0] - tangent,
                                                                                  shear_angle)
    assert shear_angle > 1e-3   # the case is not trivial: the base turns visibly
    assert np.abs(held.m_c).max() <= 1e-9 * params.k2 / params.length
    straight = RodParams.physical(n_nodes=11, length=0.3, density=1100.0, youngs_modulus=0.15e6, radius=0.01,
                                  gravity=(0.0, 0.0))
    p = np.zeros((11, 2))
    p[:, 1] = np.linspace(0.0, 0.3, 11)
    zero = hold_inputs(straight, p)
    assert np.abs(zero.m_c).max() <= 1e-12 and np.abs(zero.n_c).max() <= 1e-12 * straight.k1[1] and not zero.theta.any()


def coil_prone_arm():
    """A sideways silicone arm (0.41 m, r = 8.3 mm, E = 61 kPa; the controller's model of the
    population's arm 1 of seed 16): five full-Newton load steps take it to a coil."""
    return RodParams.physical(n_nodes=34, length=0.4079070651929019, density=987.4983064400496,
                              youngs_modulus=61406.54118975553, radius=0.008296718054171147,
                              poisson_ratio=0.4800813648133983, gravity=GRAVITY["sideways"])


def test_solve_static_leaves_an_unstable_coil_for_the_stable_droop():
    params = coil_prone_arm()
    coil, rod = _solve_static(params, None, None, None, None, 5, 30)   # the five steps alone
    assert not is_stable(rod, coil)
    assert coil.theta[-1] > 4.0            # the tangent turned 3/2 pi the wrong way round
    eq = solve_static(params)
    rod = Rod(params)
    assert is_stable(rod, eq)
    assert abs(eq.theta[-1] + np.pi / 2) < 1e-3, eq.theta[-1]   # the tip hangs along gravity
    assert np.abs(np.diff(eq.theta)).max() < 0.6
    ap, at = rod.accelerations(eq)
    assert np.abs(ap[1:]).max() < 1e-6 * G and np.abs(at).max() < 1e-3, (np.abs(ap[1:]).max(), np.abs(at).max())


@pytest.mark.parametrize("length, stands", [(0.10, True), (0.20, False)])
def test_is_stable_tells_a_column_that_stands_from_one_that_buckles(length, stands):
    """Upright and straight, the soft arm (self-buckling length 0.140 m, Greenhill) stands at
    0.10 m and not at 0.20 m; solve_static gives the straight equilibrium either way (none near
    it is stable at 0.20 m: the first found)."""
    params = replace(soft_arm("upright"), length=length)
    eq = solve_static(params)
    assert np.abs(eq.p[:, 0]).max() < 1e-12
    assert is_stable(Rod(params), eq) is stands


def test_the_compiled_residual_and_jacobian_are_the_numpy_reference_bit_for_bit():
    """StaticResidual (kernels.static_residual, static_jacobian) against the static solve in numpy:
    positions from the strains by np.cumsum, Rod.accelerations, a forward difference a column;
    on a sideways arm with m_c, n_c and external loads, at a bent point."""
    params = soft_arm("sideways", n=15)
    rod = Rod(replace(params, damping=type(params.damping)()))
    n_el, rng = params.n_nodes - 1, np.random.default_rng(4)
    m_c, n_c = chamber_like_inputs(params, seed=4)
    loads = ExternalLoads(1e-3 * rng.standard_normal((n_el + 1, 2)), 1e-5 * rng.standard_normal(n_el))
    z = np.concatenate([0.3 * rng.standard_normal(n_el), 0.02 * rng.standard_normal(n_el),
                        1 + 0.01 * rng.standard_normal(n_el)])
    weight = rng.uniform(0.5, 2.0, 3 * n_el)

    def reference(z):
        state = RodKinematics.straight(rod.grid)
        c, s = np.cos(z[:n_el]), np.sin(z[:n_el])
        q0, q1 = z[n_el:2 * n_el], z[2 * n_el:]
        state.p[1:] = np.cumsum(rod.ds * np.stack([c * q0 - s * q1, s * q0 + c * q1], axis=1), axis=0)
        state.theta[:] = z[:n_el]
        ap, at = rod.accelerations(state, m_c, n_c, loads)
        return np.concatenate([ap[1:, 0], ap[1:, 1], at]) * weight

    state = RodKinematics.straight(rod.grid)
    residual = StaticResidual(state, weight, (*kernels.input_arrays(n_el, m_c, n_c, loads), *kernels.constants(rod)))
    r, h = residual(z), 1e-8
    assert np.array_equal(r, reference(z))
    want = np.empty((z.size, z.size))
    for k in range(z.size):
        zp = z.copy()
        zp[k] += h
        want[:, k] = (reference(zp) - r) / h
    assert np.array_equal(residual.jacobian(z, r, h), want)
    assert np.abs(want).max() > 0 and np.abs(r).max() > 0
