"""Step 17's scenarios (item 8): silicone_vacuum, thick_upright and silicone_tracking run through
the node graph exactly as in process (the integral's rate designed by the launcher's pre-flight
as by the in-process loop), and the static ones meet the static criterion in process."""
import re
import subprocess
from pathlib import Path

import numpy as np
import pytest
from soft_arm_bringup.bag.read import read_bag
from soft_arm_bringup.closed_loop import run_closed_loop
from soft_arm_bringup.preflight import designed
from soft_arm_bringup.scenario import load_scenario
from soft_arm_control.physical import DEFAULT_DESIGN
from soft_arm_study.population_report import GROWTH, GROWTH_FLOOR, SETTLE

ROOT = Path(__file__).resolve().parents[1]
CONFIG = ROOT / "ros2_ws/src/soft_arm_bringup/config"
LAUNCH = ROOT / "ros2_ws/install/soft_arm_bringup/lib/soft_arm_bringup/launch_graph"
SCENARIOS = ("silicone_vacuum", "thick_upright", "silicone_tracking")


# The valves' slew limit binds within the first second at 20 kPa/s (the shipped 100 kPa/s binds
# after 2 s, when the program has faded in).
SLOW_VALVES = {"sim.actuator_slew": 2e4}
# The stiff stepper in the simulator, the target's response (a pressure program) and nowhere else.
STIFF = {"sim.integrator": "sdirk2"}


@pytest.mark.ros
@pytest.mark.parametrize(("name", "sets"), [*((n, {}) for n in SCENARIOS), ("silicone_tracking", SLOW_VALVES),
                                            ("silicone_tracking", STIFF)],
                         ids=[*SCENARIOS, "silicone_tracking, slow valves", "silicone_tracking, sdirk2"])
def test_a_step17_scenario_through_the_graph_is_its_in_process_run(name, sets, tmp_path):
    out = tmp_path / "run"
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={v}")]
    res = subprocess.run([str(LAUNCH), name, "--duration", "1.0", "--out", str(out), *args], capture_output=True,
                         text=True, timeout=600)
    assert res.returncode == 0, (res.stdout[-2000:], res.stderr[-2000:])
    sc = load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": 1.0, **sets})
    if sets == SLOW_VALVES:   # the limit binds: the run differs from one with free valves
        free = run_closed_loop(load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": 1.0, "sim.actuator_slew": 0}))
        assert np.abs(free.p - run_closed_loop(sc).p).max() > 1e-6
    k_i = designed(sc, say=lambda _: None, warn=pytest.fail).sections["controller"]["physical"]["k_i"]
    said = re.search(r"^\[main\] pre-flight: controller\.physical\.k_i = (\S+) 1/s from the model", res.stdout, re.M)
    assert said and float(said.group(1)) == k_i, res.stdout[-2000:]
    assert "pre-flight margin of the physical law" in res.stdout and "UNSTABLE" not in res.stdout
    if sets == STIFF:   # the stepper acts: the run differs from Verlet's
        assert "integrator=sdirk2" in (out / "logs" / "soft_arm_sim.log").read_text()
        verlet = run_closed_loop(load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": 1.0}))
        assert np.abs(verlet.p - run_closed_loop(sc).p).max() > 1e-9
    graph, ref = read_bag(out / "bag"), run_closed_loop(sc)
    assert graph.p.shape == ref.p.shape == (201, sc.sim.rod.n_nodes, 2)
    gap = max(np.abs(graph.p - ref.p).max(), np.abs(graph.theta - ref.theta).max())
    print(f"\n{name}: k_i = {k_i:g} 1/s in both; graph vs in process over 200 steps: max |p, theta gap| = {gap:.1e}")
    assert gap <= 1e-12   # a few units in the last place (2.1e-15 and 3.9e-15 on the static ones: the clock)


@pytest.mark.parametrize(("name", "until"), [("silicone_vacuum", 30.0), ("thick_upright", 60.0)])
def test_the_static_step17_scenarios_settle_to_1_percent_by_10_s_and_do_not_grow(name, until):
    """Step 17's static criterion (item 5 for the upright arm), as the population report judges
    it: ||p~||(10 s) <= 1 % of ||p~||(0), no growth (its max over the run's last 10 s at most
    GROWTH x the 10 s value, or below GROWTH_FLOOR), pressures within the chambers' bounds."""
    sc = load_scenario(CONFIG / f"{name}.yaml", {"sim.duration": until})
    log = run_closed_loop(sc)
    assert log.error is None
    ratio = log.p_err / log.p_err[0]
    at_10 = ratio[np.searchsorted(log.t, 10.0)]
    late = ratio[log.t >= until - 10.0 - 1e-9].max()
    a = sc.sections["allocation"]
    print(f"\n{name}: ||p~|| / ||p~||(0) {100 * at_10:.3g} % at 10 s, max over the last 10 s {100 * late:.3g} %, at "
          f"{until:g} s {100 * ratio[-1]:.3g} %; pressures {log.pressures.min() / 1e3:.1f} to "
          f"{log.pressures.max() / 1e3:.1f} kPa")
    assert at_10 <= SETTLE and (late <= GROWTH * at_10 or late <= GROWTH_FLOOR)
    assert a["p_min"] <= log.pressures.min() and log.pressures.max() <= a["p_max"]


@pytest.mark.parametrize(("scale", "bound"), [({}, 0.05), ({"youngs_modulus": 0.8, "density": 1.1}, 0.15)])
def test_silicone_tracking_follows_its_1_hz_program_within_item_4s_bounds(scale, bound):
    """Step 17 item 4 at 1 Hz, in process: RMS of ||p~|| after 2 s over the motion's amplitude
    <= 5 % with the exact model and <= 15 % with E -20 %, rho +10 %, through valves that slew at
    100 kPa/s, under the physical law's default design (1.05 % and 1.56 %; 1.05 and 1.57 % with
    design adaptive, 1.03 and 3.42 % with design step17, without the scales' estimate; the law it shipped with
    before, 0.93 % and 4.06 %). The dynamic feedforward that leads the valves (feedforward: dynamic,
    valve_tau, valve_dead_time) carries it: with the static one the same loop tracked at 209 %
    (docs/physical_control.md)."""
    from soft_arm_control.metrics import motion

    sc = load_scenario(CONFIG / "silicone_tracking.yaml", {"controller.model": {"scale": scale}} if scale else {})
    log = run_closed_loop(designed(sc, say=lambda _: None, warn=pytest.fail))
    assert log.error is None
    rms = motion(log.weights, log.p, log.p_star, log.t)["p_err_rms_rel"]
    print(f"\nsilicone_tracking, model scale {scale or 'exact'}: RMS / amplitude {100 * rms:.3g} %; pressures "
          f"{log.pressures.min() / 1e3:.1f} to {log.pressures.max() / 1e3:.1f} kPa")
    assert rms <= bound


STEP17_LAW = {"controller.physical.axial": True, "allocation.n_c_mode": "design", "preflight.design_k_i": True,
              "controller.physical.feedforward": "dynamic", "controller.physical.ramp_rates": False,
              "preflight.design_lead": True}


def test_damping_from_feedback_settles_a_lightly_damped_arm():
    """Step 17 item 3: silicone_hanging at viscous damping 0.05 1/s (damping ratio of its first
    mode about 0.004) under the Step 17 law: with damping_ratio 0.3 from the feedback ||p~|| is
    within 1 % of ||p~||(0) at 10 s and does not grow to 20 s; without it, the same law is ten
    times further off at 10 s (1.07 % against 0.013 %, docs/physical_control.md)."""
    at_10 = {}
    for zeta in (0.0, 0.3):
        sc = load_scenario(CONFIG / "silicone_hanging.yaml", {
            **STEP17_LAW, "controller.physical.damping_ratio": zeta, "rod.viscous_linear": 0.05,
            "rod.viscous_angular": 0.05, "sim.duration": 20.0})
        log = run_closed_loop(designed(sc, say=lambda _: None, warn=pytest.fail))
        assert log.error is None
        ratio = log.p_err / log.p_err[0]
        at_10[zeta] = ratio[np.searchsorted(log.t, 10.0)]
        late = ratio[log.t >= 10.0 - 1e-9].max()
        print(f"\ndamping_ratio {zeta}: {100 * at_10[zeta]:.3g} % at 10 s, max over 10-20 s {100 * late:.3g} %")
    assert at_10[0.3] <= SETTLE and (late <= GROWTH * at_10[0.3] or late <= GROWTH_FLOOR)
    assert at_10[0.3] <= 0.1 * at_10[0.0]


def test_the_displacement_weight_keeps_the_default_design_off_the_allocations_kink_at_low_damping():
    """Step 17 item 3 on silicone_hanging at viscous damping 0.05 1/s under the physical law's
    default design: its exact hold vents chamber 1 (the target's), so the loop sits on the
    allocation's kink, where cancel_weight gives up the moment, and rings (1.79 % at 10 s, after
    6.9 % at 4 s); allocation.design_weight displacement keeps the moment there and the arm
    settles (0.032 %, docs/physical_control.md), and so does at_p_min, which blends it in only on
    the segments whose chamber sits at p_min, by how much of the moment goes unmet (0.112 %)."""
    at_10 = {}
    for weight in ("cancel", "displacement", "at_p_min"):
        sc = load_scenario(CONFIG / "silicone_hanging.yaml", {
            "controller.physical.design": "step17", "allocation.n_c_mode": "design",
            "allocation.design_weight": weight, "rod.viscous_linear": 0.05, "rod.viscous_angular": 0.05,
            "sim.duration": 10.0})
        log = run_closed_loop(sc)
        assert log.error is None
        at_10[weight] = log.p_err[-1] / log.p_err[0]
        print(f"\ndesign_weight {weight}: {100 * at_10[weight]:.3g} % at 10 s")
    assert at_10["cancel"] > SETTLE and at_10["displacement"] <= 0.1 * SETTLE and at_10["at_p_min"] <= 0.25 * SETTLE
    # item 3 on the default design (adaptive_at_p_min: at_p_min with the scales' estimate), 0.120 %
    sc = load_scenario(CONFIG / "silicone_hanging.yaml", {
        "controller.physical.design": DEFAULT_DESIGN, "allocation.n_c_mode": "design", "rod.viscous_linear": 0.05,
        "rod.viscous_angular": 0.05, "sim.duration": 10.0})
    assert sc.sections["allocation"]["design_weight"] == "at_p_min"
    log = run_closed_loop(sc)
    print(f"design {DEFAULT_DESIGN}: {100 * log.p_err[-1] / log.p_err[0]:.3g} % at 10 s")
    assert log.error is None and log.p_err[-1] / log.p_err[0] <= 0.25 * SETTLE
