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
BUS = index_layout("SensorBus", (
    "imu_present", "imu_fx", "imu_fy", "imu_fz", "imu_p", "imu_q", "imu_r", "imu_fresh",
    "imu_accel_density", "imu_gyro_density", "imu_accel_walk", "imu_gyro_walk", "imu_accel_bias", "imu_gyro_bias",
    "mocap_present", "mocap_x", "mocap_y", "mocap_z", "mocap_qw", "mocap_qx", "mocap_qy", "mocap_qz", "mocap_fresh",
    "mocap_position_sigma", "mocap_attitude_sigma", "mocap_latency_steps",
))  # fmt: skip

_BUSES: weakref.WeakKeyDictionary[Any, np.ndarray] = weakref.WeakKeyDictionary()


def flight_bus(plant: Any) -> np.ndarray:
    """The bus of the flight flying ``plant`` (one per plant: each flight builds its own plant)."""
    bus = _BUSES.get(plant)
    if bus is None:
        bus = _BUSES[plant] = np.zeros(len(BUS))
    return bus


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
    if rate is None:
        return 1
    if not (isinstance(rate, (int, float)) and math.isfinite(rate) and rate > 0.0):
        raise ConfigError(f"{parameter} must be > 0 Hz and finite, got {rate!r}")
    ratio = 1.0 / (rate * control_dt)
    every = round(ratio)
    if every < 1 or abs(ratio - every) > 1e-6 * ratio:
        options = ", ".join(f"{1.0 / (n * control_dt):.6g}" for n in (1, 2, 3, 4))
        raise ConfigError(
            f"{parameter} must be 1 / (n x control_dt) Hz for a whole n >= 1 (the sensor samples on the control steps, "
            f"control_dt = {control_dt:g} s: {options}, ...), got {rate!r}"
        )
    return every


def check_density(parameter: str, value: float) -> float:
    """A noise density, random walk or standard deviation: in [0, MAX_SENSOR_NOISE] (quadctl.bounds)."""
    if not (isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and 0.0 <= value <= MAX_SENSOR_NOISE):
        raise ConfigError(f"{parameter} must be in [0, {MAX_SENSOR_NOISE:g}] (a sensor's noise figure in its SI unit), got {value!r}")
    return float(value)


__all__ = ["BUS", "flight_bus", "check_ports", "stage_ports", "whole_steps", "check_density"]
