"""Sensor stages: what the controller measures differs from the true state (the plant stays exact).

  SensorNoise    white Gaussian noise on position, attitude, velocity, Euler rates; one draw per step
  SensorDrift    a random-walk bias (a drifting IMU or mocap calibration), seeded
  SensorBias     constant offsets on named State fields for [start, end)
  SensorDropout  the measurement freezes for [start, end) at the first value measured in the window
  SensorLatency  the controller sees the measurement of ``steps`` control steps ago
  SensorRate     the sensor samples every ``period`` s and holds in between (a slower sensor)

The true state stays in ``FlightResult.states``; what the controller measured is ``measured``.
Each seeded stage draws from its own stream, np.random.default_rng([seed, stream, position]).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np
from quadctl.njit import njit

from quadctl.bounds import MAX_LATENCY_STEPS
from quadctl.errors import UnknownNameError, require
from quadctl.stages.base import FlightContext, SensorStage
from quadctl.stages.bus import check_density
from quadctl.state import STATE_FIELDS

#: The seed stream of sensor noise, np.random.default_rng([seed, NOISE_STREAM]): its own, so the
#: vehicle draw (stream [seed]) is the same with and without noise.
NOISE_STREAM = 1
DRIFT_STREAM = 3


def check_window(start: float, end: float) -> None:
    require(math.isfinite(start) and start >= 0.0, "start", ">= 0 s and finite", start)
    require(end > start, "end", f"> start = {start:g} s", end)


@njit(cache=True)
def _add_noise(mem, par, k, t, x):
    base = k * 12
    for i in range(12):
        x[i] = x[i] + par[base + i]


@dataclass(frozen=True)
class SensorNoise(SensorStage):
    """Standard deviations of white Gaussian noise on the measured state, drawn per control step from
    the flight's seed (stream :data:`NOISE_STREAM`)."""

    position: float = 0.0  # m
    attitude: float = 0.0  # rad
    velocity: float = 0.0  # m/s
    rate: float = 0.0  # rad/s, Euler-angle rates

    kernel = _add_noise

    def __post_init__(self) -> None:
        for name in ("position", "attitude", "velocity", "rate"):
            check_density(f"sensor_noise.{name}", getattr(self, name))

    @property
    def any(self) -> bool:
        return any((self.position, self.attitude, self.velocity, self.rate))

    def sigmas(self) -> np.ndarray:
        """Per State field, in State order (x y z phi theta psi vx vy vz dphi dtheta dpsi)."""
        return np.repeat([self.position, self.attitude, self.velocity, self.rate], 3)

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng([flight.seed, NOISE_STREAM] + ([flight.position] if flight.position else []))
        return np.zeros(0), (rng.standard_normal((flight.steps, 12)) * self.sigmas()).ravel()


@dataclass(frozen=True)
class SensorDrift(SensorStage):
    """A random-walk bias b_k = b_{k-1} + sigma sqrt(dt) xi_k (xi standard normal, b_0 = 0) on the
    measured state; ``position`` etc. are the random-walk intensities sigma per sqrt(s) (m/sqrt(s),
    rad/sqrt(s), ...), so after t seconds the bias has standard deviation sigma sqrt(t)."""

    position: float = 0.0
    attitude: float = 0.0
    velocity: float = 0.0
    rate: float = 0.0

    kernel = _add_noise  # the walk is drawn before the flight: the step adds its k-th row

    def __post_init__(self) -> None:
        for name in ("position", "attitude", "velocity", "rate"):
            check_density(f"sensor_drift.{name}", getattr(self, name))

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        rng = np.random.default_rng([flight.seed, DRIFT_STREAM, flight.position])
        sigma = np.repeat([self.position, self.attitude, self.velocity, self.rate], 3) * math.sqrt(flight.control_dt)
        steps = rng.standard_normal((flight.steps, 12)) * sigma
        steps[0] = 0.0
        return np.zeros(0), np.cumsum(steps, axis=0).ravel()


@njit(cache=True)
def _latency(mem, par, k, t, x):
    """mem = ring of (n + 1) measurements; the controller gets the one of step k - n (the first before)."""
    n1 = int(par[0]) + 1
    slot = (k % n1) * 12
    for i in range(12):
        mem[slot + i] = x[i]
    old = (max(k - n1 + 1, 0) % n1) * 12
    for i in range(12):
        x[i] = mem[old + i]


@dataclass(frozen=True)
class SensorLatency(SensorStage):
    """The controller measures the state of ``steps`` control steps ago (until then, the first one)."""

    steps: int = 1

    kernel = _latency

    def __post_init__(self) -> None:
        require(isinstance(self.steps, int) and 0 <= self.steps <= MAX_LATENCY_STEPS, "latency steps", f"an integer in [0, {MAX_LATENCY_STEPS}]", self.steps)

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros((self.steps + 1) * 12), np.array([float(self.steps)])


@njit(cache=True)
def _sample_and_hold(mem, par, k, t, x):
    if k % int(par[0]) == 0:
        for i in range(12):
            mem[i] = x[i]
    for i in range(12):
        x[i] = mem[i]


@dataclass(frozen=True)
class SensorRate(SensorStage):
    """The sensor samples every ``period`` s (a whole multiple of the control period) and holds the
    sample in between: a slower sensor than the controller."""

    period: float

    kernel = _sample_and_hold

    def __post_init__(self) -> None:
        require(math.isfinite(self.period) and self.period > 0.0, "sensor period", "> 0 s and finite", self.period)

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        ratio = self.period / flight.control_dt
        every = round(ratio)
        require(every >= 1 and abs(ratio - every) < 1e-9, "sensor period", f"a whole multiple of control_dt = {flight.control_dt:g} s", self.period)
        return np.zeros(12), np.array([float(every)])


@njit(cache=True)
def _add_bias(mem, par, k, t, x):
    if par[0] <= t < par[1]:
        for i in range(12):
            x[i] = x[i] + par[2 + i]


@dataclass(frozen=True)
class SensorBias(SensorStage):
    """Constant offsets on named State fields (m, rad, m/s, rad/s) for [start, end)."""

    bias: Mapping[str, float] = field(default_factory=dict)
    start: float = 0.0
    end: float = math.inf

    kernel = _add_bias

    def __post_init__(self) -> None:
        for name, value in self.bias.items():
            if name not in STATE_FIELDS:
                raise UnknownNameError("state field", name, STATE_FIELDS)
            require(math.isfinite(value), f"bias[{name}]", "finite", value)
        check_window(self.start, self.end)

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        offsets = [float(self.bias.get(n, 0.0)) for n in STATE_FIELDS]
        return np.zeros(0), np.array([self.start, self.end, *offsets])


@njit(cache=True)
def _dropout(mem, par, k, t, x):
    if par[0] <= t < par[1]:
        if mem[0] == 0.0:
            mem[0] = 1.0
            for i in range(12):
                mem[1 + i] = x[i]
        for i in range(12):
            x[i] = mem[1 + i]
    else:
        mem[0] = 0.0


@dataclass(frozen=True)
class SensorDropout(SensorStage):
    """For [start, end) the controller keeps measuring the first state measured in the window."""

    start: float
    end: float

    kernel = _dropout

    def __post_init__(self) -> None:
        check_window(self.start, self.end)

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        return np.zeros(13), np.array([self.start, self.end])


__all__ = ["SensorNoise", "SensorDrift", "SensorBias", "SensorDropout", "SensorLatency", "SensorRate", "NOISE_STREAM", "DRIFT_STREAM"]
