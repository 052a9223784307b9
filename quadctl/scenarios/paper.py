"""The paper's two scenarios: eqs. (77)-(78) and Table 1 with eq. (79)."""

from __future__ import annotations

import functools
import math

from quadctl.scenarios.scenario import Scenario
from quadctl.trajectories.signals import Piece, PiecewiseSignal, Sinusoid, cosine

TWO_PI = 2.0 * math.pi
const = PiecewiseSignal.constant


def _steady(value: float) -> Piece:
    return Piece(0.0, value)


@functools.cache  # a Scenario is immutable: built and checked once per process, not once per flight
def scenario_1() -> Scenario:
    """eq. (77): hold (2, 2, 2) m until 2 pi s, then x = sin t + 2, y = cos t + 1,
    z = 1 + cos^2 t + 2 sin^2 t = 2.5 - 0.5 cos 2t; psi_d = 30 deg; 40 s. Disturbances eq. (78)."""
    x = PiecewiseSignal((_steady(2.0), Piece(TWO_PI, 2.0, (Sinusoid(1.0, 1.0),))))
    y = PiecewiseSignal((_steady(2.0), Piece(TWO_PI, 1.0, (cosine(1.0, 1.0),))))
    z = PiecewiseSignal((_steady(2.0), Piece(TWO_PI, 2.5, (cosine(-0.5, 2.0),))))
    sin_t = PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.5, 1.0),)),))
    disturbance = (
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.8, 1.0),)),)),  # d_x = 0.8 cos t
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.8, math.pi / 3.0),)),)),  # d_y = 0.8 sin(pi t / 3)
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.8, 1.0),)),)),  # d_z = 0.8 sin t
        sin_t, sin_t, sin_t,  # d_phi = d_theta = d_psi = 0.5 sin t
    )  # fmt: skip
    return Scenario(
        name="1",
        description="Scenario 1: hold, then a 3-D curve (eq. (77)); sinusoidal disturbances (eq. (78)); 40 s",
        duration=40.0,
        position=(x, y, z),
        yaw=const(math.radians(30.0)),
        disturbance=disturbance,
    )


@functools.cache
def scenario_2() -> Scenario:
    """Table 1: the square (1,1,3) -> (3,1,3) -> (3,3,3) -> (1,3,3) -> (1,1,3) m with steps at
    10, 20, 30, 40 s; psi_d = 15 deg; 70 s. Disturbances eq. (79), pieces at 10, 20, 60 s."""
    corners = ((0.0, 1, 1), (10.0, 3, 1), (20.0, 3, 3), (30.0, 1, 3), (40.0, 1, 1))
    x = PiecewiseSignal(tuple(Piece(t, float(cx)) for t, cx, _ in corners))
    y = PiecewiseSignal(tuple(Piece(t, float(cy)) for t, _, cy in corners))
    z = const(3.0)
    quarter = math.pi / 4.0
    disturbance = (
        PiecewiseSignal((
            Piece(0.0, 0.0, (Sinusoid(0.27, 1.0, -1.0), cosine(0.46, math.pi / 3.0))),
            Piece(10.0, 0.77),
            Piece(20.0, 0.0, (Sinusoid(0.52, 5.0 / 7.0, -0.7),)),
            Piece(60.0, 0.7),
        )),
        PiecewiseSignal((
            Piece(0.0, 0.0, (Sinusoid(0.45, math.pi / 3.0), cosine(0.27, 1.0, -2.1))),
            Piece(10.0, -0.77),
            Piece(20.0, 0.0, (cosine(0.58, 0.75, 1.2),)),
            Piece(60.0, -0.7),
        )),
        PiecewiseSignal((
            Piece(0.0, 0.0, (cosine(0.47, math.pi / 3.0), Sinusoid(0.25, 1.55, -10.0 * math.pi))),
            Piece(10.0, 0.82),
            Piece(20.0, 0.0, (Sinusoid(0.7, 1.0, quarter),)),
            Piece(60.0, 0.75),
        )),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.5, 0.2),)), Piece(10.0, 0.5), Piece(20.0, 0.0, (Sinusoid(0.5, 1.0),)), Piece(60.0, 0.5))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.5, 0.2),)), Piece(10.0, 0.5), Piece(20.0, 0.0, (Sinusoid(0.5, 1.0),)), Piece(60.0, 0.5))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.5, 0.2),)), Piece(10.0, 0.5), Piece(20.0, 0.0, (Sinusoid(0.5, 1.0),)), Piece(60.0, 0.5))),
    )  # fmt: skip
    return Scenario(
        name="2",
        description="Scenario 2: the square of Table 1 at 3 m; piecewise disturbances (eq. (79)); 70 s",
        duration=70.0,
        position=(x, y, z),
        yaw=const(math.radians(15.0)),
        disturbance=disturbance,
    )
