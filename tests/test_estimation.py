"""The vehicle as it is flown: the plants' IMU and mocap read-outs, the imu/mocap stages, the ekf."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import chi2

from quadctl.errors import ConfigError
from quadctl.frames import quat_rotate_back
from quadctl.plant import make_plant
from quadctl.runner import fly
from quadctl.stages import Ekf, Imu, Mocap, parse_stage
from quadctl.stages.ekf import NEES_DOF

MOVING = dict(position=(1.0, -2.0, 3.0), euler=(0.3, -0.2, 0.7), velocity=(0.5, -0.4, 0.3), body_rates=(0.6, -0.5, 0.4))


def _excite(plant, step: int) -> None:
    plant.apply_command(14.0 + 2.0 * math.sin(0.3 * step), 0.2 * math.cos(0.2 * step), -0.15, 0.05 * math.sin(0.1 * step))
    plant.set_disturbance((0.3, -0.2, 0.1), (0.4, 0.1, -0.2))


@pytest.mark.parametrize("name", ["mujoco", "rotors", "analytic", "newton-euler"])
def test_readout_is_specific_force_and_body_rate_of_the_state_the_step_started_from(name):
    """f = R^T (a - g) with a the velocity's change over the step (RK4: to O(dt^2) of the mean), the
    gyro the body rates, and the mocap pose, all of the state before the step (MuJoCo's sensor timing)."""
    plant = make_plant(name)
    readout = plant.sensor_readout()
    plant.reset(**MOVING)
    for step in range(20):
        _excite(plant, step)
        before_v, before_q, before_p, before_w = np.array(plant.velocity()), plant.quaternion(), np.array(plant.position()), np.array(plant.body_rates())
        plant.step()
        mean_a = (np.array(plant.velocity()) - before_v) / plant.dt
        f = np.array(quat_rotate_back(*before_q, mean_a[0], mean_a[1], mean_a[2] + plant.params.gravity))
        # the read-out is the acceleration at the step's start; the velocity change is its mean over the step
        assert np.allclose(readout[0:3], f, atol=0.05 * max(1.0, np.abs(f).max())), (step, readout[0:3], f)
        assert np.allclose(readout[3:6], before_w, atol=1e-12)
        assert np.allclose(readout[6:9], before_p, atol=1e-12)
        assert np.allclose(readout[9:13], before_q, atol=1e-12)


def test_analytic_plant_reads_what_mujoco_reads():
    """From the same state, command and disturbance, eq. (6)'s read-out against MuJoCo's sensordata
    (generalized wrench: exact through the step): the same translational dynamics, so the specific
    force to 1e-9 m/s^2; the gyro, the pose and the quaternion of the same state to 1e-12."""
    rng = np.random.default_rng(7)
    plants = [make_plant(n) for n in ("mujoco-generalized", "analytic")]
    readouts = [p.sensor_readout() for p in plants]
    for trial in range(10):
        start = dict(position=tuple(rng.uniform(-2, 2, 3)), euler=tuple(rng.uniform(-0.6, 0.6, 3)), velocity=tuple(rng.uniform(-1, 1, 3)),
                     body_rates=tuple(rng.uniform(-1, 1, 3)))  # fmt: skip
        for p in plants:
            p.reset(**start)
            _excite(p, trial)
            p.step()
        a, b = readouts
        assert np.allclose(a[0:3], b[0:3], rtol=0, atol=1e-9), (trial, a[0:3], b[0:3])
        assert np.allclose(a[3:9], b[3:9], rtol=0, atol=1e-12)
        assert abs(abs(a[9:13] @ b[9:13]) - 1.0) < 1e-12


def test_hover_reads_gravity_along_body_z():
    plant = make_plant("mujoco")
    readout = plant.sensor_readout()
    plant.reset(position=(0.0, 0.0, 1.0))
    plant.apply_command(plant.params.mass * plant.params.gravity, 0.0, 0.0, 0.0)
    plant.step()
    assert np.allclose(readout[0:3], (0.0, 0.0, plant.params.gravity), atol=1e-9)


def _noiseless():
    return [Imu(accel_density=0.0, gyro_density=0.0, accel_walk=0.0, gyro_walk=0.0), Mocap(position_noise=0.0, attitude_noise=0.0, dropout=0.0), Ekf()]


def test_noiseless_sensors_estimate_follows_the_truth():
    """Zero noise: the filter pins its estimate to the exact frame of t_k - h and propagates the last
    physics step h with the rate held at its start, so what remains is that step's angular
    acceleration: the attitude error stays under (1/2) |alpha_max| h^2 (alpha_max = the torque limits
    over the flown inertia, +10 % for the gyroscopic and drag terms); position within 0.2 mm and
    velocity within 5 mm/s at every step. The filter stays compiled."""
    from quadctl.estimation import attitude_errors

    r = fly("pid", "2", stages=_noiseless(), duration=15.0)
    assert r.ok and r.info["loop"]["compiled"] and r.info["loop"]["whole_flight"]
    est = r.measured
    assert np.abs(r.states[:, 0:3] - est[:, 0:3]).max() < 2e-4
    assert np.abs(r.states[:, 6:9] - est[:, 6:9]).max() < 5e-3
    vehicle, h = r.info["vehicle"], r.info["physics_dt"]
    alpha = np.array(vehicle["limits"]["torque_max"]) / np.array(vehicle["inertia"])
    bound = 1.1 * 0.5 * np.linalg.norm(alpha) * h * h
    errors = attitude_errors(r.states[:, 3:6], est[:, 3:6])
    assert errors.max() < bound, (errors.max(), bound)


def test_nees_over_a_monte_carlo_set_lies_in_its_chi_square_bounds():
    """M flights of the default sensors (seeds 0..M-1: vehicle and noise draws). For a consistent filter
    the ensemble average of one step's NEES over M runs is chi2(9 M) / M; averaged over the flight's
    steps too its spread only shrinks, so the mean of the runs' flight-mean NEES lies in that 95 %
    interval. Each run also keeps most steps inside one step's own 95 % chi2(9) interval."""
    runs = 12
    means, inside = [], []
    for seed in range(runs):
        r = fly("ndob-afntsm", "1", stages=[Imu(), Mocap(), Ekf()], seed=seed, duration=8.0)
        assert r.ok and r.info["loop"]["compiled"]
        e = r.metrics().estimation
        assert e["nees_dof"] == NEES_DOF and e["nees_steps"] == len(r) - 1
        means.append(e["nees_mean"])
        inside.append(e["nees_inside_95"])
    low, high = chi2.ppf([0.025, 0.975], NEES_DOF * runs) / runs
    assert low < np.mean(means) < high, (low, np.mean(means), high, means)
    assert min(inside) > 0.7, inside


def test_estimate_fed_flight_keeps_its_promises():
    """Default sensors on scenario 2: flies ok, position RMS under 5 cm, ESI x within 3x truth-fed."""
    truth = fly("ndob-afntsm", "2", duration=20.0)
    est = fly("ndob-afntsm", "2", stages=[Imu(), Mocap(), Ekf()], duration=20.0)
    assert truth.ok and est.ok
    m = est.metrics().to_dict()
    assert m["estimation"]["position_rms"] < 0.05
    assert m["esi"]["x"] < 3.0 * truth.metrics().esi["x"]


def test_seeded_and_the_python_loop_flies_the_same_bits():
    a = fly("pid", "1", stages=[Imu(), Mocap(latency=0.018), Ekf()], seed=3, duration=3.0)
    b = fly("pid", "1", stages=[Imu(), Mocap(latency=0.018), Ekf()], seed=3, duration=3.0, python_loop=True)
    c = fly("pid", "1", stages=[Imu(), Mocap(latency=0.018), Ekf()], seed=4, duration=3.0)
    assert a.info["loop"]["compiled"] and not b.info["loop"]["compiled"]
    assert np.array_equal(a.states, b.states) and np.array_equal(a.measured, b.measured)
    assert not np.array_equal(a.measured, c.measured)


def test_slower_sensors_latency_and_dropouts_still_estimate():
    r = fly("pid", "2", stages=[Imu(rate=1 / 0.018), Mocap(rate=1 / 0.036, latency=0.018, dropout=0.2), Ekf()], duration=15.0)
    assert r.ok
    assert r.metrics().estimation["position_rms"] < 0.01


@pytest.mark.parametrize("stages, parameter", [
    (["ekf"], "needs the imu and mocap"),
    (["imu", "ekf"], "needs the mocap"),
    (["ekf", "imu", "mocap"], "needs the imu and mocap"),
    (["imu:rate=100.0", "mocap", "ekf"], "imu.rate must be 1 / (n x physics_dt)"),
    (["imu", "mocap:rate=100.0", "ekf"], "mocap.rate must be 1 / (n x control_dt)"),
    (["imu", "mocap:latency=0.005", "ekf"], "mocap.latency must be a whole number of control steps"),
])  # fmt: skip
def test_bad_sensor_pipelines_are_refused_before_the_flight(stages, parameter):
    with pytest.raises(ConfigError, match=parameter.replace("(", r"\(").replace(")", r"\)")):
        fly("pid", "1", stages=[parse_stage(s) for s in stages], duration=3.0)


@pytest.mark.parametrize("text, parameter", [
    ("imu:gyro_density=-1.0", r"imu.gyro_density must be in \[0, 1e\+06\]"),
    ("imu:accel_walk=-0.1", r"imu.accel_walk must be in \[0, 1e\+06\]"),
    ("mocap:position_noise=-0.001", r"mocap.position_noise must be in \[0, 1e\+06\]"),
    ("mocap:dropout=1.0", "mocap.dropout must be in"),
    ("imu:rate=-5.0", "imu.rate must be > 0"),
    ("ekf:model_gyro=-1.0", r"ekf.model_gyro must be in \[0, 1e\+06\]"),
])  # fmt: skip
def test_negative_noise_is_refused_in_one_line(text, parameter):
    with pytest.raises(ConfigError, match=parameter) as err:
        parse_stage(text)
    assert "\n" not in str(err.value)


@pytest.mark.parametrize("stages, message", [
    (["imu:accel_density=1e300", "mocap", "ekf"], r"imu\.accel_density must be in \[0, 1e\+06\] \(a sensor's noise figure in its SI unit\), got 1e\+300"),
    (["imu", "mocap:position_noise=1e300", "ekf"], r"mocap\.position_noise must be in \[0, 1e\+06\]"),
    (["imu", "mocap", "ekf:model_accel=1e300"], r"ekf\.model_accel must be in \[0, 1e\+06\]"),
    (["imu", "mocap", "ekf:initial_velocity=1e300"], r"ekf\.initial_velocity must be in \[0, 1e\+06\]"),
    (["imu", "mocap:latency=1e300", "ekf"], r"mocap\.latency must be at most 10,000 control steps \(control_dt = 0\.009 s\), got 1e\+300"),
])  # fmt: skip
def test_ekf_noise_figures_and_latency_of_1e300_are_one_line_not_a_traceback(stages, message, recwarn):
    """The filter squares each noise figure into a variance (OverflowError at 1e300, RuntimeWarnings
    before it) and mocap holds one row per latency step (ValueError: maximum dimension exceeded)."""
    with pytest.raises(ConfigError, match=message) as err:
        fly("pid", "1", stages=[parse_stage(s) for s in stages], duration=3.0)
    assert "\n" not in str(err.value) and [str(w.message) for w in recwarn] == []


@pytest.mark.parametrize("estimator", ["ekf", "complementary"])
def test_sensors_at_their_noise_bound_fly_without_a_warning(estimator, recwarn):
    """Every noise figure at MAX_SENSOR_NOISE: the estimate runs away, with no RuntimeWarning on the
    way (at 1e300 the complementary filter's RMS overflowed in numpy): the bound leaves room for none."""
    imu = "imu:" + ",".join(f"{k}=1e6" for k in ("accel_density", "gyro_density", "accel_walk", "gyro_walk", "accel_bias", "gyro_bias"))
    result = fly("pid", "1", stages=[parse_stage(s) for s in (imu, "mocap:position_noise=1e6,attitude_noise=1e6", estimator)], duration=3.0)
    estimation = result.metrics().estimation
    assert estimation["position_rms"] > 1e3 and [str(w.message) for w in recwarn] == []


def test_a_plant_without_sensors_is_refused():
    class Bare(type(make_plant("analytic"))):
        def sensor_readout(self):
            from quadctl.plant.base import Plant

            return Plant.sensor_readout(self)

    with pytest.raises(ConfigError, match="no IMU or motion-capture read-out"):
        Bare().sensor_readout()


def test_estimation_metrics_survive_thinned_records_and_the_npz_round_trip(tmp_path):
    """record_every = 4: the NEES is scored on the kept rows (their true states against the filter's
    estimate of those steps); a saved and loaded result gives the same estimation metrics."""
    from quadctl.result import FlightResult

    full = fly("pid", "2", stages=[Imu(), Mocap(), Ekf()], duration=6.0)
    thin = fly("pid", "2", stages=[Imu(), Mocap(), Ekf()], duration=6.0, record_every=4)
    e_full, e_thin = full.metrics().estimation, thin.metrics().estimation
    assert e_thin["nees_steps"] == len(thin) - 1 and len(thin) == -(-len(full) // 4)
    assert np.array_equal(thin.states, full.states[::4])
    assert e_thin["position_rms"] == pytest.approx(e_full["position_rms"], rel=0.2)
    assert e_thin["nees_mean"] == pytest.approx(e_full["nees_mean"], rel=0.3)
    loaded = FlightResult.load(full.save(tmp_path / "f.npz"))
    assert loaded.metrics().estimation == e_full


def test_complementary_filter_follows_noiseless_sensors_compiled():
    """Zero noise: the complementary filter integrates the IMU and is pulled to the frames at its
    crossovers. Its attitude error stays under what the held-rate propagation can gather over the
    attitude loop's correction time, (1/2) |alpha_max| h / w_a, and its RMS under 5 mrad; position
    within 2 mm and velocity within 25 mm/s at every step; compiled; no NEES without a covariance."""
    from quadctl.estimation import attitude_errors
    from quadctl.stages import Complementary

    stages = _noiseless()[:2] + [Complementary()]
    r = fly("ndob-afntsm", "2", stages=stages, duration=15.0)
    assert r.ok and r.info["loop"]["compiled"] and r.info["loop"]["whole_flight"]
    assert np.abs(r.states[:, 0:3] - r.measured[:, 0:3]).max() < 2e-3
    assert np.abs(r.states[:, 6:9] - r.measured[:, 6:9]).max() < 2.5e-2
    vehicle, h = r.info["vehicle"], r.info["physics_dt"]
    alpha = np.linalg.norm(np.array(vehicle["limits"]["torque_max"]) / np.array(vehicle["inertia"]))
    errors = attitude_errors(r.states[:, 3:6], r.measured[:, 3:6])
    assert errors.max() < 0.5 * alpha * h / Complementary().attitude_bandwidth
    e = r.metrics().estimation
    assert np.sqrt(np.mean(errors**2)) == pytest.approx(e["attitude_rms"]) and e["attitude_rms"] < 5e-3
    assert "nees_mean" not in e and e["estimator"].startswith("Complementary(")


@pytest.mark.parametrize("stages, message", [
    (["complementary"], "needs the imu and mocap"),
    (["imu", "mocap", "complementary:attitude_bandwidth=200.0"], "complementary.attitude_bandwidth must be < 1 / control_dt"),
    (["imu", "mocap", "complementary:position_bandwidth=-1.0"], "complementary.position_bandwidth must be > 0"),
])  # fmt: skip
def test_complementary_bad_input_is_refused(stages, message):
    with pytest.raises(ConfigError, match=message):
        fly("pid", "1", stages=[parse_stage(s) for s in stages], duration=3.0)


def test_ekf_estimates_a_turn_on_gyro_bias_that_the_complementary_filter_keeps():
    """A 0.05 rad/s turn-on gyro bias (drawn per axis from the seed, the same draw for both flights):
    the complementary filter, which estimates no bias, hands the controller Euler rates off by about
    the bias; the ekf's bias states take it out: over the last half of the flight its mean rate error
    is under a tenth of the complementary filter's on every axis that drew a bias above 0.01 rad/s."""
    from quadctl.stages import Complementary

    imu = Imu(gyro_bias=0.05)
    ekf = fly("pid", "2", stages=[imu, Mocap(), Ekf()], duration=20.0, seed=1)
    cf = fly("pid", "2", stages=[imu, Mocap(), Complementary()], duration=20.0, seed=1)
    half = len(ekf) // 2
    kept = np.abs(np.mean(cf.measured[half:, 9:12] - cf.states[half:, 9:12], axis=0))
    taken = np.abs(np.mean(ekf.measured[half:, 9:12] - ekf.states[half:, 9:12], axis=0))
    assert kept.max() > 0.01, kept  # the draw gave the test something to find
    for axis in range(3):
        if kept[axis] > 0.01:
            assert taken[axis] < 0.1 * kept[axis], (axis, taken, kept)


def test_scenario_files_carry_onboard_sensors(tmp_path):
    """[[stage]] tables of a scenario file fly the imu, mocap and ekf like --stage; a negative noise
    there is refused with its file and line."""
    from quadctl.scenarios.files import load_scenario_file

    base = (Path(__file__).resolve().parent.parent / "scenarios" / "paper-2.toml").read_text(encoding="utf-8").replace('name = "paper-2"', 'name = "onboard"')
    good = tmp_path / "onboard.toml"
    good.write_text(
        base + '\n[[stage]]\ntype = "imu"\ngyro_bias = 0.01\n\n[[stage]]\ntype = "mocap"\nlatency = 0.009\n\n[[stage]]\ntype = "ekf"\n', encoding="utf-8"
    )
    r = fly("pid", str(good), duration=10.0)
    assert r.ok and r.metrics().estimation["position_rms"] < 0.01
    assert [s.split("(")[0] for s in r.info["stages"]["sensor"]] == ["Imu", "Mocap", "Ekf"]
    bad = tmp_path / "bad.toml"
    bad.write_text(good.read_text(encoding="utf-8").replace("gyro_bias = 0.01", "gyro_bias = -0.01"), encoding="utf-8")
    with pytest.raises(ConfigError, match=r"bad.toml:\d+: imu.gyro_bias must be in \[0, 1e\+06\]"):
        load_scenario_file(bad)


def test_ekf_covariance_propagation_is_F_P_F_transpose_plus_Q():
    """The kernel's block-sparse propagation against the dense F P F^T + Q dt of F = I + A dt written
    from the module doc's Jacobians (numpy), on a random covariance and IMU sample: to 1e-14."""
    from quadctl.stages.ekf import EKF, NOMINAL as N, _propagate

    rng = np.random.default_rng(3)
    nom = np.zeros(len(N))
    q = rng.normal(size=4)
    nom[N.qw : N.qw + 4] = q / np.linalg.norm(q)
    nom[N.fx : N.fx + 6] = rng.normal(size=6) * (3, 3, 10, 1, 1, 1)
    nom[N.bgx : N.bgx + 6] = rng.normal(size=6) * 0.01
    A = rng.normal(size=(15, 15))
    P0 = A @ A.T
    par = np.zeros(len(EKF))
    par[EKF.gravity], par[EKF.q_accel], par[EKF.q_gyro], par[EKF.q_gyro_walk], par[EKF.q_accel_walk] = 9.8, 0.3, 0.2, 0.1, 0.05
    P, dt = P0.copy(), 0.009
    _propagate(nom.copy(), P, np.zeros((5, 15, 15)), par, dt)
    w, x, y, z = nom[N.qw : N.qw + 4]
    R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                  [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])  # fmt: skip
    f = nom[N.fx : N.fx + 3] - nom[N.bax : N.bax + 3]
    om = nom[N.wx : N.wx + 3] - nom[N.bgx : N.bgx + 3]

    def skew(v):
        return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])

    F = np.eye(15)
    F[0:3, 3:6] = dt * np.eye(3)
    F[3:6, 6:9] = -R @ skew(f) * dt
    F[3:6, 12:15] = -R * dt
    F[6:9, 6:9] -= skew(om) * dt
    F[6:9, 9:12] = -dt * np.eye(3)
    Q = np.diag(np.repeat([0.0, 0.3, 0.2, 0.1, 0.05], 3)) * dt
    assert np.abs(P - (F @ P0 @ F.T + Q)).max() < 1e-14 * np.abs(P0).max()
