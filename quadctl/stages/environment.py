"""The world around the vehicle: wind through the drag model, and pushes.

Both are :class:`~quadctl.stages.base.EnvironmentStage`: external accelerations added to the
scenario's disturbances on the physics-step grid before the flight, so they reach MuJoCo the same way
(``xfrc_applied``, torque refreshed every step) and keep the flight on its compiled step.

**Wind** acts through the vehicle's aerodynamic drag on the air-relative velocity. quadctl's drag is
eq. (6)'s linear one, −m k ⊙ v with k = ``VehicleParams.drag_linear`` (1/s), which MuJoCo applies as
dof damping; on the air-relative velocity v − w it is −m k ⊙ (v − w) = −m k ⊙ v + m k ⊙ w, so the
wind adds exactly the acceleration k ⊙ w(t) to d_p: not an approximation of the drag model, the model
itself. ``drag`` overrides k (the paper's 0.01 1/s makes a 5 m/s wind a 0.05 m/s² push; a real
1.5 kg frame is nearer 0.2-0.4 1/s). A wind model is any object with
``velocity(t, rng) -> (len(t), 3)`` world-frame m/s (quadctl.wind: constant, discrete gust, Dryden).

**Push**: a force (world frame, N) through the centre of mass and a torque (body frame, N m) held for
[start, start + duration); an impulse is a short push (force x duration = the impulse, N s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from quadctl.njit import njit

from quadctl.errors import require
from quadctl.stages.base import EnvironmentStage, FlightContext

#: The wind's seed stream, np.random.default_rng([seed, WIND_STREAM, position]).
WIND_STREAM = 2


@dataclass(frozen=True)
class Wind(EnvironmentStage):
    """The wind field ``model`` acting through the drag k ⊙ (v − w) (module docstring)."""

    model: Any
    drag: tuple[float, float, float] | None = None  # 1/s; None: the flown vehicle's drag_linear

    def __post_init__(self) -> None:
        require(callable(getattr(self.model, "velocity", None)), "wind model", "an object with velocity(t, rng)", self.model)
        if self.drag is not None:
            require(len(self.drag) == 3 and all(math.isfinite(k) and k >= 0.0 for k in self.drag), "drag", "3 values >= 0 (1/s)", self.drag)

    def wind(self, flight: FlightContext, t: np.ndarray) -> np.ndarray:
        """The wind velocity (len(t), 3), m/s, world frame, from the flight's seed."""
        rng = np.random.default_rng([flight.seed, WIND_STREAM, flight.position])
        w = np.asarray(self.model.velocity(t, rng), dtype=float)
        require(w.shape == (len(t), 3) and bool(np.all(np.isfinite(w))), "wind model velocity", f"{len(t)} finite rows of 3", w.shape)
        return w

    def disturbance(self, flight: FlightContext, t: np.ndarray) -> np.ndarray:
        k = np.array(self.drag if self.drag is not None else flight.vehicle.drag_linear, dtype=float)
        out = np.zeros((len(t), 6))
        out[:, :3] = k * self.wind(flight, t)
        return out


def wind_stage(models: list[Any], drag: tuple[float, float, float] | None = None) -> Wind | None:
    """The Wind stage of several wind models (their sum), or None when there are none."""
    from quadctl.wind import WindSum

    if not models:
        return None
    return Wind(models[0] if len(models) == 1 else WindSum(tuple(models)), drag)


@dataclass(frozen=True)
class Push(EnvironmentStage):
    """``force`` (N, world) and ``torque`` (N m, body) over [start, start + duration). The force acts
    through the centre of mass, or at ``point`` (m, body frame, e.g. the end of a rotor arm), where it
    also turns the body by r x F, computed at the body's attitude every physics step (as MuJoCo's
    mj_applyFT does for a point force)."""

    start: float
    duration: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    point: tuple[float, float, float] | None = None

    def __post_init__(self) -> None:
        require(math.isfinite(self.start) and self.start >= 0.0, "push start", ">= 0 s and finite", self.start)
        require(math.isfinite(self.duration) and self.duration > 0.0, "push duration", "> 0 s and finite", self.duration)
        for name in ("force", "torque") + (("point",) if self.point is not None else ()):
            value = getattr(self, name)
            require(len(value) == 3 and all(math.isfinite(v) for v in value), f"push {name}", "3 finite values", value)

    def disturbance(self, flight: FlightContext, t: np.ndarray) -> np.ndarray:
        """(len(t), 6) accelerations; with a ``point``, (len(t), 12): the force and its point in
        columns 6:12 (the plant turns them into a wrench at its attitude each step)."""
        held = (t >= self.start) & (t < self.start + self.duration)
        out = np.zeros((len(t), 6 if self.point is None else 12))
        out[held, 3:6] = np.array(self.torque) / np.array(flight.vehicle.inertia)
        if self.point is None:
            out[held, :3] = np.array(self.force) / flight.vehicle.mass
        else:
            out[held, 6:9], out[held, 9:12] = np.array(self.force), np.array(self.point)
        return out


@njit(cache=True)
def _event_push(mem, par, k, t, s, d):
    """mem = (triggered, t0); par = (centre 3, radius, duration, F/m 3, tau/J 3, at a point, F 3, r 3)."""
    if mem[0] == 0.0:
        dx, dy, dz = s[0] - par[0], s[1] - par[1], s[2] - par[2]
        if dx * dx + dy * dy + dz * dz <= par[3] * par[3]:
            mem[0], mem[1] = 1.0, t
    if mem[0] == 1.0 and t < mem[1] + par[4]:
        if par[11] == 0.0:
            for i in range(3):
                d[i] = d[i] + par[5 + i]
        else:
            for i in range(3):
                d[6 + i] = d[6 + i] + par[12 + i]
                d[9 + i] = par[15 + i]
        for i in range(3):
            d[3 + i] = d[3 + i] + par[8 + i]


@dataclass(frozen=True)
class EventPush(EnvironmentStage):
    """A push by event: ``force`` (N, world; at the body ``point`` if given) and ``torque`` (N m, body)
    held for ``duration`` s from the first control step at which the vehicle's true position is within
    ``radius`` m of ``near`` (a gate, a waypoint, a corner of the path)."""

    near: tuple[float, float, float]
    radius: float
    duration: float
    force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque: tuple[float, float, float] = (0.0, 0.0, 0.0)
    point: tuple[float, float, float] | None = None

    kernel = _event_push
    in_step = True

    def __post_init__(self) -> None:
        require(math.isfinite(self.radius) and self.radius > 0.0, "push radius", "> 0 m and finite", self.radius)
        require(math.isfinite(self.duration) and self.duration > 0.0, "push duration", "> 0 s and finite", self.duration)
        for name in ("near", "force", "torque") + (("point",) if self.point is not None else ()):
            value = getattr(self, name)
            require(len(value) == 3 and all(math.isfinite(v) for v in value), f"push {name}", "3 finite values", value)

    def disturbance(self, flight: FlightContext, t: np.ndarray) -> np.ndarray:
        return np.zeros((len(t), 6 if self.point is None else 12))  # a point force needs rows of 12

    def prepare(self, flight: FlightContext) -> tuple[np.ndarray, np.ndarray]:
        m, j = flight.vehicle.mass, np.array(flight.vehicle.inertia)
        par = np.concatenate([self.near, [self.radius, self.duration], np.array(self.force) / m, np.array(self.torque) / j,
                              [0.0 if self.point is None else 1.0], self.force, self.point or (0.0, 0.0, 0.0)])  # fmt: skip
        return np.zeros(2), par


__all__ = ["Wind", "Push", "EventPush", "WIND_STREAM", "wind_stage"]
