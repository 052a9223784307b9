"""What a trajectory is to quadctl: a position x_d(t) in R^3 with exact derivatives, seen by a
:class:`~quadctl.scenarios.Scenario` as three per-axis signals.

A :class:`~quadctl.scenarios.Scenario` reads its position through three signal objects, each with
``evaluate(t, derivative)`` and ``starts`` (the interface of
:class:`~quadctl.trajectories.signals.PiecewiseSignal`). Every :class:`Trajectory` gives them as
:attr:`Trajectory.axes`, so a Scenario is built from a trajectory without any change to Scenario
(:func:`quadctl.scenarios.scenario_from`).

From Python, any object with ``position(t)``, ``velocity(t)``, ``acceleration(t)`` (each (N, 3), world
frame) and ``yaw(t)`` ((N,), rad) is a trajectory (:class:`TrajectoryLike`); optional ``yaw_rate(t)``,
``yaw_acceleration(t)``, ``jerk(t)``, ``snap(t)`` and ``starts`` are used when present.
:func:`signals_of` turns one into signals, :func:`quadctl.scenarios.scenario_from` into a Scenario.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, Protocol, runtime_checkable

import numpy as np

from quadctl.errors import ConfigError, require

MAX_DERIVATIVE = 4  # position, velocity, acceleration, jerk, snap


@runtime_checkable
class TrajectoryLike(Protocol):
    """Any object that returns position, velocity, acceleration (N, 3) and yaw (N,) at times t."""

    def position(self, t: np.ndarray) -> np.ndarray: ...

    def velocity(self, t: np.ndarray) -> np.ndarray: ...

    def acceleration(self, t: np.ndarray) -> np.ndarray: ...

    def yaw(self, t: np.ndarray) -> np.ndarray: ...


def real(value: Any) -> float:
    """``value`` as a float, NaN when it is not a real number (so a bound check rejects it)."""
    if isinstance(value, bool):
        return math.nan
    try:
        return float(value)
    except (TypeError, ValueError):
        return math.nan


def vector(parameter: str, value: Any, size: int, unit: str) -> tuple[float, ...]:
    """``size`` finite floats, checked: "<parameter> must be <size> finite numbers (<unit>), got ..."."""
    try:
        out = tuple(real(v) for v in value)
    except TypeError:
        out = ()
    require(len(out) == size and all(math.isfinite(v) for v in out), parameter, f"{size} finite numbers ({unit})", value)
    return out


def finite(parameter: str, value: Any, unit: str) -> float:
    require(math.isfinite(real(value)), parameter, f"finite ({unit})", value)
    return real(value)


def positive(parameter: str, value: Any, unit: str) -> float:
    require(math.isfinite(real(value)) and real(value) > 0.0, parameter, f"> 0 {unit} and finite", value)
    return real(value)


def nonnegative(parameter: str, value: Any, unit: str) -> float:
    require(math.isfinite(real(value)) and real(value) >= 0.0, parameter, f">= 0 {unit} and finite", value)
    return real(value)


def check_derivative(derivative: Any) -> int:
    require(isinstance(derivative, (int, np.integer)) and not isinstance(derivative, bool) and 0 <= derivative <= MAX_DERIVATIVE,
            "derivative", f"an integer in 0..{MAX_DERIVATIVE} (position .. snap)", derivative)  # fmt: skip
    return int(derivative)


class Trajectory(ABC):
    """A position trajectory with exact derivatives 0..4; subclasses implement :meth:`_evaluate`.

    ``evaluate(t, derivative)`` is (N, 3) in m, m/s, m/s^2, m/s^3, m/s^4 (world frame, z up). The
    desired yaw is not part of it (a scenario gives it); :meth:`yaw` is 0 so that a trajectory is also a
    :class:`TrajectoryLike`.
    """

    @abstractmethod
    def _evaluate(self, t: np.ndarray, derivative: int) -> np.ndarray:
        """(N, 3) for a 1-D float array t."""

    def evaluate(self, t: np.ndarray | float, derivative: int = 0) -> np.ndarray:
        """The ``derivative``-th time derivative (0..4) at times t: shape t.shape + (3,)."""
        derivative = check_derivative(derivative)
        t = np.asarray(t, dtype=float)
        return self._evaluate(np.atleast_1d(t).ravel(), derivative).reshape(t.shape + (3,))

    @property
    def starts(self) -> tuple[float, ...]:
        """Times where the trajectory's velocity steps (stages of Remark 6); (0.0,) for a smooth one."""
        return (0.0,)

    def position(self, t: np.ndarray) -> np.ndarray:
        return self.evaluate(t, 0)

    def velocity(self, t: np.ndarray) -> np.ndarray:
        return self.evaluate(t, 1)

    def acceleration(self, t: np.ndarray) -> np.ndarray:
        return self.evaluate(t, 2)

    def jerk(self, t: np.ndarray) -> np.ndarray:
        return self.evaluate(t, 3)

    def snap(self, t: np.ndarray) -> np.ndarray:
        return self.evaluate(t, 4)

    def yaw(self, t: np.ndarray) -> np.ndarray:
        return np.zeros(np.shape(t))

    @property
    def axes(self) -> tuple[AxisSignal, AxisSignal, AxisSignal]:
        """(x_d, y_d, z_d) as signals a :class:`Scenario` takes for its ``position``."""
        return (AxisSignal(self, 0), AxisSignal(self, 1), AxisSignal(self, 2))


@dataclass(frozen=True)
class AxisSignal:
    """One axis of a :class:`Trajectory` with the signal interface of a Scenario: ``evaluate(t, derivative)``
    and ``starts``."""

    trajectory: Trajectory
    axis: int

    def evaluate(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        return self.trajectory.evaluate(t, derivative)[..., self.axis]

    @property
    def starts(self) -> tuple[float, ...]:
        return self.trajectory.starts


def held(t: np.ndarray, start: float, derivative: int, shape: Any) -> np.ndarray:
    """``shape(tau, derivative)`` at tau = t - start for t >= start, held at its tau = 0 value (zero
    derivatives) before: a trajectory that begins at ``start`` from rest at its first point."""
    tau = t - start
    out = shape(np.maximum(tau, 0.0), derivative)
    before = tau < 0.0
    if before.any():
        out[before] = shape(np.zeros(1), 0)[0] if derivative == 0 else 0.0
    return out


def start_stages(start: float) -> tuple[float, ...]:
    return (0.0, float(start)) if start > 0.0 else (0.0,)


# --------------------------------------------------------------------------------------------------
# any TrajectoryLike as signals, and a Scenario from a trajectory


@dataclass(frozen=True)
class _MethodSignal:
    """One component of a TrajectoryLike's outputs as a signal: derivative d from the d-th method."""

    source: Any
    methods: tuple[str | None, ...]  # the method giving derivative 0, 1, 2, ... (None: zero)
    index: int | None  # column of an (N, 3) output, None for (N,)
    starts: tuple[float, ...]

    def evaluate(self, t: np.ndarray, derivative: int = 0) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        if derivative >= len(self.methods) or self.methods[derivative] is None:
            if derivative < len(self.methods):
                return np.zeros(t.shape)
            raise ConfigError(f"{type(self.source).__name__} gives derivatives 0..{len(self.methods) - 1} here, not {derivative}")
        out = np.asarray(getattr(self.source, self.methods[derivative])(t), dtype=float)
        return out[..., self.index] if self.index is not None else out.reshape(t.shape)


def signals_of(trajectory: Any, duration: float | None = None) -> tuple[Any, Any, Any, Any]:
    """(x_d, y_d, z_d, psi_d) signals of a :class:`Trajectory` or any :class:`TrajectoryLike`.

    A TrajectoryLike's yaw rate and acceleration come from ``yaw_rate(t)`` and ``yaw_acceleration(t)``;
    without them the yaw must be constant on [0, ``duration``] (checked on 257 points), else ConfigError.
    """
    if not isinstance(trajectory, TrajectoryLike):
        raise ConfigError(f"trajectory must have position(t), velocity(t), acceleration(t) and yaw(t), got {type(trajectory).__name__}")
    starts = tuple(float(s) for s in getattr(trajectory, "starts", (0.0,)))
    if isinstance(trajectory, Trajectory):
        x, y, z = trajectory.axes
    else:
        methods: tuple[str | None, ...] = ("position", "velocity", "acceleration")
        for extra in ("jerk", "snap"):  # higher derivatives where the object has them, in order
            if not hasattr(trajectory, extra):
                break
            methods += (extra,)
        x, y, z = (_MethodSignal(trajectory, methods, i, starts) for i in range(3))
    has_rates = hasattr(trajectory, "yaw_rate") and hasattr(trajectory, "yaw_acceleration")
    if not has_rates and not isinstance(trajectory, Trajectory):
        probe = np.linspace(0.0, 1.0 if duration is None else duration, 257)
        yaw = np.asarray(trajectory.yaw(probe), dtype=float)
        if not np.all(yaw == yaw[0]):
            raise ConfigError(f"{type(trajectory).__name__}.yaw varies: give yaw_rate(t) and yaw_acceleration(t) as well (rad/s, rad/s^2)")
    psi = _MethodSignal(trajectory, ("yaw", "yaw_rate", "yaw_acceleration") if has_rates else ("yaw", None, None), None, starts)
    return x, y, z, psi


__all__ = ["AxisSignal", "MAX_DERIVATIVE", "Trajectory", "TrajectoryLike", "signals_of"]
