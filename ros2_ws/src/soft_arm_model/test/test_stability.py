"""The stability limit in O(N) (stability.py): the coloured Jacobian is the one-at-a-time one, the
banded top eigenvalue is the dense one, and grids beyond params.MAX_NODES are refused."""
import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_model import stability
from soft_arm_model.rod import Rod, RodKinematics
from soft_arm_model.rod_params import MAX_NODES, Damping, RodParams


def silicone(n):
    return RodParams.physical(n_nodes=n, length=0.25, density=1070.0, youngs_modulus=1e6, radius=0.01)


def dense_jacobian(params):
    """-d(acc)/dx one column at a time (what stability.py did before it went O(N))."""
    from dataclasses import replace

    rod = Rod(replace(params, gravity=(0.0, 0.0), damping=Damping()))
    base = RodKinematics.straight(rod.grid)
    n, h = params.n_nodes, 1e-7 * params.length

    def acc(st):
        ap, at = rod.accelerations(st)
        return np.concatenate([ap[1:].ravel(), at])

    a0, size = acc(base), 3 * (n - 1)
    jac = np.empty((size, size))
    for k in range(size):
        st = base.copy()
        if k < 2 * (n - 1):
            st.p[1 + k // 2, k % 2] += h
            step = h
        else:
            st.theta[k - 2 * (n - 1)] += h / params.length
            step = h / params.length
        jac[:, k] = (acc(st) - a0) / step
    return -jac


@pytest.mark.parametrize("params", [RodParams.paper(n_nodes=3), RodParams.paper(n_nodes=11), silicone(4),
                                    silicone(21)], ids=["paper3", "paper11", "silicone4", "silicone21"])
def test_coloured_jacobian_is_the_one_at_a_time_jacobian(params):
    k, _ = stability.jacobian(params)
    ref = dense_jacobian(params)
    assert np.array_equal(k.toarray(), ref), float(np.abs(k.toarray() - ref).max())


@pytest.mark.parametrize("params", [RodParams.paper(n_nodes=134), silicone(201)], ids=["paper134", "silicone201"])
def test_banded_top_eigenvalue_matches_the_dense_solve(params, monkeypatch):
    dense = stability.max_frequency.__wrapped__(params)
    monkeypatch.setattr(stability, "DENSE_BELOW", 0)
    banded = stability.max_frequency.__wrapped__(params)
    assert abs(banded - dense) <= 1e-12 * dense, (banded, dense)


def test_grids_beyond_the_limit_are_refused_by_name():
    with pytest.raises(ParameterError, match=rf"n_nodes = {MAX_NODES + 1}: must be an integer in \[3, {MAX_NODES}\]"):
        silicone(MAX_NODES + 1)


def test_the_largest_grid_gets_its_limit():
    # 2001 nodes: the dense solve (6000 x 6000) took about a minute and 1.5 GB; the banded one is
    # O(N). The value scales as 1/ds like the small grids' (axial waves): within 1 % of N = 201's x 10.
    w = stability.max_frequency(silicone(MAX_NODES))
    assert abs(w / stability.max_frequency(silicone(201)) - 10.0) < 0.1
