"""The controller for physical arms (physical.py) on silicone through the simulator's actuator
lag and the chamber allocation, and the paper's law failing on the same arm with a clear exit."""
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.scenario import load_scenario
from soft_arm_control.physical import tangent_rotation, target_rotation
from soft_arm_control.targets import TargetSample

CONFIG = Path(__file__).resolve().parents[2] / "soft_arm_bringup/config"


@pytest.mark.parametrize("period", [0.005, 0.02], ids=["200 Hz", "50 Hz"])
def test_silicone_arm_converges_through_the_lag_and_the_chambers(period):
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"sim.duration": 10.0, "sim.control_period": period})
    assert sc.sim.actuator_tau == 0.03 and sc.sections["controller"]["law"] == "physical"
    log = run_closed_loop(sc)
    assert log.error is None
    ratio = log.p_err[-1] / log.p_err[0]
    print(f"\nsilicone_hanging at {1 / period:.0f} Hz: ||p~||(10 s) / ||p~||(0) = {100 * ratio:.3f} %, "
          f"pressures {log.pressures.min() / 1e3:.1f} to {log.pressures.max() / 1e3:.1f} kPa")
    assert ratio <= 0.01
    assert log.pressures.min() >= 0.0 and log.pressures.max() <= 100e3
    assert log.p_err[0] > 5e-3  # a real bend to reach: the target is 6.7e-3 m^1.5 away


def test_model_mismatch_is_corrected_by_the_integral():
    """The controller's rod: E 20 % low, density 10 % high. The feedforward alone misses."""
    mismatch = {"sim.duration": 10.0, "controller.model": {"youngs_modulus": 0.8e6, "density": 1.1 * 1070.0}}
    with_i = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", mismatch))
    without = run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml",
                                            {**mismatch, "controller.physical.k_i": 0.0}))
    r_i, r_0 = (log.p_err[-1] / log.p_err[0] for log in (with_i, without))
    print(f"\nmismatch: {100 * r_i:.3f} % with the integral, {100 * r_0:.2f} % feedforward alone")
    assert r_i <= 0.02 and r_0 > 2 * r_i


VACUUM = {"sim.duration": 10.0, "allocation.p_min": -60000.0, "allocation.n_c_mode": "design",
          "controller.model.scale": {"youngs_modulus": 0.8, "density": 1.1}}


def test_vacuum_chambers_reach_the_targets_stretch_with_the_axial_design():
    """Step 17 item 1: with vacuum the pressure weight splits a segment's moment antagonistically
    (+-25 kPa), which drops the axial force and the target's stretch: an 18.7 % floor. With
    `axial` the law designs n_c* too and the chambers realise the pair (the target's 50 and 0 kPa),
    the stretch integral taking up the model's error (E 20 % low, rho 10 % high)."""
    sc = CONFIG / "silicone_hanging.yaml"
    axial = run_closed_loop(load_scenario(sc, {**VACUUM, "controller.physical.axial": True}))
    moment_only = run_closed_loop(load_scenario(sc, VACUUM))
    r_a, r_m = (log.p_err[-1] / log.p_err[0] for log in (axial, moment_only))
    last = axial.pressures[-1]
    print(f"\nvacuum, E -20 %, rho +10 %: {100 * r_a:.3f} % with n_c*, {100 * r_m:.1f} % without; "
          f"pressures at 10 s {last.min() / 1e3:.1f} to {last.max() / 1e3:.1f} kPa")
    assert axial.error is None and r_a <= 0.01 and r_m > 0.15
    assert np.allclose(last[:, 0], 50e3, rtol=0.01) and np.all(np.abs(last[:, 1]) < 1e3)   # the target: 50 and 0 kPa


def integral_over_time(overrides: dict, times: tuple) -> list:
    """The physical law's segment integral [N m s] at the given times [s] of the in-process loop."""
    from soft_arm_control.controller import Controller
    from soft_arm_control.targets import Target
    from soft_arm_sim.stepper import Simulator

    sc = load_scenario(CONFIG / "silicone_hanging.yaml", overrides)
    sim, ctl, target, dt = Simulator.from_scenario(sc), Controller.from_scenario(sc), Target.from_scenario(sc), \
        sc.sim.control_period
    out, marks = [], {round(t / dt) for t in times}
    for k in range(max(marks) + 1):
        _, act = ctl.step(sim.state, target(k * dt))
        if k in marks:
            out.append(ctl.inner.inner.integral.copy())
        sim.step(act.m_c, act.n_c)
    return out


def test_the_integral_does_not_wind_up_against_a_pressure_bound():
    """A target beyond the chambers (a uniform curvature of 6 1/m needs more than p_max = 100 kPa):
    every segment's pressurised chamber sits at p_max within 2 s. With anti-windup the integral
    stops where the chambers stop; without it it grows without end, which a lab pays for as a slow
    and overshooting recovery once the target comes back into reach. Its default (auto) leaves
    Step 10's law as it shipped, bitwise: on only with the axial design (the Step 17 law)."""
    far = {"target": {"type": "static_shape", "curvature": 6.0}}
    held = integral_over_time({**far, "controller.physical.anti_windup": "always"}, (3.0, 6.0))
    wound = integral_over_time({**far, "controller.physical.anti_windup": "never"}, (3.0, 6.0))
    shipped = integral_over_time(far, (3.0, 6.0))
    assert all(np.array_equal(a, b) for a, b in zip(shipped, wound, strict=True))
    print(f"\nintegral [N m s] at 3 and 6 s: anti-windup max |I| {np.abs(held[0]).max():.3g}, "
          f"{np.abs(held[1]).max():.3g}; without {np.abs(wound[0]).max():.3g}, {np.abs(wound[1]).max():.3g}")
    assert np.allclose(held[1], held[0], rtol=1e-6, atol=0.0)
    assert np.abs(wound[1]).max() > 1.5 * np.abs(wound[0]).max() > 10 * np.abs(held[1]).max()


def test_the_anti_windup_leaves_a_loop_within_the_chambers_unchanged():
    """No chamber short of its design (the shipped arm, its vented chambers at 0 kPa): bitwise the
    loop without anti-windup."""
    runs = [run_closed_loop(load_scenario(CONFIG / "silicone_hanging.yaml", {"sim.duration": 4.0,
                                                                             "controller.physical.anti_windup": aw}))
            for aw in ("always", "never")]
    assert np.array_equal(runs[0].p, runs[1].p) and np.array_equal(runs[0].pressures, runs[1].pressures)


def test_the_axial_force_and_the_stretch_it_holds_are_inverses():
    from soft_arm_control.physical import axial_force, distal_weight, element_stretch, stretch_of
    from soft_arm_model.grid import Grid
    from soft_arm_model.statics import solve_static

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    rod, grid = sc.sim.rod, Grid(sc.sim.rod.length, sc.sim.rod.n_nodes)
    rest = solve_static(rod)   # hanging under its weight alone: n_c = 0 holds it
    stretch, theta = element_stretch(rest.p, grid.ds), rest.theta
    n_c = axial_force(stretch, theta, distal_weight(rod, grid), rod.k1[1])
    weight = float(np.hypot(*distal_weight(rod, grid)[0]))
    assert np.max(np.abs(n_c)) <= 1e-3 * weight   # shear and the discrete balance: small against 1.65 N
    assert np.allclose(stretch_of(n_c + 0.3, theta, distal_weight(rod, grid), rod.k1[1]),
                       stretch + 0.3 / rod.k1[1], rtol=0, atol=1e-15)


def test_the_axial_design_with_chambers_that_cannot_realise_it_is_refused_by_name():
    from soft_arm_common.errors import ParameterError
    from soft_arm_control.controller import Controller

    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"controller.physical.axial": True})
    with pytest.raises(ParameterError, match=r"controller.physical.axial = true .* allocation.n_c_mode: design"):
        Controller.from_scenario(sc)


def test_the_papers_law_blows_up_on_silicone_with_a_clear_exit(tmp_path):
    """As published: ideal m_c (no chambers, no lag) on the silicone arm with viscous damping only
    (with the Kelvin-Voigt term or through the lagging chambers it does not blow up, but its m_c,
    scaled by rho_J, hardly moves the arm: docs/physical_control.md)."""
    out = subprocess.run([sys.executable, "-m", "soft_arm_bringup.inprocess", str(CONFIG / "silicone_hanging.yaml"),
                          "--set", "controller.law=paper", "--set", "sim.duration=2.0", "--set", "rod.kelvin_voigt=0.0",
                          "--set", "allocation.enabled=false", "--set", "sim.actuator_tau=0.0", "--out", str(tmp_path)],
                         capture_output=True, text=True, timeout=300)
    print("\n" + out.stderr.strip())
    assert out.returncode == 3, out.stdout[-2000:] + out.stderr[-2000:]
    assert "STOPPED at t = " in out.stderr and "numerical blow-up" in out.stderr


def test_target_rotation_derivatives_match_finite_differences():
    s = np.linspace(0, 0.5, 21)

    def sample(t):
        u = 2.0 + np.sin(3.0 * t)
        ph = u * s
        return np.stack([(np.cos(ph) - 1) / u, np.sin(ph) / u], axis=1)
    h = 1e-5
    p = sample(0.3)
    p_t = (sample(0.3 + h) - sample(0.3 - h)) / (2 * h)
    p_tt = (sample(0.3 + h) - 2 * p + sample(0.3 - h)) / h**2
    th, th_t, th_tt = target_rotation(TargetSample(p, p_t, p_tt), s[1] - s[0])
    th_p = tangent_rotation(sample(0.3 + h), np.zeros_like(p), None, s[1] - s[0])[0]
    th_m = tangent_rotation(sample(0.3 - h), np.zeros_like(p), None, s[1] - s[0])[0]
    assert np.allclose(th_t, (th_p - th_m) / (2 * h), rtol=1e-5, atol=1e-7)
    assert np.allclose(th_tt, (th_p - 2 * th + th_m) / h**2, rtol=1e-3, atol=1e-3)


def test_the_anti_windup_acts_by_default_with_the_axial_design_only():
    """auto: the Step 17 law (the axial design) holds its integrals where the chambers fall short;
    Step 10's law keeps the behaviour it shipped with; always and never override both."""
    from soft_arm_common.errors import ParameterError
    from soft_arm_control.physical import PhysicalGains

    assert PhysicalGains(axial=True).holds_unmet and not PhysicalGains().holds_unmet
    assert PhysicalGains(anti_windup="always").holds_unmet
    assert not PhysicalGains(axial=True, anti_windup="never").holds_unmet
    with pytest.raises(ParameterError, match="anti_windup"):
        PhysicalGains(anti_windup=True)


def test_the_dynamic_feedforward_at_rest_is_the_static_one():
    """PhysicalInnerLoop.moment at theta*_t = theta*_tt = 0 is gravity_moment of shape_of(theta*),
    and distal_load is distal_weight's N_g (to rounding): the dynamic feedforward adds the
    motion's inertia and damping, nothing else. In motion, against the rigid body: the straight
    rod turned about its base at alpha [rad/s^2] (every element's theta_tt = alpha, damping off)
    needs the base moment -alpha I_base, I_base = sum_j m_j r_j^2 + sum_e rho J ds [kg m^2]."""
    from soft_arm_control.physical import PhysicalGains, PhysicalInnerLoop, distal_weight

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    inner = PhysicalInnerLoop(sc.sim.rod, PhysicalGains(feedforward="dynamic"), sc.sim.control_period)
    n = sc.sim.rod.n_nodes - 1
    theta, zero = np.linspace(0.0, 0.6, n), np.zeros(n)
    still = inner.moment(theta, zero, zero)
    assert np.allclose(still, inner.gravity_moment(inner.shape_of(theta)), rtol=1e-12, atol=1e-15)
    assert np.allclose(inner.distal_load(theta, zero, zero), distal_weight(sc.sim.rod, inner.grid), rtol=1e-12,
                       atol=0.0)
    rigid = load_scenario(CONFIG / "silicone_hanging.yaml", {"rod.viscous_linear": 0.0, "rod.viscous_angular": 0.0})
    inner = PhysicalInnerLoop(rigid.sim.rod, PhysicalGains(feedforward="dynamic"), rigid.sim.control_period)
    alpha, r = 2.0, inner.grid.ds * np.arange(n + 1)
    i_base = np.sum(inner.node_mass * r**2) + np.sum(inner.element_inertia)
    base = inner.moment(zero, zero, np.full(n, alpha))[0]
    assert base == pytest.approx(-alpha * i_base, rel=1e-12)


def test_the_ramp_carries_its_rates_or_is_quasi_static():
    """ramp_rates true (the default): theta*_t is the time derivative of theta* along the ramp
    (central difference, rel 1e-6); false: theta* is the same, its rates the still target's, 0."""
    from soft_arm_control.physical import PhysicalOuterLoop
    from soft_arm_control.targets import Target
    from soft_arm_sim.stepper import Simulator

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    state, target = Simulator.from_scenario(sc).state, Target.from_scenario(sc)
    loops = {rates: PhysicalOuterLoop(sc.sim.rod, 2.0, ramp_rates=rates) for rates in (True, False)}
    for loop in loops.values():
        loop.command(state, target(0.0))    # the ramp starts at the first state, t = 0

    def at(loop, t):
        state.t = t
        return loop.command(state, target(t))

    h, t = 1e-4, 0.7
    exact = at(loops[True], t)
    rate = (at(loops[True], t + h)[0] - at(loops[True], t - h)[0]) / (2 * h)
    assert np.allclose(exact[1], rate, rtol=1e-6, atol=1e-9 * np.abs(rate).max()) and np.abs(rate).max() > 0.1
    quasi = at(loops[False], t)
    assert np.array_equal(quasi[0], exact[0]) and not quasi[1].any() and not quasi[2].any()


def test_the_slowest_mode_is_the_cantilevers_and_the_filter_a_projection():
    """slow_modes without gravity: omega_1 of the clamped-free beam, 1.8751^2 sqrt(EI / (rho A l^4))
    (Euler-Bernoulli; shear and rotary inertia move it by under 0.1 % at l/r = 50), within 0.5 %
    at N = 51; omega_2 / omega_1 = (4.6941 / 1.8751)^2 within 1 %. The filter is a projection (P P
    = P) that keeps the slow shapes and removes a shape made of the fast modes."""
    from soft_arm_control.physical import slow_modes

    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"rod.gravity": [0.0, 0.0]})
    rod = sc.sim.rod
    omega, modal = slow_modes(rod, 8, 2)
    r, e, rho, length = 0.01, 1.0e6, 1070.0, 0.5
    beam = 1.8751**2 * np.sqrt(e * np.pi * r**4 / 4 / (rho * np.pi * r**2 * length**4))
    print(f"\nomega_1 = {omega[0]:.5f} rad/s, the beam's {beam:.5f}; omega_2 / omega_1 = {omega[1] / omega[0]:.4f}")
    assert omega[0] == pytest.approx(beam, rel=5e-3)
    assert omega[1] / omega[0] == pytest.approx((4.6941 / 1.8751) ** 2, rel=1e-2)
    assert np.allclose(modal @ modal, modal, atol=1e-9 * np.abs(modal).max())
    s = np.linspace(0.0, length, rod.n_nodes)
    slow = np.stack([s**2, np.zeros_like(s)], axis=1).ravel()   # a smooth bend: mostly the first mode
    wiggle = np.stack([np.sin(40 * np.pi * s / length) * s, np.zeros_like(s)], axis=1).ravel()
    assert np.linalg.norm(modal @ slow - slow) < 0.05 * np.linalg.norm(slow)
    assert np.linalg.norm(modal @ wiggle) < 0.05 * np.linalg.norm(wiggle)


def test_the_damping_acts_on_the_rate_of_the_error_only():
    """damping_ratio: an arm on theta*(t) (its shape shape_of(theta*), moving at its rate) gets the
    command without damping, to rounding; at rest while theta* moves, the damping pushes it along
    (the command changes), by 2 zeta / omega_1 G P (rate error)."""
    from soft_arm_control.physical import PhysicalGains, PhysicalInnerLoop, slow_modes, task_gain

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    rod, dt = sc.sim.rod, sc.sim.control_period
    n = rod.n_nodes - 1
    theta, theta_t = np.linspace(0.0, 0.4, n), np.linspace(0.0, 0.3, n)
    loops = {z: PhysicalInnerLoop(rod, PhysicalGains(k_i=0.0, damping_ratio=z), dt) for z in (0.0, 0.3)}
    p = loops[0.0].shape_of(theta)
    v = loops[0.0].shape_rate(theta, theta_t)
    on = {z: loop.m_c(p, theta, theta_t, theta, theta_t, v=v) for z, loop in loops.items()}
    assert np.allclose(on[0.3], on[0.0], rtol=0.0, atol=1e-12 * np.abs(on[0.0]).max())
    still = {z: loop.m_c(p, theta, theta_t, theta, theta_t, v=np.zeros_like(v)) for z, loop in loops.items()}
    omega, modal = slow_modes(rod, 8, 2)
    expected = -loops[0.3].proj.spread @ (2 * 0.3 / omega[0] * (task_gain(rod, 8) @ (modal @ -v.ravel())))
    assert np.allclose(still[0.3] - still[0.0], expected, rtol=1e-9, atol=1e-12 * np.abs(expected).max())
    assert np.abs(expected).max() > 1e-3 * np.abs(still[0.0]).max()


def test_the_dampings_filter_keeps_the_modes_the_command_lags_by_45_degrees_at_most():
    """rate_gain: with the valves modelled at tau = 0.1 s the second mode (18.5 rad/s) lags by
    0.046 + atan(1.85) = 1.13 rad > pi/4 and is left out, the first (5.9 rad/s, 0.55 rad) kept; at
    tau = 1 s even the first lags by 1.41 rad: no damping. Without valves both are kept."""
    from soft_arm_control.physical import DAMPING_PHASE, PhysicalGains, PhysicalInnerLoop, slow_modes

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    rod, dt = sc.sim.rod, sc.sim.control_period
    omega, two = slow_modes(rod, 8, 2)
    for tau, kept in ((0.0, 2), (0.1, 1)):
        loop = PhysicalInnerLoop(rod, PhysicalGains(damping_ratio=0.3, valve_tau=tau), dt)
        assert np.count_nonzero(loop.phase_lag(omega) <= DAMPING_PHASE) == kept
        gain, modal = loop.rate_gain()
        assert gain == pytest.approx(0.6 / omega[0], rel=1e-12)
        assert np.array_equal(modal, two if kept == 2 else slow_modes(rod, 8, 1)[1])
    late = PhysicalInnerLoop(rod, PhysicalGains(damping_ratio=0.3, valve_tau=1.0), dt)
    assert late.phase_lag(omega[0]) > DAMPING_PHASE and late.rate_gain() == (0.0, None)


def test_the_sheared_hold_holds_a_sideways_arm_with_the_feedforward_alone():
    """silicone_hanging turned sideways, the exact model, no integral: the base element carries the
    whole weight as shear, so its section turns from the tangent by the shear angle over half an
    element, which K_2 u(theta*) misses at the base hinge. The sheared hold (hold_inputs on the
    model) makes the feedforward exact: 0.32 % at 5 s against 9.75 % (measured)."""
    sideways = {"sim.duration": 5.0, "rod.gravity": [9.81, 0.0], "controller.physical.k_i": 0.0,
                "controller.physical.k_i_axial": 0.0, "controller.physical.axial": True,
                "allocation.n_c_mode": "design"}
    sc = CONFIG / "silicone_hanging.yaml"
    sheared, unsheared = (run_closed_loop(load_scenario(sc, {**sideways, "controller.physical.shear_hold": on}))
                          for on in (True, False))
    r_s, r_u = (log.p_err[-1] / log.p_err[0] for log in (sheared, unsheared))
    print(f"\nsideways, feedforward alone: {100 * r_s:.3f} % sheared hold, {100 * r_u:.2f} % unsheared")
    assert sheared.error is None and unsheared.error is None
    assert r_s <= 0.01 and r_u >= 0.05


def _sideways_program(duration: float, overrides: dict):
    """silicone_hanging turned sideways tracking a 0.5 Hz pressure program with the Step 17 law, its
    model 5 % heavier than the arm (a weight error a lab has)."""
    import yaml

    raw = yaml.safe_load((CONFIG / "silicone_hanging.yaml").read_text())
    raw["target"] = {"type": "pressure_program", "frequency": 0.5, "duration": duration, "seed": 3}
    law = {"controller.law": "physical", "controller.physical.axial": True, "allocation.n_c_mode": "design",
           "controller.physical.feedforward": "dynamic", "controller.physical.ramp_rates": False,
           "controller.physical.damping_ratio": 0.3, "controller.physical.shear_hold": True,
           "rod.gravity": [9.81, 0.0], "sim.duration": duration,
           "controller.model.density": 1.05 * raw["rod"]["density"]}
    return load_scenario(raw, {**law, **overrides})


def test_from_rest_the_first_command_is_zero_and_the_models_hold_of_the_rest_is_taken_off():
    """rest_offset: at the first, resting state (theta* is its shape) the feedforward is the model's
    hold of a shape the arm holds with nothing; it is taken off that and every later command."""
    from soft_arm_control.controller import Controller
    from soft_arm_control.targets import Target
    from soft_arm_sim.stepper import Simulator

    sc = _sideways_program(1.0, {"controller.physical.rest_offset": True})
    sim, target = Simulator.from_scenario(sc), Target.from_scenario(sc)
    plain = Controller.from_scenario(_sideways_program(1.0, {}))
    ctl = Controller.from_scenario(sc)
    _, first = ctl.step(sim.state, target(0.0))
    _, held = plain.step(sim.state, target(0.0))
    print(f"\nthe model's hold of the rest: max |m_c| {np.abs(held.m_c_design).max():.3e} N m")
    assert np.abs(held.m_c_design).max() > 1e-4          # the heavy model holds the rest with a moment
    assert np.array_equal(first.m_c_design, np.zeros_like(first.m_c_design))
    assert np.array_equal(ctl.inner.inner.rest_m, held.m_c_design)
    # a run-time change rebuilds the stage (the node's post-set): the offset is the first state's still
    again = Controller.from_scenario(sc).inner.keep_learnt(ctl.inner)
    assert again.inner.rest_m is ctl.inner.inner.rest_m and again.inner.rest_n is ctl.inner.inner.rest_n
    assert again.inner.rest_n is not None


def test_from_rest_a_sideways_arm_with_a_heavy_model_tracks_a_program():
    """The same arm and program, 6 s: with the feedforward from the arm's rest the weight error
    enters by the motion from rest, not whole (RMS of ||p~|| after 2 s over the motion's
    amplitude: 7.4 % against 28.9 %, measured)."""
    from soft_arm_study.run_case import case_metrics

    rms = {}
    for on in (False, True):
        sc = _sideways_program(6.0, {"controller.physical.rest_offset": on})
        log = run_closed_loop(sc)
        assert log.error is None
        rms[on] = case_metrics(log, sc)["p_err_rms_rel"]
    print(f"\nsideways, model 5 % heavy, 0.5 Hz program: RMS {100 * rms[False]:.1f} % -> {100 * rms[True]:.1f} % "
          "from rest")
    assert rms[True] <= 0.10 and rms[False] >= 0.2


def test_from_rest_needs_an_arm_that_starts_at_rest():
    from soft_arm_bringup.scenario import ScenarioError

    with pytest.raises(ScenarioError, match=r"rest_offset = True needs the arm to start at rest.*'straight'"):
        load_scenario(CONFIG / "silicone_hanging.yaml", {"controller.physical.rest_offset": True,
                                                         "initial.type": "straight"})
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {"controller.physical.rest_offset": True})
    assert sc.initial == "static"


def test_the_integral_filter_low_passes_the_integrals_input_exactly_for_a_held_error():
    """controller.physical.integral_filter tau_f: for a shape error held still, the integral's input
    after n steps is (1 - a^n) G e with a = exp(-dt / tau_f), so the integral is dt sum_j (1 - a^j)
    G e; without the filter it is n dt G e, as before."""
    from soft_arm_control.physical import PhysicalGains, PhysicalInnerLoop

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    rod, dt = sc.sim.rod, sc.sim.control_period
    theta_star = np.zeros(rod.n_nodes - 1)
    loops = {tf: PhysicalInnerLoop(rod, PhysicalGains(k_i=1.0, integral_filter=tf), dt) for tf in (0.0, 0.3)}
    p = loops[0.0].shape_of(np.linspace(0.0, 0.3, rod.n_nodes - 1))
    ge = loops[0.0].gain @ (p - loops[0.0].shape_of(theta_star)).ravel()
    n = 50
    for loop in loops.values():
        for _ in range(n):
            loop.m_c(p, theta_star, theta_star, theta_star, theta_star)
    a = np.exp(-dt / 0.3)
    want = dt * sum(1.0 - a ** j for j in range(1, n + 1)) * ge
    assert np.allclose(loops[0.3].integral, want, rtol=1e-12, atol=0.0)
    assert np.allclose(loops[0.3].integral_input, (1.0 - a ** n) * ge, rtol=1e-12, atol=0.0)
    plain = np.zeros_like(ge)
    for _ in range(n):
        plain = plain + dt * ge
    assert np.allclose(loops[0.0].integral, plain, rtol=1e-12, atol=0.0)
    assert np.abs(loops[0.3].integral).max() < 0.5 * np.abs(plain).max()   # it lags: not the plain one


def test_the_integral_filter_lets_the_model_take_the_rate_that_settles_a_lightly_damped_arm(step17_rest_law):
    """Seed 16's upright arm 65 (c 0.084 1/s, 100 Hz; the feedforward from rest): a 3.16 Hz mode
    decays at 0.051 1/s on the model and lags too much for the damping's filter. The integral
    feeds it back as a negative damping (about k_i / omega^2): on the model k_i = 0.5 makes it grow
    (rho > 1), so the disturbance rule's gain margin held k_i to 0.0686 1/s and the arm was 6.05 %
    at 10 s. The input low-passed over 0.3 s cuts that by 1 / (1 + (omega tau_f)^2) (35 x at 20
    rad/s): on the model k_i = 0.5 decays, and the arm settles (<= 1 % at 10 s)."""
    from soft_arm_bringup.preflight import designed, loop_margin
    from soft_arm_study.population import draw_arm

    law = {**step17_rest_law, "sim.duration": 10.0}
    base = draw_arm(16, 65).scenario("static")
    rho, ratio = {}, {}
    for tf in (0.0, 0.3):
        fixed = load_scenario(base, {**law, "controller.physical.integral_filter": tf, "preflight.design_k_i": False,
                                     "controller.physical.k_i": 0.5})
        rho[tf] = loop_margin(designed(fixed, say=lambda _: None)).rho
        log = run_closed_loop(load_scenario(base, {**law, "controller.physical.integral_filter": tf}))
        assert log.error is None
        ratio[tf] = log.p_err[-1] / log.p_err[0]
    print(f"\nmodel at k_i 0.5: rho {rho[0.0]:.6f} unfiltered, {rho[0.3]:.6f} filtered; the arm at 10 s (k_i from "
          f"the model): {100 * ratio[0.0]:.3g} % unfiltered, {100 * ratio[0.3]:.3g} % filtered")
    assert rho[0.0] > 1.0 > rho[0.3]
    assert ratio[0.0] > 0.02 and ratio[0.3] <= 0.01


def _adapt_on_scaled_arm(truth: np.ndarray):
    """The loop of adapt (no integral, no valves) after 4 s on an arm whose hold is the model's
    two parts scaled by truth, moving from rest through shapes that excite both, its chambers'
    moment exactly that hold; and the last state's (m_c, the arm's hold from rest)."""
    from soft_arm_control.physical import PhysicalGains, PhysicalInnerLoop

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    rod, dt = sc.sim.rod, sc.sim.control_period
    loop = PhysicalInnerLoop(rod, PhysicalGains(adapt=2.0, feedforward="dynamic", shear_hold=True,
                                                rest_offset=True, k_i=0.0), dt)
    s = loop.grid.s_nodes[:-1] / rod.length
    phi_last = None
    for k in range(int(4.0 / dt)):
        t = k * dt
        phi = 0.4 * (1.0 - np.cos(1.3 * t)) * s + 0.3 * (1.0 - np.cos(2.1 * t)) * s**2   # from rest
        phi_t = 0.4 * 1.3 * np.sin(1.3 * t) * s + 0.3 * 2.1 * np.sin(2.1 * t) * s**2
        phi_tt = np.zeros_like(phi) if phi_last is None else (phi_t - phi_last) / dt
        phi_last = phi_t
        loop.realised(truth @ loop.hold_parts(phi, phi_t, phi_tt))   # what the arm needs at this state
        m_c = loop.m_c(loop.shape_of(phi), phi, phi_t, phi, phi_t, phi_tt, v=loop.shape_rate(phi, phi_t))
    return loop, m_c, truth @ (loop.hold_parts(phi, phi_t, phi_tt) - loop.measured0)


def test_adapt_recovers_the_scales_of_an_arm_whose_hold_is_the_models_scaled(monkeypatch):
    """adapt's estimate on its own equation: an arm E 20 % stiffer and rho 10 % lighter than the
    model (its hold the model's elastic part x 1.2, its weight's x 0.9). Without the ridge and the
    prior the least squares recovers the pair to 1e-9 and the feedforward is the arm's hold; the
    shipped ones (1 % of each scale's weight, which the two parts' correlation amplifies, and a
    0.01 rad bend's moment over the memory) leave at most a tenth of the error."""
    from soft_arm_control import physical

    truth = np.array([1.2, 0.9])
    loop, _, _ = _adapt_on_scaled_arm(truth)
    print(f"\nadapt: scales {loop.scale} (truth {truth}), ridge {physical.ADAPT_RIDGE}")
    assert np.all(np.abs(loop.scale - truth) <= 0.1 * np.abs(truth - 1.0))
    monkeypatch.setattr(physical, "ADAPT_RIDGE", 0.0)
    monkeypatch.setattr(physical, "ADAPT_PRIOR", 0.0)
    loop, m_c, held = _adapt_on_scaled_arm(truth)
    assert np.allclose(loop.scale, truth, rtol=0.0, atol=1e-9)
    assert np.abs(m_c - held).max() <= 1e-9 * np.abs(held).max()


def test_adapt_removes_the_lag_an_upright_arm_has_on_the_models_e():
    """Population arm 32 of seed 18 (upright, the model's E 18 % high): with the default design its
    program to 0.5 Hz lags at 17 % RMS of the amplitude (the model's E: 1.73 % with it exact);
    with the scales estimated online it tracks within the exact model's figure (1.54 %) plus
    a third. The pre-flight designs its gains on the model with adapt off (the same k_i)."""
    from soft_arm_bringup.preflight import LoopMap, designed
    from soft_arm_control import metrics
    from soft_arm_study.population import draw_arm

    arm = draw_arm(18, 32)
    rms = {}
    for adapt in (0.0, 2.0):
        sc = load_scenario(arm.scenario("program_0.5"), {"controller.law": "physical",
                                                         "controller.physical.adapt": adapt})
        log = run_closed_loop(sc)
        rms[adapt] = metrics.motion(log.weights, log.p, log.p_star, log.t)["p_err_rms_rel"]
    print(f"\narm 32 of seed 18, program to 0.5 Hz: RMS {100 * rms[0.0]:.3g} % without adapt, "
          f"{100 * rms[2.0]:.3g} % with")
    assert rms[0.0] > 0.10 and rms[2.0] <= 0.03
    assert LoopMap(sc).ctl.settings.physical.adapt == 0.0
    k_i = {a: designed(load_scenario(arm.scenario("static"), {"controller.law": "physical",
                                                               "controller.physical.adapt": a}),
                       say=lambda _: None, warn=lambda _: None).sections["controller"]["physical"].get("k_i")
           for a in (0.0, 2.0)}
    assert k_i[0.0] == k_i[2.0]


def test_adapt_moves_out_of_the_integral_only_what_it_holds_of_the_feedforwards_change():
    """move_held: the feedforward grows by c; an integral whose moment (-k_i I) holds all of c, half
    of it, twice it, or its opposite gives up c, c / 2, c, and nothing: the command moves by 0,
    c / 2, 0 and c."""
    from soft_arm_control.physical import PhysicalGains, PhysicalInnerLoop

    sc = load_scenario(CONFIG / "silicone_hanging.yaml")
    loop = PhysicalInnerLoop(sc.sim.rod, PhysicalGains(adapt=2.0, k_i=0.4), sc.sim.control_period)
    c = np.linspace(1.0, 2.0, loop.gains.segments) * 1e-3
    for holds, command_moves in ((1.0, 0.0), (0.5, 0.5), (2.0, 0.0), (-1.0, 1.0)):
        loop.integral = -holds * c / 0.4
        before = -0.4 * loop.integral
        loop.move_held(c)
        moved = c - (before - (-0.4 * loop.integral))   # the feedforward's c less what the integral gave up
        assert np.allclose(moved, command_moves * c, rtol=0.0, atol=1e-15), holds
