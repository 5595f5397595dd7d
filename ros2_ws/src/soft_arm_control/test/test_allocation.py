"""Chamber allocation (paper eq. (actuator model)): exactness, bounds, sign convention, bad geometry."""
import numpy as np
import pytest
from soft_arm_common.errors import ParameterError
from soft_arm_control.allocation import Allocator, allocate
from soft_arm_model.chambers import ATM, ChamberGeometry
from soft_arm_model.grid import Grid
from soft_arm_model.rod_params import RodParams
from soft_arm_model.statics import solve_static

GRID = Grid(0.5, 41)


def pair(n_seg=8, p_min=-0.9 * ATM, p_max=100e3, mode="cancel"):
    return ChamberGeometry(0.5, n_seg, offsets=(0.01, -0.01), areas=(1e-4, 1e-4), p_min=p_min, p_max=p_max,
                           n_c_mode=mode)


@pytest.mark.parametrize("geometry", [pair(), pair(mode="account"), pair(p_min=0.0, mode="account"),
                                      ChamberGeometry(0.5, 4, offsets=(0.01, -0.005, 0.0), areas=(1e-4, 2e-4, 1e-4),
                                                      p_min=0.0, n_c_mode="account")],
                         ids=["antagonistic", "antagonistic-account", "pressure-only", "three-chambers"])
def test_allocation_is_exact_when_m_c_is_realisable(geometry):
    al = Allocator(geometry, GRID)
    rng = np.random.default_rng(1)
    p_true = rng.uniform(0.0 if geometry.p_min >= 0 else geometry.p_min, geometry.p_max,
                         (geometry.n_segments, len(geometry.offsets)))
    if geometry.n_c_mode == "cancel":
        p_true[:, 1] = -p_true[:, 0].clip(-0.9 * ATM, 0.9 * ATM)  # antagonistic: n_c = 0
        p_true[:, 0] = -p_true[:, 1]
    m_seg, _ = geometry.segment_values(p_true)
    m_design = al.w_hinge @ m_seg
    res = allocate(al, m_design)
    err = np.abs(res.m_c - m_design).max() / np.abs(m_design).max()
    print(f"\n{geometry.n_c_mode}: max |m_c - m_design| / max |m_design| = {err:.1e}, {res.residual_rel=:.1e}")
    assert err < 1e-7 and res.residual_rel < 1e-7
    if geometry.n_c_mode == "cancel":
        assert np.abs(res.n_c).max() < 1e-6 * np.abs(m_design).max() / 0.01


def test_bounds_are_always_respected():
    rng = np.random.default_rng(2)
    for geometry in (pair(p_min=-20e3, p_max=30e3), pair(p_min=0.0, p_max=50e3, mode="account")):
        al = Allocator(geometry, GRID)
        for _ in range(200):
            m = rng.normal(0.0, rng.uniform(0.01, 2.0), GRID.n_nodes - 1)
            res = allocate(al, m)
            assert res.pressures.min() >= geometry.p_min and res.pressures.max() <= geometry.p_max
            sat = res.saturated
            assert np.all((sat == 1) == np.isclose(res.pressures, geometry.p_min, rtol=0, atol=1e-6))
            assert np.all((sat == 2) == np.isclose(res.pressures, geometry.p_max, rtol=0, atol=1e-6))
        assert al.saturation(res.pressures).any()  # the large demands did saturate


def test_saturated_allocation_is_the_bounded_optimum():
    """Against a brute-force search over a pressure grid, the chosen pressures are never worse."""
    geometry = pair(n_seg=1, p_min=-10e3, p_max=10e3, mode="account")
    al = Allocator(geometry, GRID)
    m = np.full(GRID.n_nodes - 1, 0.05)  # needs 25 kPa differential: beyond the bounds
    res = allocate(al, m)
    grid = np.linspace(-10e3, 10e3, 201)
    best = min(abs(p1 * 1e-6 - p2 * 1e-6 - 0.05) for p1 in grid for p2 in grid)
    assert abs(res.m_c[0] - 0.05) <= best + 1e-12
    assert res.saturated.all()


def test_pressurising_one_side_bends_the_arm_the_way_the_model_predicts():
    """Chamber at r = +1 cm (local b_2, the +y side when straight) pressurised: that side lengthens,
    m_c = P A r > 0, and the rod bends towards -y; the other chamber bends it towards +y."""
    params = RodParams.silicone(41, gravity=(0.0, 0.0))
    geometry = pair(n_seg=4, p_min=0.0, mode="account")
    al = Allocator(geometry, GRID)
    for side, expected in ((0, -1.0), (1, +1.0)):
        p = np.zeros((4, 2))
        p[:, side] = 20e3
        m_seg, n_seg = geometry.segment_values(p)
        m_c = al.w_hinge @ m_seg
        n_c = np.zeros((40, 2))
        n_c[:, 1] = al.w_elem @ n_seg
        st = solve_static(params, m_c=m_c, n_c=n_c, load_steps=2)
        assert np.sign(st.p[-1, 0]) == expected, (side, st.p[-1])
        assert st.p[-1, 1] < params.length  # the tip moves in along z as the rod bends
        stretch = np.sum(np.linalg.norm(np.diff(st.p, axis=0), axis=1)) - params.length
        assert stretch > 0  # n_c = P A > 0 stretches the centreline


@pytest.mark.parametrize("kwargs,field", [
    ({"boundaries": (0.0, 0.3, 0.2, 0.5)}, "boundaries"), ({"areas": (1e-4, 0.0)}, "areas[1]"),
    ({"p_min": 2e5, "p_max": 1e5}, "p_min"), ({"p_min": -2e5}, "p_min"), ({"n_segments": 0}, "n_segments"),
    ({"areas": (1e-4,)}, "areas"), ({"boundaries": (0.0, 0.2, 0.4)}, "boundaries"),
])
def test_bad_geometry_is_rejected_with_a_named_field(kwargs, field):
    base = {"length": 0.5, "n_segments": 3, "offsets": (0.01, -0.01), "areas": (1e-4, 1e-4)}
    base.update(kwargs)
    with pytest.raises(ParameterError) as e:
        ChamberGeometry(**base)
    assert str(e.value).startswith(f"allocation.{field}")


def test_more_segments_than_the_grid_resolves_is_refused():
    with pytest.raises(ParameterError, match="n_segments"):
        Allocator(pair(n_seg=16), Grid(0.5, 11))


def test_four_chambers_with_one_on_the_centreline_allocate_within_bounds():
    """Found by the benchmark: the cancel weight makes some reduced systems numerically singular."""
    geometry = ChamberGeometry(0.5, 8, (0.01, 0.0, -0.01, 0.005), (1e-4,) * 4, n_c_mode="cancel")
    al = Allocator(geometry, Grid(0.5, 101))
    rng = np.random.default_rng(3)
    for _ in range(50):
        res = allocate(al, rng.normal(0.0, 0.05, 100))
        assert np.all(np.isfinite(res.pressures))
        assert res.pressures.min() >= geometry.p_min and res.pressures.max() <= geometry.p_max


def test_design_mode_realises_a_designed_m_c_and_n_c_together():
    """n_c_mode design (solver axial): pressures that make a realisable pair (m_c, n_c) are found
    again; the projection of an element field with sub-segment detail is its segment mean; a
    designed n_c in another mode is refused by name."""
    geometry = pair(mode="design")
    al = Allocator(geometry, GRID)
    rng = np.random.default_rng(2)
    p_true = rng.uniform(-0.5 * ATM, 0.9e5, (8, 2))
    m_seg, n_seg = geometry.segment_values(p_true)
    m_design, n_design = al.w_hinge @ m_seg, al.w_elem @ n_seg
    res = allocate(al, m_design, n_design)
    err_m = np.abs(res.m_c - m_design).max() / np.abs(m_design).max()
    err_n = np.abs(res.n_c[:, 1] - n_design).max() / np.abs(n_design).max()
    print(f"\ndesign: max |m_c - m_c*| / max |m_c*| = {err_m:.1e}, max |n_c - n_c*| / max |n_c*| = {err_n:.1e}")
    assert err_m < 1e-7 and err_n < 1e-7 and np.allclose(res.pressures, p_true, rtol=1e-6)
    wiggle = n_design + 10.0 * np.sin(2 * np.pi * GRID.s_elements / (0.5 / 8) + 0.3)   # detail within segments
    means = np.array([wiggle[al.w_elem[:, k] > 0.5].mean() for k in range(8)])
    assert np.allclose(al.proj_elem @ wiggle, means, rtol=1e-12)
    with pytest.raises(ParameterError, match="n_c_mode = 'cancel'.*design"):
        Allocator(pair(), GRID).allocate(m_design, n_design)


def test_design_mode_with_no_designed_n_c_allocates_as_account():
    """n_c_mode design under a law that designs no n_c (the paper's, PD, Step 10's physical law on a
    population arm, whose chambers are in design mode for every law): the pressures are bitwise
    those of account, step after step; with a designed n_c the same allocator weighs it again."""
    rng = np.random.default_rng(3)
    design, account = Allocator(pair(mode="design"), GRID), Allocator(pair(mode="account"), GRID)
    for _ in range(3):
        m_design = rng.normal(0.0, 0.05, GRID.n_nodes - 1)
        a, b = allocate(design, m_design), allocate(account, m_design)
        assert np.array_equal(a.pressures, b.pressures) and np.array_equal(a.n_c, b.n_c)
    n_design = np.full(GRID.n_nodes - 1, -5.0)
    with_n = allocate(design, m_design, n_design)
    assert not np.array_equal(with_n.pressures, allocate(account, m_design).pressures)
    assert design.w_n == pair().cancel_weight


def test_where_a_pair_cannot_make_both_the_displacement_weight_keeps_the_moment():
    """A pressure-only pair with chamber 1 vented (p = 0, at its bound), asked for more moment at the
    same axial force: only chamber 1 below 0 could make both. design_weight cancel (cancel_weight
    1e4 m^2) keeps n_c* and gives up the moment; displacement ((2 K_2 / (K_a L))^2, here 1e-8 m^2)
    keeps the moment and lets n_c grow, the error that moves the tip less."""
    k2, k_a = 7.85e-3, 314.0   # silicone_hanging: E = 1 MPa, r = 1 cm
    kinds = {}
    for weight in ("cancel", "displacement"):
        g = ChamberGeometry(0.5, 8, offsets=(0.005, -0.005), areas=(3.85e-5, 3.85e-5), p_min=0.0, p_max=1e5,
                            n_c_mode="design", pressure_weight=1e-6, design_weight=weight)
        al = Allocator(g, GRID, (k2, k_a))
        m_seg, n_seg = g.segment_values(np.tile([50e3, 0.0], (8, 1)))
        res = allocate(al, al.w_hinge @ (1.2 * m_seg), al.w_elem @ n_seg)
        kinds[weight] = (np.abs(res.m_c - al.w_hinge @ (1.2 * m_seg)).max() / np.abs(1.2 * m_seg).max(),
                         np.abs(res.n_c[:, 1] - al.w_elem @ n_seg).max() / np.abs(n_seg).max(), al.w_n)
    print(f"\n(m_c error, n_c error, w_n): {kinds}")
    assert kinds["cancel"][0] > 0.15 and kinds["cancel"][1] < 1e-6 and kinds["cancel"][2] == 1e4
    assert kinds["displacement"][0] < 1e-3 and kinds["displacement"][1] > 0.15
    assert kinds["displacement"][2] == pytest.approx((2 * k2 / (k_a * 0.5)) ** 2, rel=1e-12)
    with pytest.raises(ParameterError, match="design_weight = 'displacement': needs the controller's rod"):
        Allocator(ChamberGeometry(0.5, 8, offsets=(0.005, -0.005), areas=(3.85e-5, 3.85e-5), n_c_mode="design",
                                  design_weight="displacement"), GRID)


def test_at_p_min_keeps_the_moment_where_a_chamber_is_vented_and_n_c_star_where_one_is_short_of_p_max():
    """design_weight at_p_min, segment by segment: segments 0-3 as in the test above (chamber 1
    vented, 1.3x the moment asked at the same n_c*: under cancel 7.5 % of the segment's authority
    unmet, past UNMET_FULL) are allocated as displacement (the moment kept);
    segments 4-7 asked for 1.2 x what both chambers at 0.9 p_max make (short at p_max) as cancel
    (n_c* kept); a segment both can make is made exactly by all three weights."""
    k2, k_a = 7.85e-3, 314.0
    pressures = np.array([[50e3, 0.0]] * 3 + [[30e3, 10e3]] + [[90e3, 90e3]] * 4)
    out = {}
    for weight in ("cancel", "displacement", "at_p_min"):
        g = ChamberGeometry(0.5, 8, offsets=(0.005, -0.005), areas=(3.85e-5, 3.85e-5), p_min=0.0, p_max=1e5,
                            n_c_mode="design", pressure_weight=1e-6, design_weight=weight)
        al = Allocator(g, GRID, (k2, k_a))
        m_seg, n_seg = g.segment_values(pressures)
        m_seg = m_seg.copy()
        m_seg[:3] *= 1.3            # vented chamber 1: only p < 0 would make both (7.5 % of the authority unmet)
        m_seg[4:] += 0.2 * np.abs(m_seg).max()   # beyond the pair at p_max with this n_c*
        n_seg = n_seg.copy()
        n_seg[4:] *= 1.1
        out[weight] = al.allocate(al.w_hinge @ m_seg, al.w_elem @ n_seg)[0]
    assert np.array_equal(out["at_p_min"][:3], out["displacement"][:3])
    assert np.array_equal(out["at_p_min"][4:], out["cancel"][4:])
    assert not np.allclose(out["cancel"][:3], out["displacement"][:3], rtol=0, atol=1.0)
    assert not np.allclose(out["cancel"][4:], out["displacement"][4:], rtol=0, atol=1.0)
    for weight in ("cancel", "at_p_min"):   # made (to the pressure weight's pull, 1e-6 of the scale)
        assert np.allclose(out[weight][3], [30e3, 10e3], rtol=0, atol=0.1)



def test_at_p_min_blends_the_displacement_allocation_in_continuously_as_the_moment_goes_unmet():
    """A vented chamber 1 and the asked moment raised from what the pair makes (x1) to x1.5 in 500
    steps: at_p_min starts on the cancel allocation and ends on the displacement one, and no step
    moves a pressure by more than twice the displacement allocation's own largest step (the share
    of UNMET_AT_MIN .. UNMET_FULL; a switch at UNMET_AT_MIN jumps 5x it)."""
    k2, k_a = 7.85e-3, 314.0
    path = {}
    for weight in ("cancel", "displacement", "at_p_min"):
        g = ChamberGeometry(0.5, 8, offsets=(0.005, -0.005), areas=(3.85e-5, 3.85e-5), p_min=0.0, p_max=1e5,
                            n_c_mode="design", pressure_weight=1e-6, design_weight=weight)
        al = Allocator(g, GRID, (k2, k_a))
        m_seg, n_seg = g.segment_values(np.array([[50e3, 0.0]] * 8))
        rows = []
        for f in np.linspace(1.0, 1.5, 501):
            al.p_prev[:] = 0.0
            rows.append(al.allocate(al.w_hinge @ (f * m_seg), al.w_elem @ n_seg)[0][0])
        path[weight] = np.array(rows)
    assert np.array_equal(path["at_p_min"][0], path["cancel"][0])
    assert np.array_equal(path["at_p_min"][-1], path["displacement"][-1])
    step = {w: np.abs(np.diff(p, axis=0)).max() for w, p in path.items()}
    assert step["at_p_min"] <= 2.1 * step["displacement"]
    assert np.all((path["at_p_min"] >= 0.0) & (path["at_p_min"] <= 1e5))
