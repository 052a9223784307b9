"""The sensor bus: what the onboard sensor stages (``imu``, ``mocap``) hand an estimator (``ekf``).

A sensor stage works on the measured :class:`~quadctl.state.State` ``x``; the IMU's specific force and
body rates and the mocap's quaternion are not State fields, so these stages leave ``x`` alone and write
their samples into one float64 array per flight, :data:`BUS` slots, shared through each stage's ``mem``
(a tuple of arrays: the stage's own, the plant's read-out, the bus). The estimator reads the bus and
writes its estimate into ``x``: the controller sees the estimate.

Stages declare what they put on the bus (``provides``) and what they read (``needs``);
:func:`check_ports` refuses, before the flight, an estimator without the sensors it fuses (or with
them after it).
"""

from __future__ import annotations

import math
import weakref
from collections.abc import Sequence
from typing import Any

import numpy as np

from quadctl.bounds import MAX_SENSOR_NOISE
from quadctl.errors import ConfigError
from quadctl.layout import index_layout

#: The bus's slots. ``*_fresh`` is 1 on a control step whose sample is new (0: hold the last one).
#: ``imu_physics_every``: 0 for an IMU sampled on the control steps, else the physics steps between two
#: samples; such an IMU keeps the samples of the last control step's physics steps in the flight's
#: :func:`imu_samples` buffer, ``imu_samples`` of them.
BUS = index_layout("SensorBus", (
    "imu_present", "imu_fx", "imu_fy", "imu_fz", "imu_p", "imu_q", "imu_r", "imu_fresh",
    "imu_accel_density", "imu_gyro_density", "imu_accel_walk", "imu_gyro_walk", "imu_accel_bias", "imu_gyro_bias",
    "imu_physics_every", "imu_samples",
    "mocap_present", "mocap_x", "mocap_y", "mocap_z", "mocap_qw", "mocap_qx", "mocap_qy", "mocap_qz", "mocap_fresh",
    "mocap_position_sigma", "mocap_attitude_sigma", "mocap_latency_steps",
))  # fmt: skip

_BUSES: weakref.WeakKeyDictionary[Any, np.ndarray] = weakref.WeakKeyDictionary()
_SAMPLES: weakref.WeakKeyDictionary[Any, np.ndarray] = weakref.WeakKeyDictionary()
#: A row of the IMU's sample buffer: the physics step j it describes, specific force (3), body rates (3).
SAMPLE_WIDTH = 7


def flight_bus(plant: Any) -> np.ndarray:
    """The bus of the flight flying ``plant`` (one per plant: each flight builds its own plant)."""
    bus = _BUSES.get(plant)
    if bus is None:
        bus = _BUSES[plant] = np.zeros(len(BUS))
    return bus


def imu_samples(plant: Any, capacity: int | None = None) -> np.ndarray:
    """The IMU sample buffer of the flight flying ``plant``, (capacity, :data:`SAMPLE_WIDTH`): made by
    the IMU that samples on the physics steps (``capacity``: the most samples one control step holds),
    read by the estimators after it; one row of zeros when no such IMU flies."""
    if capacity is not None:
        _SAMPLES[plant] = np.zeros((max(int(capacity), 1), SAMPLE_WIDTH))
    return _SAMPLES.get(plant, np.zeros((1, SAMPLE_WIDTH)))


def stage_ports(stage: Any) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(provides, needs) of a stage: the bus ports it writes and reads (none for most stages)."""
    return tuple(getattr(stage, "provides", ())), tuple(getattr(stage, "needs", ()))


def check_ports(pipeline: Sequence[Any]) -> None:
    """Every port a stage reads is written by a sensor stage before it, in the flight's order."""
    written: set[str] = set()
    for stage in pipeline:
        provides, needs = stage_ports(stage)
        missing = [port for port in needs if port not in written]
        if missing:
            name = getattr(stage, "registered_name", type(stage).__name__)
            raise ConfigError(f"stage {name}: needs the {' and '.join(missing)} sensor stage(s) before it (--stage {' --stage '.join(missing)} --stage {name})")
        written.update(provides)


def whole_steps(parameter: str, rate: float | None, control_dt: float) -> int:
    """Control steps between two samples of a sensor at ``rate`` Hz (None: every control step); a
    period that is not a whole number of control steps (each a whole number of physics steps) is refused."""
    return 1 if rate is None else _whole_periods(parameter, rate, control_dt, "control")


def whole_physics_steps(parameter: str, rate: float, physics_dt: float) -> int:
    """Physics steps between two samples of a sensor at ``rate`` Hz; a period that is not a whole number
    of physics steps is refused."""
    return _whole_periods(parameter, rate, physics_dt, "physics")


def _whole_periods(parameter: str, rate: float, dt: float, step: str) -> int:
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate) and rate > 0.0):
        raise ConfigError(f"{parameter} must be > 0 Hz and finite, got {rate!r}")
    ratio = 1.0 / (rate * dt)
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-6 * ratio:
        options = ", ".join(f"{1.0 / (n * dt):.6g}" for n in (1, 2, 3, 4))
        raise ConfigError(
            f"{parameter} must be 1 / (n x {step}_dt) Hz for a whole n >= 1 (the sensor samples on the {step} steps, "
            f"{step}_dt = {dt:g} s: {options}, ...), got {rate!r}"
        )
    return every


def check_density(parameter: str, value: float) -> float:
    """A noise density, random walk or standard deviation: in [0, MAX_SENSOR_NOISE] (quadctl.bounds)."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and 0.0 <= value <= MAX_SENSOR_NOISE):
        raise ConfigError(f"{parameter} must be in [0, {MAX_SENSOR_NOISE:g}] (a sensor's noise figure in its SI unit), got {value!r}")
    return float(value)


__all__ = ["BUS", "SAMPLE_WIDTH", "flight_bus", "imu_samples", "check_ports", "stage_ports", "whole_steps", "whole_physics_steps", "check_density"]
