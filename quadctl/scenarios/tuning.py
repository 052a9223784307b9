"""The training scenario of ``quadctl tune`` and experiments/tune_baselines.py: neither paper scenario."""

from __future__ import annotations

import math

from quadctl.scenarios.scenario import Scenario
from quadctl.scenarios.signals import Piece, PiecewiseSignal, Sinusoid, cosine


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
