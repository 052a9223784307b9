"""The environment at a command level: a policy's action is the wrench, body rates or attitude.

``load(scenario, action="rates")`` is :func:`quadctl.env.task.load`'s environment whose action is
(U1 N, p_d, q_d, r_d rad/s); ``action="attitude"``: (U1 N, phi_d, theta_d, psi_d rad). quadctl's inner
loops (:mod:`quadctl.controllers.inner`, the nominal vehicle's inertia and limits) complete it into the
wrench every control step, from the true state the physics holds, before the wrench is clamped and
applied as for a wrench action. ``action="wrench"`` (the default) is the environment of
:func:`quadctl.env.task.load` unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from dm_env import specs

from quadctl.controllers.inner import INNER, INNER_PARAMS, LEVELS, InnerLoopGains, check_level, complete_attitude, complete_rates, inner_parameters
from quadctl.env.task import TrackingEnvironment, TrackingTask
from quadctl.env.task import load as load_wrench
from quadctl.errors import ConfigError
from quadctl.state import REFERENCE


#: Each level's action channels and their units (the action spec's name, an episode's action signals).
ACTION_CHANNELS = {
    "wrench": (("U1", "U2", "U3", "U4"), ("N", "N m", "N m", "N m")),
    "rates": (("U1", "p_d", "q_d", "r_d"), ("N", "rad/s", "rad/s", "rad/s")),
    "attitude": (("U1", "phi_d", "theta_d", "psi_d"), ("N", "rad", "rad", "rad")),
}
_NAMES = {level: ",".join(channels) for level, (channels, _) in ACTION_CHANNELS.items()}
_MAX_RATE = [INNER_PARAMS.max_rate_x, INNER_PARAMS.max_rate_y, INNER_PARAMS.max_rate_z]


class LevelTask(TrackingTask):
    """A :class:`TrackingTask` whose action is at ``level`` (module doc); built by :func:`load`."""

    level: str
    _inner_par: np.ndarray

    def _complete_with(self, level: str, par: np.ndarray) -> None:
        self.level, self._inner_par = level, par
        self._inner_mem, self._s, self._u = np.zeros(len(INNER)), np.zeros(12), np.zeros(4)

    def initialize_episode(self, physics: Any) -> None:
        self._inner_mem[:] = 0.0
        super().initialize_episode(physics)

    def before_step(self, action: Any, physics: Any) -> None:
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (4,):
            raise ConfigError(f"action must be 4 values at the {self.level} level ({_NAMES[self.level]}), got shape {a.shape}")
        physics.measure(self._s)
        self._u[:] = a
        if self.level == "rates":
            complete_rates(self._inner_mem, 0, self._inner_par, 0, self._s, self._u)
        else:
            complete_attitude(self._inner_mem, 0, self._inner_par, 0, self._s, self._u, float(self.references[self._k, REFERENCE.dpsi]))
        super().before_step(self._u, physics)

    def action_spec(self, physics: Any) -> specs.BoundedArray:
        """U1 within its limits; body rates within the inner loop's ``max_rate``, or roll and pitch within
        +-pi/2 and yaw within +-pi."""
        lower, upper = physics.limits
        if self.level == "rates":
            reach = self._inner_par[_MAX_RATE]
            low, high = [lower[0], *(-reach)], [upper[0], *reach]
        else:
            half = np.pi / 2
            low, high = [lower[0], -half, -half, -np.pi], [upper[0], half, half, np.pi]
        return specs.BoundedArray((4,), np.float64, np.array(low), np.array(high), name=_NAMES[self.level])


def load(scenario: Any = "2", *, action: str = "wrench", inner: InnerLoopGains | None = None, **kwargs: Any) -> TrackingEnvironment:
    """:func:`quadctl.env.task.load` with the action at ``action`` ("wrench", "rates" or "attitude";
    ``inner``: the inner loops' gains, default :class:`InnerLoopGains`)."""
    check_level(action)
    env = load_wrench(scenario, **kwargs)
    if action == "wrench":
        if inner is not None:
            raise ConfigError("inner: the inner loops' gains apply to a rates or attitude action, not to the wrench")
        return env
    task = env.task
    task.__class__ = LevelTask  # the same task, its action completed by the inner loops
    task._complete_with(action, inner_parameters(env.nominal, task.control_dt, inner or InnerLoopGains()))
    env.options["action"] = action
    return env


__all__ = ["load", "LevelTask", "LEVELS"]
