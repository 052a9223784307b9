"""The bare MuJoCo step that every speed figure of quadctl is held against.

``mujoco.mj_step`` in a plain Python loop on models/quadrotor.xml (RK4, the paper's 0.009 s), the
vehicle at hover thrust, nothing else: what any MuJoCo user's simplest loop costs. ``quadctl bench``
pairs each flight with it, the sweep throughput runs it on the sweep's processes for the physics
limit, and experiments/peers.py sets the other simulators beside it.
"""

from __future__ import annotations

import time
from collections.abc import Callable


def bare_loop_seconds(steps: int, flights: int = 1, clock: Callable[[], float] = time.process_time) -> list[float]:
    """Seconds of each of ``flights`` bare loops of ``steps`` steps, by ``clock`` (CPU time of this
    process by default: blind to other processes on shared cores). The model is built before the
    first clock; each loop starts from a reset at hover thrust."""
    import mujoco

    from quadctl.model import build_model

    model, params = build_model("body")
    data = mujoco.MjData(model)
    times = []
    for _ in range(flights):
        mujoco.mj_resetData(model, data)
        data.ctrl[0] = params.hover_thrust
        began = clock()
        for _ in range(steps):
            mujoco.mj_step(model, data)
        times.append(clock() - began)
    return times


__all__ = ["bare_loop_seconds"]
