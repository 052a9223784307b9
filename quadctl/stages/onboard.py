"""Onboard sensor stages: an IMU and a motion-capture system, read from the plant's sensors.

  imu    specific force and body rates (MuJoCo's <accelerometer> and <gyro>, quadctl.plant.sensors)
         with white noise, a random-walk bias and saturation, at its own rate
  mocap  position and attitude (MuJoCo's <framepos> and <framequat>) with noise, latency and dropouts

Both put their samples on the flight's sensor bus (:mod:`quadctl.stages.bus`) and leave the measured
state alone: an estimator (``ekf``, :mod:`quadctl.stages.ekf`) turns them into what the controller
sees. The defaults and their sources are in docs/sensors.md. Each draws its noise before the flight
from its own stream, np.random.default_rng([seed, stream, position]): one seed, the same samples.

The read-out a stage gets at control step k was computed by the physics step that ended there, at the
state that step started from (quadctl.plant.sensors): one physics step old. An ``imu`` at a rate of its
own reads it after each of its physics steps j instead, where it describes t_j exactly.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np

from quadctl.bounds import MAX_LATENCY_STEPS
from quadctl.errors import require
from quadctl.frames import quat_multiply
from quadctl.njit import njit
from quadctl.stages.base import FlightContext, SensorStage
from quadctl.stages.bus import BUS, check_density, flight_bus, imu_samples, whole_physics_steps, whole_steps

IMU_STREAM = 11
MOCAP_STREAM = 12
#: par of the imu: (every control steps (0: on the physics steps), accelerometer range, gyro range,
#: physics steps per sample, physics steps per control step), then 12 draws per sample
_IMU_HEAD = 5
_MOCAP_HEAD = 2  # par: (every, latency steps), then per control step 7 draws

#: BMI088 (Bosch Sensortec datasheet BST-BMI088-DS001): gyro rate noise density 0.014 deg/s/sqrt(Hz),
#: accelerometer noise density 175 micro-g/sqrt(Hz), ranges +-2000 deg/s and +-24 g.
BMI088_GYRO_DENSITY = math.radians(0.014)  # rad/s/sqrt(Hz)
BMI088_ACCEL_DENSITY = 175e-6 * 9.80665  # m/s^2/sqrt(Hz)
BMI088_GYRO_RANGE = math.radians(2000.0)  # rad/s
BMI088_ACCEL_RANGE = 24.0 * 9.80665  # m/s^2
#: Bias random walks of Kalibr's published IMU example (ethz-asl/kalibr wiki, "IMU Noise Model"; an
#: ADIS16448): the BMI088 datasheet gives none.
KALIBR_GYRO_WALK = 4.0e-6  # rad/s^2/sqrt(Hz)
KALIBR_ACCEL_WALK = 2.0e-4  # m/s^3/sqrt(Hz)


@njit(cache=True)
def _imu_reading(bias, readout, par, row, out, at):
    """One sample into out[at:at + 6]: the read-out plus the walked bias and white noise (the draws at
    par[row:row + 12]), saturated at the ranges."""
    for i in range(6):
        bias[i] = bias[i] + par[row + 6 + i]
        limit = par[1] if i < 3 else par[2]
        v = readout[i] + bias[i] + par[row + i]
        out[at + i] = -limit if v < -limit else (limit if v > limit else v)


@njit(cache=True)
def _imu(mem, par, k, t, x):
    """mem = (bias (6), read-out, bus, samples): sampled on the control steps, on a sample step the
    read-out's reading onto the bus. Sampled on the physics steps (par[0] = 0), the newest of the last
    control step's samples onto the bus (for a consumer of one sample a step); the estimator that
    propagates on every sample reads them all from ``samples``."""
    bias, readout, bus, samples = mem[0], mem[1], mem[2], mem[3]
    every = int(par[0])
    if every == 0:
        count = int(bus[BUS.imu_samples])
        if count == 0:
            bus[BUS.imu_fresh] = 0.0
            return
        for i in range(6):
            bus[BUS.imu_fx + i] = samples[count - 1, 1 + i]
        bus[BUS.imu_fresh] = 1.0
        return
    if k % every != 0:
        bus[BUS.imu_fresh] = 0.0
        return
    _imu_reading(bias, readout, par, _IMU_HEAD + k * 12, bus, BUS.imu_fx)
    bus[BUS.imu_fresh] = 1.0


@njit(cache=True)
def _imu_sample(mem, par, j):
    """After physics step j (the read-out describes t_j): on every ``par[3]``-th physics step a reading
    into the next row of ``samples`` (j, f, omega); the rows start over with each control step's first
    physics step, so at control step k they hold the samples of the physics steps of step k - 1."""
    bias, readout, bus, samples = mem[0], mem[1], mem[2], mem[3]
    every, substeps = int(par[3]), int(par[4])
    if j % substeps == 0:
        bus[BUS.imu_samples] = 0.0
    if j % every != 0:
        return
    count = int(bus[BUS.imu_samples])
    samples[count, 0] = j
    _imu_reading(bias, readout, par, _IMU_HEAD + (j // every) * 12, samples[count], 1)
    bus[BUS.imu_samples] = count + 1.0


@dataclass(frozen=True)
class Imu(SensorStage):
    """A strapdown IMU (default: a BMI088): specific force and body rates with noise, bias walk, saturation.

    At the vehicle's centre of mass: specific force f = R^T (a - g) (m/s^2) and body rates (rad/s),
    each axis with white noise of the given density (per sqrt(Hz)), a bias that starts at a draw of
    ``*_bias`` and walks with the given intensity (per s per sqrt(Hz)), and saturation at ``*_range``;
    sampled at ``rate`` Hz, a whole number of physics steps apart (default: once every control step,
    the read-out the step sees). At a rate of its own it samples on the physics steps inside the
    control step (:meth:`samples_physics_steps`), each sample the read-out of its physics step; an
    estimator after it reads the control step's samples from the flight's :func:`imu_samples`.
    Sources of the defaults: docs/sensors.md."""

    rate: float | None = None  # Hz; 1 / (n physics_dt), None: every control step
    accel_density: float = BMI088_ACCEL_DENSITY
    gyro_density: float = BMI088_GYRO_DENSITY
    accel_walk: float = KALIBR_ACCEL_WALK
    gyro_walk: float = KALIBR_GYRO_WALK
    accel_bias: float = 0.0  # m/s^2, turn-on bias standard deviation
    gyro_bias: float = 0.0  # rad/s
    accel_range: float = BMI088_ACCEL_RANGE
    gyro_range: float = BMI088_GYRO_RANGE

    kernel = _imu
    sample_kernel = _imu_sample
    provides: ClassVar[tuple[str, ...]] = ("imu",)
    registered_name: ClassVar[str] = "imu"

    def __post_init__(self) -> None:
        for name in ("accel_density", "gyro_density", "accel_walk", "gyro_walk", "accel_bias", "gyro_bias"):
            check_density(f"imu.{name}", getattr(self, name))
        for name in ("accel_range", "gyro_range"):
            value = getattr(self, name)
            require(isinstance(value, (int, float)) and value > 0.0 and not math.isnan(value), f"imu.{name}", "> 0", value)
        if self.rate is not None:
            require(isinstance(self.rate, (int, float)) and math.isfinite(self.rate) and self.rate > 0.0, "imu.rate", "> 0 Hz and finite", self.rate)

    def samples_physics_steps(self) -> bool:
        """At a rate of its own the IMU samples on the physics steps, inside the control step's loop."""
        return self.rate is not None

    def prepare(self, flight: FlightContext) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        substeps = round(flight.control_dt / flight.physics_dt)
        bus = flight_bus(flight.plant)
        if self.rate is None:  # one sample a control step: the read-out the step sees
            every, physics_every, period, count = 1, 0, flight.control_dt, flight.steps
            samples = imu_samples(flight.plant)
        else:  # one every physics_every physics steps, in the loop: the read-out of each
            every, physics_every = 0, whole_physics_steps("imu.rate", self.rate, flight.physics_dt)
            period, count = physics_every * flight.physics_dt, -(-flight.steps * substeps // physics_every)
            samples = imu_samples(flight.plant, -(-substeps // physics_every))
        rng = np.random.default_rng([flight.seed, IMU_STREAM, flight.position])
        white = np.repeat([self.accel_density, self.gyro_density], 3) / math.sqrt(period)
        walk = np.repeat([self.accel_walk, self.gyro_walk], 3) * math.sqrt(period)
        draws = rng.standard_normal((count, 12)) * np.concatenate([white, walk])
        draws[0, 6:] = 0.0  # the bias of the first sample is the turn-on bias
        bias = rng.standard_normal(6) * np.repeat([self.accel_bias, self.gyro_bias], 3)
        bus[BUS.imu_present], bus[BUS.imu_fresh], bus[BUS.imu_samples] = 1.0, 0.0, 0.0
        bus[BUS.imu_physics_every] = float(physics_every)
        for slot, value in (("accel_density", self.accel_density), ("gyro_density", self.gyro_density), ("accel_walk", self.accel_walk),
                            ("gyro_walk", self.gyro_walk), ("accel_bias", self.accel_bias), ("gyro_bias", self.gyro_bias)):  # fmt: skip
            bus[getattr(BUS, f"imu_{slot}")] = value
        head = [float(every), float(self.accel_range), float(self.gyro_range), float(physics_every), float(substeps)]
        par = np.concatenate([head, draws.ravel()])
        return (bias, flight.plant.sensor_readout(), bus, samples), par


@njit(cache=True)
def _mocap(mem, par, k, t, x):
    """mem = (ring of frames (latency + 1, 8: pose and "taken"), read-out, bus): on a sample step a noisy
    frame of the read-out joins the ring; the bus gets the frame of ``latency`` control steps ago if it
    was taken and not dropped. Before the first frame is due, the frame of step 0 (on the pad)."""
    ring, readout, bus = mem[0], mem[1], mem[2]
    every, latency = int(par[0]), int(par[1])
    slots = latency + 1
    slot = ring[k % slots]
    row = _MOCAP_HEAD + k * 7
    taken = k % every == 0 and par[row + 6] == 0.0
    slot[7] = 1.0 if taken else 0.0
    if taken:
        for i in range(3):
            slot[i] = readout[6 + i] + par[row + i]
        # q (x) (1, dtheta / 2), normalised: a small rotation about the body axes
        w, a, b, c = readout[9], readout[10], readout[11], readout[12]
        hx, hy, hz = 0.5 * par[row + 3], 0.5 * par[row + 4], 0.5 * par[row + 5]
        qw, qx, qy, qz = quat_multiply(w, a, b, c, 1.0, hx, hy, hz)
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        slot[3], slot[4], slot[5], slot[6] = qw / n, qx / n, qy / n, qz / n
    source = k - latency
    if source < 0:  # nothing has arrived yet: the frame of the pad at step 0, once
        source = 0 if k == 0 else -1
    if source < 0 or (source == 0 and k > 0) or ring[source % slots][7] == 0.0:  # the pad's frame arrives once
        bus[BUS.mocap_fresh] = 0.0
        return
    frame = ring[source % slots]
    for i in range(7):
        bus[BUS.mocap_x + i] = frame[i]
    bus[BUS.mocap_fresh] = 1.0


@dataclass(frozen=True)
class Mocap(SensorStage):
    """Motion capture (default: Vicon-class): position and attitude with noise, latency and dropouts.

    Of the body frame: position with white noise ``position_noise`` (m per axis) and attitude rotated
    by white noise ``attitude_noise`` (rad per body axis), at ``rate`` Hz (default:
    every control step), delivered ``latency`` s late (a whole number of control steps), each frame lost
    with probability ``dropout`` (occlusion). The frame of step 0 (the vehicle on the pad) always
    arrives. Defaults: a Vicon-class system (docs/sensors.md)."""

    rate: float | None = None  # Hz; 1 / (n control_dt)
    position_noise: float = 1.0e-3  # m
    attitude_noise: float = 5.0e-3  # rad
    latency: float = 0.0  # s, beyond the read-out's one physics step
    dropout: float = 0.01  # probability a frame is lost

    kernel = _mocap
    provides: ClassVar[tuple[str, ...]] = ("mocap",)
    registered_name: ClassVar[str] = "mocap"

    def __post_init__(self) -> None:
        check_density("mocap.position_noise", self.position_noise)
        check_density("mocap.attitude_noise", self.attitude_noise)
        ok = isinstance(self.latency, (int, float)) and not isinstance(self.latency, bool) and math.isfinite(self.latency) and self.latency >= 0.0
        require(ok, "mocap.latency", ">= 0 s and finite", self.latency)
        require(isinstance(self.dropout, (int, float)) and 0.0 <= self.dropout < 1.0, "mocap.dropout", "in [0, 1)", self.dropout)
        if self.rate is not None:
            require(isinstance(self.rate, (int, float)) and math.isfinite(self.rate) and self.rate > 0.0, "mocap.rate", "> 0 Hz and finite", self.rate)

    def prepare(self, flight: FlightContext) -> tuple[tuple[np.ndarray, ...], np.ndarray]:
        every = whole_steps("mocap.rate", self.rate, flight.control_dt)
        ratio = self.latency / flight.control_dt
        latency = round(ratio)
        require(
            abs(ratio - latency) <= 1e-6 * max(ratio, 1.0),
            "mocap.latency",
            f"a whole number of control steps (control_dt = {flight.control_dt:g} s)",
            self.latency,
        )
        require(
            latency <= MAX_LATENCY_STEPS, "mocap.latency", f"at most {MAX_LATENCY_STEPS:,} control steps (control_dt = {flight.control_dt:g} s)", self.latency
        )
        rng = np.random.default_rng([flight.seed, MOCAP_STREAM, flight.position])
        draws = rng.standard_normal((flight.steps, 7)) * np.array([self.position_noise] * 3 + [self.attitude_noise] * 3 + [1.0])
        draws[:, 6] = rng.random(flight.steps) < self.dropout  # 1: this frame is lost
        draws[0, 6] = 0.0
        bus = flight_bus(flight.plant)
        bus[BUS.mocap_present], bus[BUS.mocap_fresh] = 1.0, 0.0
        bus[BUS.mocap_position_sigma], bus[BUS.mocap_attitude_sigma] = self.position_noise, self.attitude_noise
        bus[BUS.mocap_latency_steps] = float(latency)
        par = np.concatenate([[float(every), float(latency)], draws.ravel()])
        return (np.zeros((latency + 1, 8)), flight.plant.sensor_readout(), bus), par


#: The parameters of the flown imu and mocap a flight records (info["sensors"]) and a sweep's rows carry.
SENSOR_PARAMETERS = (
    *(f"imu_{name}" for name in ("rate", "accel_density", "gyro_density", "accel_walk", "gyro_walk", "accel_bias", "gyro_bias")),
    *(f"mocap_{name}" for name in ("rate", "position_noise", "attitude_noise", "latency", "dropout")),
)


def sensor_parameters(pipeline: Sequence[Any]) -> dict[str, float]:
    """:data:`SENSOR_PARAMETERS` of the first imu and mocap of a flight's ``pipeline`` (a rate of None,
    once a control step: NaN); none of a sensor it does not fly."""
    out: dict[str, float] = {}
    for cls, prefix in ((Imu, "imu_"), (Mocap, "mocap_")):
        stage = next((s for s in pipeline if isinstance(s, cls)), None)
        if stage is None:
            continue
        for key in SENSOR_PARAMETERS:
            if key.startswith(prefix):
                value = getattr(stage, key[len(prefix) :])
                out[key] = math.nan if value is None else float(value)
    return out


__all__ = ["Imu", "Mocap", "IMU_STREAM", "MOCAP_STREAM", "SENSOR_PARAMETERS", "sensor_parameters"]
