"""Trajectory library: position references with exact derivatives to the 4th order, usable in scenarios.

    MinimumSnap   piecewise 7th-order polynomials through waypoints minimising the snap energy
                  (Mellinger & Kumar 2011), at rest at both ends
    SmoothStep    the 7th-order rest-to-rest step (the one-piece minimum-snap trajectory)
    Circle        a horizontal circle          Helix        a circle that climbs
    Lissajous     sinusoids per axis           FigureEight  the 1:2 Lissajous figure-eight

Each is a :class:`Trajectory`: ``evaluate(t, derivative)`` (N, 3), ``position``/``velocity``/
``acceleration``/``jerk``/``snap``, and ``axes``, three signals a :class:`~quadctl.scenarios.Scenario`
takes as its ``position``. :func:`quadctl.scenarios.scenario_from` builds a Scenario from a Trajectory or from any object
with ``position(t)``, ``velocity(t)``, ``acceleration(t)`` and ``yaw(t)`` (:class:`TrajectoryLike`).
Scenario files name them with ``[trajectory] type = ...`` (docs/scenario-files.md).
"""

from __future__ import annotations

from quadctl.trajectories.base import AxisSignal, Trajectory, TrajectoryLike, signals_of
from quadctl.trajectories.periodic import Circle, FigureEight, Helix, Lissajous
from quadctl.trajectories.polynomial import MinimumSnap, SmoothStep

__all__ = [
    "AxisSignal",
    "Circle",
    "FigureEight",
    "Helix",
    "Lissajous",
    "MinimumSnap",
    "SmoothStep",
    "Trajectory",
    "TrajectoryLike",
    "signals_of",
]
