"""The Gymnasium adapter: ``gymnasium.make("quadctl/Track-v0", scenario="2")``.

:class:`TrackEnv` wraps the dm_control environment of :func:`quadctl.env.load` (same task, same
numbers): ``Box`` spaces, the observation flattened in the order of
:data:`quadctl.env.task.OBSERVATIONS` (``observation_dict`` names it again), the action U1..U4 in the
actuators' eq. (76) ranges (or, with ``normalize_actions=True``, in [-1, 1] mapped affinely onto
them). An episode ends ``terminated`` on divergence (dm_control's discount 0) and ``truncated`` at the
scenario's end (discount 1); ``info`` holds the time, the vehicle seed and, once diverged, the
flight's failure dict.

Seeding. ``reset(seed=s)`` flies the vehicle that ``quadctl fly --seed s`` flies (the inertia draw of
seed s) and seeds ``np_random``; ``reset()`` after it draws the next vehicle's seed from
``np_random`` when ``randomize_vehicle`` (the default: one vehicle of the paper's 30 % inertia
variation per episode, a reproducible sequence), else flies the same vehicle again. ``info["seed"]``
is the vehicle's seed, so any episode can be re-flown with ``quadctl fly --seed``.
No render modes: record an episode (:func:`quadctl.env.record_episode`) and render the
``FlightResult`` (``quadctl.video.render_video``), or fly live with ``quadctl view``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from quadctl.env.physics import QuadrotorPhysics
from quadctl.env.levels import load
from quadctl.env.task import TrackingEnvironment, normalized_action
from quadctl.bounds import check_seed
from quadctl.errors import ConfigError, require
from quadctl.extras import require_extra
from quadctl.spec import FlightSpec

gymnasium = require_extra("gymnasium", "gym", "quadctl.env.gym (quadctl/Track-v0)")
from gymnasium import spaces  # noqa: E402  after the extra's check

SEED_RANGE = 2**31  # vehicle seeds drawn by reset() lie in [0, 2**31)


#: Keywords of :func:`quadctl.env.load` beside the flight's own (the :class:`~quadctl.FlightSpec` fields).
ENV_OPTIONS = ("action", "inner", "preview", "reward", "legacy_step")


def env_spec(scenario: Any, seed: int | None, load_kwargs: dict[str, Any]) -> tuple[FlightSpec, dict[str, Any]]:
    """(the flight's spec, the environment's own options) of an environment's keywords: ``scenario`` a
    scenario with the spec's fields among ``load_kwargs``, or a :class:`~quadctl.FlightSpec` alone;
    ``seed`` (None: the spec's) replaces the spec's seed."""
    kwargs = dict(load_kwargs)
    options = {key: kwargs.pop(key) for key in ENV_OPTIONS if key in kwargs}
    if isinstance(scenario, FlightSpec):
        if kwargs:
            raise ConfigError(f"a FlightSpec comes alone, got also {', '.join(sorted(kwargs))}: change a field with spec.replace(...)")
        spec = scenario if seed is None else scenario.replace(seed=seed)
    else:
        spec = FlightSpec(scenario=scenario, **kwargs) if seed is None else FlightSpec(scenario=scenario, seed=seed, **kwargs)
    return spec, options


class TrackEnv(gymnasium.Env):
    """quadctl's tracking task as a ``gymnasium.Env`` (keyword arguments: those of :func:`quadctl.env.load`)."""

    metadata = {"render_modes": []}

    def __init__(self, scenario: Any = "2", *, seed: int | None = None, randomize_vehicle: bool = True, normalize_actions: bool = False,
                 render_mode: str | None = None, **load_kwargs: Any) -> None:  # fmt: skip
        require(render_mode is None, "render_mode", "None (this environment renders through quadctl.video or quadctl view)", render_mode)
        for key in ("flat_observation",):
            if key in load_kwargs:
                raise ConfigError(f"{key} is set by the Gymnasium adapter itself")
        self.render_mode = None
        self.randomize_vehicle = bool(randomize_vehicle)
        self.normalize_actions = bool(normalize_actions)
        self._scenario, self._load_kwargs = scenario, dict(load_kwargs)
        spec, options = env_spec(scenario, seed, load_kwargs)
        self._spec, self._options = spec, options
        self.dm_env: TrackingEnvironment = load(spec, **options)
        self.vehicle_seed = int(spec.seed)
        task = self.dm_env.task
        self.task = task
        lower, upper = self.dm_env.physics.limits
        self._lower, self._upper = lower, upper
        self._half, self._mid = (upper - lower) / 2.0, (upper + lower) / 2.0
        if self.normalize_actions:
            self.action_space = spaces.Box(-1.0, 1.0, (4,), np.float64)
        else:
            self.action_space = spaces.Box(lower, upper, (4,), np.float64)
        self.observation_space = spaces.Box(-np.inf, np.inf, (task.observation_size,), np.float64)

    # --- Gymnasium's Env ------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        if seed is not None:
            check_seed(seed)  # the bound of quadctl fly --seed, before Gymnasium seeds np_random with it
        super().reset(seed=seed)
        if seed is not None:
            self._fly_vehicle(int(seed))
        elif self.randomize_vehicle and self._started:
            self._fly_vehicle(int(self.np_random.integers(SEED_RANGE)))
        self._started = self._running = True
        self.dm_env.reset()
        return self.task.flat_observation, self._info()

    _started = _running = False

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if not self._running:
            raise ConfigError("step() needs a running episode: call reset() first (and again after terminated or truncated)")
        a = np.asarray(action, dtype=np.float64)
        if self.normalize_actions:
            if a.shape != (4,):
                raise ConfigError(f"action must be 4 values, got shape {a.shape}")
            u = np.empty(4)
            normalized_action(a, self._mid, self._half, u)  # the vector environment's kernel
            a = u
        ts = self.dm_env.step(a)
        last = ts.last()
        terminated = bool(last and ts.discount == 0.0)
        truncated = bool(last and not terminated)
        self._running = not last
        return self.task.flat_observation, float(ts.reward), terminated, truncated, self._info()

    def close(self) -> None:
        pass

    # --- quadctl ----------------------------------------------------------------------------------
    def observation_dict(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        """The named observation (``OrderedDict``, views) of a flat one: what ``quadctl.env`` policies read."""
        return self.task.unflatten(observation)

    def action_of(self, command: Any) -> np.ndarray:
        """The action that applies ``command`` (U1..U4): itself, or its normalised form."""
        u = np.asarray(command, dtype=np.float64)
        return (u - self._mid) / self._half if self.normalize_actions else u

    def _fly_vehicle(self, seed: int) -> None:
        """The flight of ``quadctl fly --seed seed``: its vehicle and every draw its stages make."""
        if seed == self.vehicle_seed:
            return
        legacy = self.dm_env.physics.legacy_step
        self.dm_env = load(self._spec.replace(seed=seed), **{**self._options, "legacy_step": legacy})
        self.task = self.dm_env.task
        self.vehicle_seed = seed

    def _info(self) -> dict[str, Any]:
        task = self.task
        info: dict[str, Any] = {"time": task.step_index * task.control_dt, "seed": self.vehicle_seed}
        if task.failure is not None:
            info["failure"] = dict(task.failure)
        return info

    @property
    def physics(self) -> QuadrotorPhysics:
        return self.dm_env.physics


__all__ = ["TrackEnv", "SEED_RANGE", "ENV_OPTIONS", "env_spec"]
