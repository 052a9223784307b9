"""The training scenarios of ``quadctl tune`` (``tuning`` also experiments/tune_baselines.py's): neither a paper scenario."""

from __future__ import annotations

import math

from quadctl.scenarios.scenario import Scenario
from quadctl.trajectories.signals import Piece, PiecewiseSignal, Sinusoid, cosine


def tuning_scenario() -> Scenario:
    """Hold (1.5, -1, 1.5) m to 4 s; a figure-of-eight to 20 s; a step to (0, 0.5, 2.5) m held to 30 s.

    psi_d = -20 deg. Disturbances: sinusoids of other amplitudes, frequencies and phases than eqs. (78)/(79)
    to 12 s, then biases with ripple (the constant pieces test integral action / robustness). The
    scenario of experiments/tune_baselines.py (docs/baselines.md), moved here.
    """
    x = PiecewiseSignal((Piece(0.0, 1.5), Piece(4.0, 1.5, (Sinusoid(1.0, 0.8, -3.2),)), Piece(20.0, 0.0)))
    y = PiecewiseSignal((Piece(0.0, -1.0), Piece(4.0, -1.0, (Sinusoid(0.6, 1.6, -6.4),)), Piece(20.0, 0.5)))
    z = PiecewiseSignal((Piece(0.0, 1.5), Piece(4.0, 1.5, (Sinusoid(0.4, 0.5, -2.0),)), Piece(20.0, 2.5)))
    disturbance = (
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.6, 0.9, 0.4),)), Piece(12.0, 0.6, (Sinusoid(0.2, 1.3),)))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.6, 0.6),)), Piece(12.0, -0.5, (Sinusoid(0.3, 0.7),)))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.7, 1.2, 1.0),)), Piece(12.0, 0.6))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.4, 0.8),)), Piece(12.0, 0.4))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.4, 0.6),)), Piece(12.0, -0.4))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.4, 1.1),)), Piece(12.0, 0.3))),
    )
    return Scenario(
        name="tuning",
        description="Tuning: hold, figure-of-eight, step; own disturbances; 30 s (neither paper scenario)",
        duration=30.0,
        position=(x, y, z),
        yaw=PiecewiseSignal.constant(math.radians(-20.0)),
        disturbance=disturbance,
    )


def tuning_steps_scenario() -> Scenario:
    """Steps of 2.06-2.45 m between five points in 3-D, 6 s apart; psi_d = 30 deg; 32 s (neither paper scenario).

    The step responses a paper scenario 2 flight is scored on, taught without flying it: other
    corners, sizes, directions (z too) and spacing than Table 1's square. Disturbances of its own:
    sinusoids of other amplitudes, frequencies and phases than eq. (79) to 9 s, then biases with ripple
    that change at 21 s, between the steps (scenario 2's change with them).
    """
    points = ((0.0, 0.5, 0.5, 2.0), (6.0, 2.5, 1.0, 2.0), (12.0, 1.5, 2.8, 2.6), (18.0, 0.5, 0.8, 1.6), (24.0, 2.2, 2.0, 2.2))
    x, y, z = (PiecewiseSignal(tuple(Piece(p[0], float(p[k])) for p in points)) for k in (1, 2, 3))
    disturbance = (
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.5, 0.8, 0.3),)), Piece(9.0, -0.6, (Sinusoid(0.2, 1.7),)), Piece(21.0, 0.7))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.4, 1.1),)), Piece(9.0, 0.7), Piece(21.0, -0.5, (Sinusoid(0.25, 0.9),)))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.6, 0.6, -0.5),)), Piece(9.0, 0.5, (Sinusoid(0.2, 1.4),)), Piece(21.0, -0.4))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.3, 1.3),)), Piece(9.0, -0.3), Piece(21.0, 0.5))),
        PiecewiseSignal((Piece(0.0, 0.0, (cosine(0.5, 0.7),)), Piece(9.0, 0.4), Piece(21.0, -0.3))),
        PiecewiseSignal((Piece(0.0, 0.0, (Sinusoid(0.3, 0.9),)), Piece(9.0, -0.4), Piece(21.0, 0.2))),
    )  # fmt: skip
    return Scenario(
        name="tuning-steps",
        description="Tuning: 3-D steps of 2.1-2.4 m every 6 s; own disturbances; 32 s (neither paper scenario)",
        duration=32.0,
        position=(x, y, z),
        yaw=PiecewiseSignal.constant(math.radians(30.0)),
        disturbance=disturbance,
    )
