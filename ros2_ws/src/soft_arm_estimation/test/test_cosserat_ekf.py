"""The EKF on the Cosserat rod (soft_arm_estimation.cosserat_ekf): the marker matrix is the
sensor's interpolation, the estimate converges to the true state with noiseless
markers at every node, it follows a driven arm through the sensor's latency, and a dropout of
every marker for 0.2 s grows its covariance, which recovers after."""
import numpy as np
import pytest
from soft_arm_estimation.cosserat_ekf import CosseratEKF, CosseratEKFSettings, marker_matrix, model_simulator
from soft_arm_model.rod import Rod, RodKinematics
from soft_arm_model.rod_params import rod_from_dict
from soft_arm_sim.mocap import MocapSensor, MocapSettings, marker_positions

# paper_damped's rod: N = 11, L = 0.5 m, Kelvin-Voigt damping, gravity 0.1 m/s^2 along +z
ROD = {"model": "paper", "n_nodes": 11, "length": 0.5, "k3": [1.0, 1.5], "k4": 1.0, "k5": 1.5,
       "k5_reading": "proportional", "gravity": [0.0, 0.1], "kelvin_voigt": 0.1}
T = 0.005
STEPPING = {"substeps": "auto", "actuator_tau": 0.0}


def bent(rod: Rod, kappa: float = 2.0) -> RodKinematics:
    """The rod bent into an arc of curvature kappa [1/m], at rest."""
    st = RodKinematics.straight(rod.grid)
    s = rod.grid.s_nodes
    st.p[:] = np.stack([(np.cos(kappa * s) - 1.0) / kappa, np.sin(kappa * s) / kappa], axis=1)
    st.theta[:] = kappa * 0.5 * (s[1:] + s[:-1])
    return st


def command(k: int, n: int) -> np.ndarray:
    """m_c (N-1,) [N m]: a moment that swings the arm at 1 Hz."""
    return np.full(n - 1, 0.4 * np.sin(2 * np.pi * 1.0 * k * T))


def test_the_marker_matrix_is_the_sensors_interpolation():
    rod = Rod(rod_from_dict(ROD))
    s_markers = np.array([0.05, 0.13, 0.25, 0.4, 0.5])
    p = bent(rod).p
    np.testing.assert_allclose(marker_matrix(rod.grid.s_nodes, s_markers) @ p,
                               marker_positions(rod.grid.s_nodes, p, s_markers), rtol=0, atol=1e-15)


def _run(ekf, truth, steps, sensor, hide=(), start=0):
    """Drive the true arm and the filter `steps` control steps with command(); the sensor's samples
    (all markers hidden at steps in `hide`) go to the filter when delivered. Returns the estimates'
    errors in p [m] (max over nodes), in theta [rad], and their tip_std [m], per step."""
    n = truth.rod.grid.n_nodes
    err_p, err_th, std = [], [], []
    for k in range(start, start + steps):
        t = k * T
        sensor.sample(t, truth.state.p)
        for x in sensor.ready(t):
            visible = x.visible & (round(x.t / T) not in hide)
            ekf.update(x.t, x.p, visible, x.noise)
        e = ekf.estimate(t)
        err_p.append(np.abs(e.p - truth.state.p).max())
        err_th.append(np.abs(e.theta - truth.state.theta).max())
        std.append(e.tip_std)
        m_c = command(k, n)
        ekf.apply(k, m_c)
        truth.step(m_c)
    return np.array(err_p), np.array(err_th), np.array(std)


def test_noiseless_markers_at_every_node_converge_to_the_true_state():
    """The filter starts straight, the arm bent 2 1/m and released: with exact markers at every
    node (sigma 1e-6 m told to the filter, no latency) the first update puts the nodes on the
    markers, and the sections' angles, which no marker sees, converge through the model from the
    prior's error (the bend's, 0.88 rad at the tip) to below 5e-4 rad by 8 s (slower than without
    the disturbance states, which the filter is told can drift: 1e-4 rad by 1 s with none)."""
    truth = model_simulator(ROD, T, STEPPING)
    truth.state = bent(truth.rod)
    s = truth.rod.grid.s_nodes
    sensor = MocapSensor(MocapSettings(arc_lengths=tuple(s[1:]), noise=1e-6, latency=0.0, rate=200.0), s)
    ekf = CosseratEKF(CosseratEKFSettings(initial_std=0.05), model_simulator(ROD, T, STEPPING), sensor.s)
    err_p, err_th, _ = _run(ekf, truth, 1600, sensor)
    print(f"\nEKF, markers at every node: max error of p {err_p[0]:.3e} -> {err_p[-1]:.3e} m, "
          f"theta {err_th[0]:.3e} -> {err_th[-1]:.3e} rad")
    assert err_th[0] > 0.5
    assert err_p[-50:].max() < 1e-5 and err_th[-50:].max() < 5e-4


def test_it_follows_a_driven_arm_through_the_latency_with_five_noisy_markers():
    truth = model_simulator(ROD, T, STEPPING)
    s = truth.rod.grid.s_nodes
    sensor = MocapSensor(MocapSettings(), s)   # 5 markers, 100 Hz, 0.5 mm, 10 ms
    ekf = CosseratEKF(CosseratEKFSettings(), model_simulator(ROD, T, STEPPING), sensor.s)
    err_p, _, std = _run(ekf, truth, 400, sensor)
    rms_after = np.sqrt(np.mean(err_p[100:] ** 2))
    print(f"\nEKF, 5 markers at 0.5 mm, 10 ms latency, an arm swung at 1 Hz: max-node error RMS after 0.5 s "
          f"{1e3 * rms_after:.3f} mm, tip std {1e3 * std[-1]:.3f} mm")
    assert rms_after < 0.5e-3          # [m] below the markers' own noise
    assert 0 < std[-1] < 1e-3


def test_exact_markers_do_not_break_the_update():
    """A sensor without noise (mocap.noise 0): the update assumes SIGMA_FLOOR. With sigma 0 itself
    the innovation's covariance went singular on the population's arm 3 (seed 16, sideways,
    its model 10 % light): the loop on the estimate blew up at 1.08 s. Now 1.5 s run, on the arm."""
    from soft_arm_bringup.closed_loop import run_closed_loop
    from soft_arm_bringup.scenario import load_scenario
    from soft_arm_study.population import draw_arm

    sc = load_scenario(draw_arm(16, 3).scenario("static"), {
        "estimation.enabled": True, "estimation.method": "cosserat_ekf", "mocap.noise": 0.0})
    log = run_closed_loop(sc, duration=1.5)
    err = np.abs(log.est_p - log.p).max()
    print(f"\nEKF, 5 exact markers on arm 3: {log.error or 'no blow-up'}; max error of p {1e3 * err:.4f} mm")
    assert log.error is None and err < 0.1e-3


def test_a_model_that_blows_up_starts_the_filter_again():
    """A sample whose markers sit 5 m either side of the arm, told as exact (sigma 1 um), kicks the
    model's mean into a state it blows up from: the filter starts again from its initial state and
    prior (counted in resets) instead of raising, and the markers that follow bring it back."""
    truth = model_simulator(ROD, T, STEPPING)
    s = truth.rod.grid.s_nodes
    sensor = MocapSensor(MocapSettings(), s)
    ekf = CosseratEKF(CosseratEKFSettings(), model_simulator(ROD, T, STEPPING), sensor.s)
    _run(ekf, truth, 100, sensor)
    wild = marker_positions(s, truth.state.p, sensor.s)
    wild[::2, 0] += 5.0
    wild[1::2, 0] -= 5.0
    ekf.update(100 * T, wild, np.ones(len(sensor.s), bool), 1e-6)
    err_p, _, _ = _run(ekf, truth, 400, sensor, start=100)
    print(f"\nEKF kicked 5 m off: {ekf.resets} reset(s); max-node error {1e3 * err_p[-50:].max():.3f} mm "
          f"over the last 0.25 s of 2 s")
    assert ekf.resets >= 1
    assert np.all(np.isfinite(err_p)) and err_p[-50:].max() < 1e-3


def test_a_dropout_of_every_marker_grows_the_covariance_which_recovers():
    truth = model_simulator(ROD, T, STEPPING)
    s = truth.rod.grid.s_nodes
    sensor = MocapSensor(MocapSettings(), s)
    ekf = CosseratEKF(CosseratEKFSettings(), model_simulator(ROD, T, STEPPING), sensor.s)
    hide = set(range(200, 240))   # samples taken in 1.0-1.2 s
    err_p, _, std = _run(ekf, truth, 400, sensor, hide)
    before, during, after = std[195], std[200:244].max(), std[-1]
    print(f"\nEKF, every marker hidden 0.2 s: tip std {1e3 * before:.3f} -> {1e3 * during:.3f} -> "
          f"{1e3 * after:.3f} mm; max error {1e3 * err_p[200:250].max():.3f} mm in it")
    assert during > 1.5 * before and after < 0.7 * during
    assert np.all(np.isfinite(err_p)) and err_p[-50:].max() < 1e-3   # [m] recovered


def test_bad_settings_are_refused_by_name():
    from soft_arm_common.errors import ParameterError

    with pytest.raises(ParameterError, match="acceleration_noise"):
        CosseratEKFSettings(acceleration_noise=0.0)
    with pytest.raises(ParameterError, match="relinearise"):
        CosseratEKFSettings(relinearise=-1.0)


def test_the_reduced_covariance_on_every_mode_is_the_full_filter():
    """covariance_modes = 3 (N - 1), every mode: the basis is square and M-orthonormal, so the
    filter on the modal coordinates is the full one in other coordinates (estimates within 1e-9
    of a millimetre-sized error, the tip's standard deviation within 1e-6 of itself)."""
    runs = []
    for modes in (0, 30):
        truth = model_simulator(ROD, T, STEPPING)
        sensor = MocapSensor(MocapSettings(), truth.rod.grid.s_nodes)
        ekf = CosseratEKF(CosseratEKFSettings(covariance_modes=modes), model_simulator(ROD, T, STEPPING), sensor.s)
        runs.append((_run(ekf, truth, 300, sensor), ekf.P.shape))
    (full, full_shape), (reduced, reduced_shape) = runs
    print(f"\nall 30 modes: P {reduced_shape} against {full_shape}; max difference of the errors "
          f"{np.abs(full[0] - reduced[0]).max():.1e} m, of tip_std {np.abs(full[2] - reduced[2]).max():.1e} m")
    assert reduced_shape == full_shape == (66, 66)
    assert np.abs(full[0] - reduced[0]).max() < 1e-9
    np.testing.assert_allclose(reduced[2], full[2], rtol=1e-6)


def test_the_reduced_covariance_on_the_slowest_modes_follows_the_arm_as_the_full_one():
    """covariance_modes = 6 of the paper rod's 30: P is 18 square (6 amplitudes, 6 rates, 6
    disturbances) against 66, and the driven arm is followed as closely (the full filter's
    max-node error RMS after 0.5 s within 10 %)."""
    rms, shapes = {}, {}
    for modes in (0, 6):
        truth = model_simulator(ROD, T, STEPPING)
        sensor = MocapSensor(MocapSettings(), truth.rod.grid.s_nodes)
        ekf = CosseratEKF(CosseratEKFSettings(covariance_modes=modes), model_simulator(ROD, T, STEPPING), sensor.s)
        err_p, _, std = _run(ekf, truth, 400, sensor)
        rms[modes], shapes[modes] = np.sqrt(np.mean(err_p[100:] ** 2)), ekf.P.shape
        assert 0 < std[-1] < 1e-3
    print(f"\n6 modes: P {shapes[6]}, max-node error RMS {1e3 * rms[6]:.4f} mm (full {1e3 * rms[0]:.4f} mm)")
    assert shapes[6] == (18, 18)
    assert rms[6] <= 1.1 * rms[0] and rms[6] < 0.5e-3
