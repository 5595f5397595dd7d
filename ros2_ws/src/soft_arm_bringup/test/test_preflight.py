"""The pre-flight margin (preflight.py): the closed loop's spectral radius on the controller's model,
against the growth or decay rate the simulated loop shows, and the launcher's warn / refuse."""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.preflight import NoFixedPoint, check_margin, design_k_i, designed, loop_margin
from soft_arm_bringup.scenario import ScenarioError, load_scenario
from soft_arm_common.errors import ParameterError
from soft_arm_control.physical import PhysicalGains

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup/config"
LOW_DAMPING = {"rod.viscous_linear": 0.3, "rod.viscous_angular": 0.3}   # Step 17's unstable row


def simulated_rate(overrides: dict, t0: float, t1: float) -> float:
    """The slope [1/s] of ln ||p~||_L2 over [t0, t1] s of the in-process loop (least squares)."""
    log = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", {"sim.duration": t1, **overrides}))
    assert log.error is None
    m = log.t >= t0
    return float(np.polyfit(log.t[m], np.log(log.p_err[m]), 1)[0])


@pytest.mark.parametrize(("overrides", "window"), [({}, (10.0, 20.0)), (LOW_DAMPING, (10.0, 30.0)),
                                                   ({**LOW_DAMPING, "sim.actuator_dead_time": 0.02}, (10.0, 30.0))],
                         ids=["shipped (decays)", "viscous 0.3 1/s (grows)", "and a 20 ms valve dead time"])
def test_the_margin_predicts_the_simulated_rate(overrides, window):
    """On the exact model the arm is the model, so the slowest mode's rate ln(rho) / dt must be
    the rate at which the simulated error decays or grows once the faster modes have died."""
    m = loop_margin(load_scenario(CONFIG / "silicone_hanging.yaml", overrides))
    measured = simulated_rate(overrides, *window)
    print(f"\n{overrides or 'shipped'}: {m.text()}; simulated ln||p~|| slope over {window} s: {measured:.4f} 1/s")
    assert m.residual < 1e-9
    assert (m.rho < 1) == (measured < 0)
    assert abs(m.growth_rate - measured) <= 0.15 * abs(measured)
    assert 0.5 < m.frequency < 1.5   # the first bending mode, about 0.9 Hz on this arm


def test_the_launcher_refuses_or_warns_on_a_thin_margin():
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {**LOW_DAMPING, "preflight.margin": "refuse"})
    with pytest.raises(ParameterError, match=r"unstable: its slowest mode .* grows at 0\.0\d+ 1/s, below "
                                             r"preflight\.min_decay = 0\.05 1/s"):
        check_margin(sc, say=lambda _: None)
    said, warned = [], []
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.min_decay": 0.3})
    m = check_margin(sc, say=said.append, warn=warned.append)
    assert 0.2 < m.decay < 0.3 and len(warned) == 1 and "thinly stable" in warned[0]
    assert "spectral radius 0.99" in said[0]


def test_preflight_section_is_checked_by_name():
    with pytest.raises(ScenarioError, match="preflight.margin"):
        load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.margin": "sometimes"})
    with pytest.raises(ScenarioError, match="preflight.min_decay"):
        load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.min_decay": -1.0})
    sc = load_scenario(CONFIG / "paper_damped.yaml", {})
    assert check_margin(sc, say=pytest.fail) is None   # the paper's law: no margin, nothing said


def test_a_target_out_of_the_models_reach_leaves_a_floor_at_the_bounds():
    """A model three times as stiff needs 150 % of p_max for the target: the chambers saturate.
    With the anti-windup the integral stops there: the fixed point is at the bounds, and the
    pre-flight names them and the floor. Without it (Step 10's law as shipped) the integral winds
    up and there is no fixed point to linearise about; said, not guessed."""
    stiff = {"controller.model": {"scale": {"youngs_modulus": 3.0}}, "controller.physical.anti_windup": "always"}
    warned = []
    m = check_margin(load_scenario(CONFIG / "silicone_hanging.yaml", stiff), say=lambda _: None, warn=warned.append)
    print(f"\nstiff model: {m.text()}")
    assert m.rho < 1 and m.offset > 0.05 and "segment 7 chamber 0 at p_max" in m.bounds
    assert warned == [f"preflight: on the controller's model the loop settles {100 * m.offset:.3g} % of the initial "
                      f"error away from the target, above preflight.max_offset = 1 % ({m.bounds}): a floor the law "
                      f"cannot remove"]
    wound = {**stiff, "controller.physical.anti_windup": "never"}
    with pytest.raises(NoFixedPoint, match="no fixed point near its start"):
        loop_margin(load_scenario(CONFIG / "silicone_hanging.yaml", wound))
    warned = []
    assert check_margin(load_scenario(CONFIG / "silicone_hanging.yaml", wound), say=pytest.fail,
                        warn=warned.append) is None
    assert warned and warned[0].startswith("preflight: the loop on the controller's model has no fixed point")


def test_the_fixed_point_predicts_the_vacuum_floor():
    """Step 17's vacuum row: the law leaves a floor (the antagonistic split drops the stretch). On
    the exact model the pre-flight's fixed point must miss the target by what the run settles to;
    with the shipped chambers it must hit it."""
    vacuum = {"allocation.p_min": -60000.0}
    warned = []
    m = check_margin(load_scenario(CONFIG / "silicone_hanging.yaml", vacuum), say=lambda _: None, warn=warned.append)
    assert warned == [f"preflight: on the controller's model the loop settles {100 * m.offset:.3g} % of the initial "
                      f"error away from the target, above preflight.max_offset = 1 %: a floor the law cannot remove"]
    log = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", {**vacuum, "sim.duration": 30.0}))
    settled = log.p_err[-1] / log.p_err[0]
    print(f"\nvacuum: predicted floor {100 * m.offset:.3f} %, simulated {100 * settled:.3f} % at 30 s")
    assert settled > 0.1 and abs(m.offset - settled) <= 0.02 * settled
    assert loop_margin(load_scenario(CONFIG / "silicone_hanging.yaml", {})).offset < 1e-6


def test_k_i_from_the_model_holds_the_lightly_damped_arm():
    """At viscous 0.3 1/s the shipped k_i = 0.5 grows (above); the rule k_i = 2/3 sigma_1 from the
    open loop's margin (sigma_1 about c / 2 on this arm) gives a loop that decays, and the
    simulated loop run with preflight.design_k_i (the user's switch) does decay."""
    d = design_k_i(load_scenario(CONFIG / "silicone_hanging.yaml", LOW_DAMPING))
    print(f"\n{d.text()}")
    assert abs(d.open_loop.decay - 0.15) <= 0.015 and d.k_i == pytest.approx(2 * d.open_loop.decay / 3, rel=5e-3)
    assert d.closed_loop.decay > 0.08
    measured = simulated_rate({**LOW_DAMPING, "preflight.design_k_i": True}, 10.0, 20.0)
    assert measured < -0.05


def test_design_k_i_runs_the_designed_rate_in_process_as_in_the_launcher():
    """preflight.design_k_i replaces controller.physical.k_i by the model's rate (3 digits) before
    the run: the in-process loop with the switch is bitwise the loop with that k_i given by hand,
    and off (the default) or under another law nothing changes."""
    on = load_scenario(CONFIG / "silicone_hanging.yaml", {**LOW_DAMPING, "preflight.design_k_i": True,
                                                          "sim.duration": 1.0})
    said = []
    k_i = designed(on, say=said.append, warn=pytest.fail).sections["controller"]["physical"]["k_i"]
    assert k_i == design_k_i(on, closed_loop=False).k_i == float(f"{k_i:.3g}") and 0.05 < k_i < 0.5
    assert said == [f"[main] pre-flight: controller.physical.k_i = {k_i:g} 1/s from the model (2/3 x the open "
                    f"loop's slowest decay {design_k_i(on, closed_loop=False).open_loop.decay:.4g} 1/s; was 0.5)"]
    by_hand = load_scenario(CONFIG / "silicone_hanging.yaml", {**LOW_DAMPING, "controller.physical.k_i": k_i,
                                                               "sim.duration": 1.0})
    a, b = run_closed_loop(on), run_closed_loop(by_hand)
    assert np.array_equal(a.p, b.p) and np.array_equal(a.m_c, b.m_c)
    off = load_scenario(CONFIG / "silicone_hanging.yaml", LOW_DAMPING)
    assert designed(off, say=pytest.fail) is off
    paper = load_scenario(CONFIG / "paper_damped.yaml", {"preflight.design_k_i": True})
    assert designed(paper, say=pytest.fail) is paper


def test_design_k_i_keeps_the_scenarios_rate_where_the_model_gives_none(monkeypatch):
    """No fixed point on the model: the scenario's k_i is kept, and the warning says why and what."""
    from soft_arm_bringup import preflight

    def no_fixed_point(*_, **__):
        raise NoFixedPoint("the loop on the controller's model has no fixed point near its start (test)")

    monkeypatch.setattr(preflight, "design_k_i", no_fixed_point)
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"preflight.design_k_i": True})
    warned = []
    assert designed(sc, say=pytest.fail, warn=warned.append) is sc
    assert warned == ["preflight.design_k_i: no rate from the model (the loop on the controller's model has no "
                      "fixed point near its start (test)); controller.physical.k_i = 0.5 kept"]


def test_powers_by_doubling_are_the_products():
    from soft_arm_bringup.preflight import _powers

    j = np.random.default_rng(2).normal(size=(6, 6)) / 3.0
    for n in (1, 2, 7, 64, 100):
        power, total = _powers(j, n)
        direct = [np.linalg.matrix_power(j, m) for m in range(n + 1)]
        assert np.allclose(power, direct[n], rtol=1e-10, atol=1e-12)
        assert np.allclose(total, sum(direct[:n]), rtol=1e-10, atol=1e-12)


def test_the_integrals_rate_only_scales_its_columns_of_the_loops_jacobian():
    """disturbance_scan's premise: J(k) is J(k_1) with the integral's columns of the other states'
    rows times k / k_1, as the fixed point's shape does not move with k. Each J is taken from its own
    fixed point by central differences, on silicone_hanging at viscous 0.3 1/s. Their other entries
    agree to the differences' noise at the allocation's kinks (1.5e-4 of the largest), and the
    spectra to 1 % in the slowest rate (measured)."""
    from soft_arm_bringup.preflight import LoopMap, jacobian, loop_point, modes, with_k_i

    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {**LOW_DAMPING, "rod.n_nodes": 21})
    k_1, k_2 = 0.1, 0.4
    maps = [LoopMap(with_k_i(sc, k)) for k in (k_1, k_2)]
    points = [loop_point(f)[0] for f in maps]
    j_1, j_2 = (jacobian(f, x) for f, x in zip(maps, points, strict=True))
    integral = maps[0].slice("integral")
    rest = np.ones(points[0].size, dtype=bool)
    rest[integral] = False
    size = np.maximum(maps[0].scales(), np.abs(points[0]))   # each state's step scale, or its value
    moved = (np.abs(points[0] - points[1]) / size)[rest]
    assert moved.max() <= 1e-5, moved.max()
    scaled = j_1.copy()
    scaled[np.ix_(rest, np.flatnonzero(~rest))] *= k_2 / k_1
    dt = maps[0].dt
    rate_direct, rate_scaled, rate_1 = (float(np.log(abs(modes(j)[0][0])) / dt) for j in (j_2, scaled, j_1))
    print(f"\nslowest rate at k_i {k_2}: {rate_direct:.4f} 1/s from its own J, {rate_scaled:.4f} 1/s scaled from "
          f"k_i {k_1} ({rate_1:.4f} 1/s there)")
    assert abs(rate_scaled - rate_direct) <= 0.05 * abs(rate_direct)
    assert abs(rate_1 - rate_direct) > 10 * abs(rate_scaled - rate_direct)   # k moves the rate: not trivial


def test_the_disturbance_rule_settles_a_population_arm_the_decay_rule_leaves_slow():
    """Seed 16's arm 0 (sideways, c 0.099 1/s, the controller's E 18 % high): the open loop's
    slowest decay (0.144 1/s) is a 4.8 Hz mode the integral hardly reaches, and 2/3 of it leaves
    18.8 % at 10 s; the disturbance rule's rate settles it (measured 0.133 %)."""
    from soft_arm_study.population import draw_arm

    law = {"controller.law": "physical", "controller.physical.design": "step10", "controller.physical.axial": True,
           "allocation.n_c_mode": "design",
           "preflight.design_k_i": True, "controller.physical.feedforward": "dynamic",
           "controller.physical.ramp_rates": False, "preflight.design_lead": True,
           "controller.physical.damping_ratio": 0.3, "controller.physical.shear_hold": True, "sim.duration": 10.0}
    base = draw_arm(16, 0).scenario("static")
    ratios, said = {}, []
    for rule in ("decay", "disturbance"):
        sc = load_scenario(base, {**law, "preflight.k_i_rule": rule})
        if rule == "disturbance":
            designed(sc, say=said.append, warn=pytest.fail)
        log = run_closed_loop(sc)
        assert log.error is None
        ratios[rule] = log.p_err[-1] / log.p_err[0]
    print(f"\n{said[-1]}\nat 10 s: decay rule {100 * ratios['decay']:.3g} %, disturbance rule "
          f"{100 * ratios['disturbance']:.3g} %")
    assert ratios["decay"] > 0.1 and ratios["disturbance"] <= 0.01
    assert "the disturbance rule: k_i = " in said[-1]


def test_without_a_closed_loop_fixed_point_the_disturbance_rule_scans_about_the_open_loops(step17_rest_law):
    """Seed 16's arm 19 (sideways, c 0.098 1/s), with the feedforward from rest: on the model the
    loop at the decay rule's 0.0241 1/s holds the base segment's chambers at their bounds and has no
    fixed point (the model is asked the target's whole moment; the arm, only the change from its
    rest, stays within -16 / +13 kPa), so the rule's rate was kept and the arm was 2.96 % at 10 s.
    Linearised about the open loop's fixed point, base segment left out, the rule chooses 0.386 1/s
    (measured 0.065 % at 10 s)."""
    from soft_arm_study.population import draw_arm

    law = {**step17_rest_law, "sim.duration": 10.0}
    sc = load_scenario(draw_arm(16, 19).scenario("static"), law)
    said = []
    run = designed(sc, say=said.append, warn=pytest.fail)
    k_i = run.sections["controller"]["physical"]["k_i"]
    print(f"\n{said[-1]}")
    assert "linearised about the open loop's fixed point" in said[-1] and "segment(s) 0 left out" in said[-1]
    assert k_i >= 10 * 0.0241
    log = run_closed_loop(sc)
    ratio = log.p_err[-1] / log.p_err[0]
    print(f"at 10 s: {100 * ratio:.3g} %")
    assert log.error is None and ratio <= 0.01


def test_a_segment_held_at_a_bound_is_left_out_of_the_disturbance_scan(monkeypatch):
    """A loop of one node (p: 2 states) and two segments' integrals, the second held by the
    anti-windup (its column of J is 0 in the node's rows, and its row is e_i): its disturbance
    deflects nothing. It must be left out, not divided by 0: 0 / 0 made every sample NaN, and
    max(err, NaN) kept 0, so the scan saw no error at any rate (arm 11 of seed 17)."""
    from soft_arm_bringup import preflight

    a, c, g = 0.99, 0.01, 0.5   # p_{k+1} = a p + c I_1; I_1 += g p_y (the integral removes p_y's error)
    j = np.array([[a, 0.0, c, 0.0], [0.0, a, 0.0, 0.0], [-g, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    slices = {"p": slice(0, 2), "integral": slice(2, 4)}
    fake = SimpleNamespace(slice=slices.__getitem__, dt=0.01, inner=SimpleNamespace(gains=PhysicalGains()),
                           sim=SimpleNamespace(rod=SimpleNamespace(grid=SimpleNamespace(node_weights=np.ones(2)))))
    monkeypatch.setattr(preflight, "with_k_i", lambda scenario, k: scenario)
    monkeypatch.setattr(preflight, "LoopMap", lambda scenario: fake)
    monkeypatch.setattr(preflight, "loop_point", lambda f, newton=30: (np.zeros(4), 0.0))
    monkeypatch.setattr(preflight, "jacobian", lambda f, x: j)
    scan = preflight.disturbance_scan(None, 1.0, 1.0)
    assert np.all(np.isfinite(scan.worst)) and scan.worst[0] > 0.01   # k = 1: p decays slowly, 5 % at 1 s
    assert scan.worst[2] < scan.worst[0] and scan.rho[-1] > 1.0   # faster removes more, until unstable
    j[:2, 2] = 0.0   # both held: nothing to scan
    with pytest.raises(preflight.NoAuthority, match="no disturbance to scan"):
        preflight.disturbance_scan(None, 1.0, 1.0)


def test_the_disturbance_rule_chooses_the_slowest_rate_that_is_enough_within_a_gain_margin():
    from soft_arm_bringup.preflight import GAIN_MARGIN, GOAL, KiScan

    k = 0.1 * 2.0 ** (np.arange(8) / 2.0)   # 0.1 ... 1.13
    rho = np.array([0.99, 0.98, 0.97, 0.97, 0.975, 0.99, 1.001, 1.01])   # unstable from k[6] = 0.8
    worst = np.array([0.5, 0.2, 0.05, 0.008, 0.002, 0.0001, 1e-6, 10.0])
    scan = KiScan(k, rho, worst, 10.0)
    assert GAIN_MARGIN == 2.0 and GOAL == 0.01
    assert list(scan.allowed) == [True] * 5 + [False] * 3   # k <= 0.8 / 2
    assert scan.best == 3        # the slowest within 1 %, not the least error (k[5], past the margin)
    scan = KiScan(k, rho, np.array([0.5, 0.2, 0.05, 0.03, 0.04, 0.0001, 1e-6, 10.0]), 10.0)
    assert scan.best == 3        # none allowed is within 1 %: the least error among the allowed
    scan = KiScan(k, np.full(8, 1.01), worst, 10.0)
    assert scan.best == 0        # none stable: the decay rule's own rate
    flat = np.array([1.07, 1.07, 1.069, 1.068, 1.068, 1.067, 1.067, 1.066])
    assert KiScan(k, np.full(8, 0.99), flat, 10.0).best == 7          # about x*: the least, however little less
    assert KiScan(k, np.full(8, 0.99), flat, 10.0, "about x_open").best == 0   # about the open loop's: no news
    assert KiScan(k, np.full(8, 0.99), flat / np.arange(1, 9), 10.0, "about x_open").best == 7   # it halves
    from soft_arm_bringup.preflight import integral_cap

    assert integral_cap(0.0) == np.inf and integral_cap(0.5) == 1.0
    capped = KiScan(k, np.full(8, 0.99), worst, 10.0, k_max=integral_cap(1.0))   # the filter's cap: 0.5 1/s
    assert list(capped.allowed) == [True] * 5 + [False] * 3 and capped.best == 3
    capped = KiScan(k, np.full(8, 0.99), worst, 10.0, k_max=integral_cap(2.0))   # 0.25 1/s: none within 1 %
    assert capped.best == 2 and capped.k_i[capped.best] <= 0.25
    assert "k_i = 0.1 1/s" in scan.text(0.1)


def test_design_damping_lowers_the_ratio_until_the_open_loop_decays(monkeypatch):
    from soft_arm_bringup import preflight

    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"controller.physical.damping_ratio": 0.4,
                                                         "preflight.design_k_i": True,
                                                         "preflight.design_damping": True})
    tried = []

    def decays_below(limit):
        def design(scenario, closed_loop=True):
            zeta = scenario.sections["controller"]["physical"]["damping_ratio"]
            tried.append(zeta)
            grows = SimpleNamespace(text=lambda: "a 10.8 Hz mode grows", decay=-0.9)   # a Margin's face
            return preflight.KiDesign(grows, 0.2 if zeta < limit else 0.0, None, 0.2)
        return design

    monkeypatch.setattr(preflight, "design_k_i", decays_below(0.15))
    said = []
    out = designed(sc, say=said.append, warn=pytest.fail)
    assert tried == [0.4, 0.2, 0.1] and out.sections["controller"]["physical"]["damping_ratio"] == 0.1
    assert out.sections["controller"]["physical"]["k_i"] == 0.2
    assert said[0].startswith("[main] pre-flight: controller.physical.damping_ratio = 0.1 (at 0.4 the passive arm")
    tried.clear()
    monkeypatch.setattr(preflight, "design_k_i", decays_below(-1.0))   # never decays: all tried, the ratio kept
    warned = []
    out = designed(sc, say=pytest.fail, warn=warned.append)
    assert tried == [0.4, 0.2, 0.1, 0.0] and out.sections["controller"]["physical"]["damping_ratio"] == 0.4
    assert len(warned) == 1 and "controller.physical.k_i = 0.5 kept" in warned[0]


def test_design_damping_holds_a_sideways_arm_whose_damping_turns_a_fast_mode_unstable():
    """Seed 16's arm 17 (sideways, 200 Hz): with damping_ratio 0.3 the passive arm under the
    feedforward grows on the model (a 10.8 Hz mode at 0.88 1/s: the modal filter, taken about the
    rest under gravity, lets it through where the arm is bent), so no k_i is designed and the arm
    grew to 76 %; design_damping runs 0.075, and the arm settles (0.232 % at 10 s, measured)."""
    from soft_arm_study.population import draw_arm

    law = {"controller.law": "physical", "controller.physical.design": "step10", "controller.physical.axial": True,
           "allocation.n_c_mode": "design",
           "preflight.design_k_i": True, "controller.physical.feedforward": "dynamic",
           "controller.physical.ramp_rates": False, "preflight.design_lead": True,
           "controller.physical.damping_ratio": 0.3, "controller.physical.shear_hold": True,
           "preflight.k_i_rule": "disturbance", "sim.duration": 10.0}
    base = draw_arm(16, 17).scenario("static")
    warned = []
    designed(load_scenario(base, law), say=lambda _: None, warn=warned.append)
    assert len(warned) == 1 and "does not decay on the model" in warned[0]
    sc = load_scenario(base, {**law, "preflight.design_damping": True})
    said = []
    run = designed(sc, say=said.append, warn=pytest.fail)
    assert run.sections["controller"]["physical"]["damping_ratio"] == pytest.approx(0.075)
    log = run_closed_loop(sc)
    ratio = log.p_err[-1] / log.p_err[0]
    print(f"\n{said[1]}\n{said[2]}\nat 10 s: {100 * ratio:.3g} %")
    assert log.error is None and ratio <= 0.01
