"""The imu at a rate of its own: samples on the physics steps inside the compiled loop, the ekf
propagating on every one of them."""

from __future__ import annotations

import dataclasses
from typing import ClassVar

import numpy as np
import pytest

from quadctl.errors import ConfigError
from quadctl.frames import body_rates_from_euler_rates
from quadctl.njit import njit
from quadctl.plant import make_plant
from quadctl.runner import Flight, fly
from quadctl.spec import FlightSpec
from quadctl.stages import Ekf, Imu, Mocap, parse_stage
from quadctl.stages.base import SensorStage
from quadctl.stages.bus import BUS, SAMPLE_WIDTH, flight_bus, imu_samples

FAST = dict(physics_dt=0.001, control_dt=0.009)  # 9 physics steps a control step


def _noiseless_imu(rate):
    return Imu(rate=rate, accel_density=0.0, gyro_density=0.0, accel_walk=0.0, gyro_walk=0.0)


@njit(cache=False)
def _keep_samples(mem, par, k, t, x):
    """Copy the IMU samples the control step finds into the next rows of ``kept``."""
    bus, samples, kept, count = mem[0], mem[1], mem[2], mem[3]
    for n in range(int(bus[BUS.imu_samples])):
        row = int(count[0])
        for i in range(SAMPLE_WIDTH):
            kept[row, i] = samples[n, i]
        count[0] = row + 1


@dataclasses.dataclass(frozen=True)
class SampleKeeper(SensorStage):
    """A test stage after the imu: it keeps every sample the flight's control steps see."""

    kernel = _keep_samples
    needs: ClassVar[tuple[str, ...]] = ("imu",)

    def prepare(self, flight):
        self.holder["kept"] = kept = np.full((flight.steps * 10, SAMPLE_WIDTH), np.nan)
        self.holder["count"] = count = np.zeros(1)
        return (flight_bus(flight.plant), imu_samples(flight.plant), kept, count), np.zeros(0)

    holder: dict = dataclasses.field(default_factory=dict, compare=False)


@pytest.mark.flight
@pytest.mark.parametrize("rate, every", [(1000.0, 1), (500.0, 2)])
def test_fast_imu_samples_are_mujocos_specific_force_and_rate_at_their_physics_steps(rate, every):
    """Noiseless, on MuJoCo: the samples come from every ``every``-th physics step j, each once and in
    order (a control step finds those of the physics steps of the step before). Each equals what
    MuJoCo itself reads at its physics step: a fresh model put in the record's state of control step
    k (the state at t_j for j = 9 k), holding that step's command and each physics step's disturbance,
    stepped through the control step, has after each physics step j the same specific force to
    1e-9 m/s^2 and body rates to 1e-9 rad/s in its sensordata."""
    keeper = SampleKeeper()
    flight = Flight(FlightSpec(controller="pid", scenario="2", plant="mujoco-generalized", stages=(_noiseless_imu(rate), keeper), duration=3.0, **FAST))
    dist = flight.disturbances
    r = flight.run()
    assert r.ok and r.info["loop"]["whole_flight"]
    kept = keeper.holder["kept"][: int(keeper.holder["count"][0])]
    substeps = 9
    # the last control step's physics steps are never seen by a control step
    expected = np.arange(0, (len(r) - 1) * substeps, every)
    assert np.array_equal(kept[:, 0], expected)
    samples = {int(row[0]): row[1:] for row in kept}
    plant = make_plant("mujoco-generalized", params=flight.vehicle, timestep=FAST["physics_dt"])
    readout = plant.sensor_readout()
    checked = 0
    for k in range(len(r) - 1):
        s = r.states[k]
        plant.reset(position=tuple(s[0:3]), euler=tuple(s[3:6]), velocity=tuple(s[6:9]), body_rates=body_rates_from_euler_rates(*s[3:5], *s[9:12]))
        for j in range(k * substeps, (k + 1) * substeps):
            plant.apply_command(*r.applied[k])
            plant.set_disturbance(tuple(dist[j, 0:3]), tuple(dist[j, 3:6]))
            plant.step()  # its sensordata: the state the step started from, t_j
            if j % every == 0:
                sample = samples[j]
                assert np.allclose(sample[0:3], readout[0:3], rtol=0.0, atol=1e-9), (j, sample[0:3], readout[0:3])
                assert np.allclose(sample[3:6], readout[3:6], rtol=0.0, atol=1e-9), (j, sample[3:6], readout[3:6])
                checked += 1
    assert checked == len(expected)


def test_noiseless_fast_imu_estimate_follows_the_truth():
    """Zero noise, a 1 kHz IMU under a 111 Hz control step: the frame pins the estimate at t_k - h and the
    last physics step h is propagated with the sample of its start, so the attitude error stays under
    (1/2) |alpha_max| h^2 (+10 %, as for the IMU at the control rate); position within 10 um and
    velocity within 0.5 mm/s at every step, and the velocity error's RMS under a third of the same
    flight's with the IMU at the control rate (one sample held over the 8 ms before the frame against
    one a millisecond); compiled as one loop."""
    from quadctl.estimation import attitude_errors

    mocap = Mocap(position_noise=0.0, attitude_noise=0.0, dropout=0.0)
    fast = fly("pid", "2", stages=[_noiseless_imu(1000.0), mocap, Ekf()], duration=15.0, **FAST)
    slow = fly("pid", "2", stages=[_noiseless_imu(None), mocap, Ekf()], duration=15.0, **FAST)
    assert fast.ok and fast.info["loop"]["compiled"] and fast.info["loop"]["whole_flight"]
    est = fast.measured
    assert np.abs(fast.states[:, 0:3] - est[:, 0:3]).max() < 1e-5
    assert np.abs(fast.states[:, 6:9] - est[:, 6:9]).max() < 5e-4

    def velocity_rms(r):
        return np.sqrt(np.mean((r.states[:, 6:9] - r.measured[:, 6:9]) ** 2))

    assert velocity_rms(fast) < velocity_rms(slow) / 3.0, (velocity_rms(fast), velocity_rms(slow))
    vehicle, h = fast.info["vehicle"], fast.info["physics_dt"]
    alpha = np.array(vehicle["limits"]["torque_max"]) / np.array(vehicle["inertia"])
    errors = attitude_errors(fast.states[:, 3:6], est[:, 3:6])
    assert errors.max() < 1.1 * 0.5 * np.linalg.norm(alpha) * h * h


def test_a_1khz_imu_estimates_no_worse_than_one_at_the_control_rate():
    """The default sensors on scenario 2 (NDOB-AFNTSM, seeds 0..3, each flown both ways on the same
    draws of the vehicle and the mocap): the mean over the seeds of the position and attitude RMS with
    a 1 kHz IMU is at most 1.05x the mean with the IMU at the 111 Hz control rate."""
    rms = {None: [], 1000.0: []}
    for seed in range(4):
        for rate in rms:
            r = fly("ndob-afntsm", "2", stages=[Imu(rate=rate), Mocap(), Ekf()], seed=seed, duration=20.0, **FAST)
            assert r.ok
            e = r.metrics().estimation
            rms[rate].append((e["position_rms"], e["attitude_rms"]))
    slow, fast = np.mean(rms[None], axis=0), np.mean(rms[1000.0], axis=0)
    assert (fast <= 1.05 * slow).all(), (fast, slow)


def test_fast_imu_flies_the_same_bits_compiled_and_in_python():
    stages = [Imu(rate=500.0), Mocap(latency=0.009), Ekf()]
    a = fly("pid", "1", stages=stages, seed=3, duration=3.0, **FAST)
    b = fly("pid", "1", stages=stages, seed=3, duration=3.0, python_loop=True, **FAST)
    c = fly("pid", "1", stages=stages, seed=4, duration=3.0, **FAST)
    assert a.info["loop"]["whole_flight"] and not b.info["loop"]["compiled"]
    assert np.array_equal(a.states, b.states) and np.array_equal(a.measured, b.measured)
    assert not np.array_equal(a.measured, c.measured)


@pytest.mark.parametrize("text", ["imu:rate=300.0", "imu:rate=2000.0"])
def test_an_imu_rate_off_the_physics_steps_is_refused_in_one_line(text):
    with pytest.raises(ConfigError, match=r"imu.rate must be 1 / \(n x physics_dt\) Hz") as err:
        fly("pid", "1", stages=[parse_stage(text), Mocap(), Ekf()], duration=3.0, **FAST)
    assert "\n" not in str(err.value)
