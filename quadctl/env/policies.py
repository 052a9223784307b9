"""Policies (``TimeStep`` -> action) and the recorder that turns an episode into a ``FlightResult``.

:func:`policy` makes any registered controller a policy: it rebuilds the controller's measurement
(:class:`quadctl.state.State`) and reference from the observation — exact copies of the values a
flight hands the controller — and runs the controller on them: a compiled controller's ``@njit``
kernel on its arrays (the kernel the flight's compiled step runs), a Python controller's ``update``
with t = k control_dt. Flown through :func:`quadctl.env.load` and recorded with
:func:`record_episode`, it gives the flight of :func:`quadctl.runner.fly` with the same arguments,
bit for bit (tests/env/test_env.py). :func:`random_policy` draws uniform actions inside the action spec.

:func:`record_episode` flies one episode with any policy and stores it as the
:class:`quadctl.result.FlightResult` a flight returns (states, references, commands, applied inputs,
disturbances, the policy's signals, status and failure, info), so metrics, figures
(:func:`quadctl.plots.write_figures`), ``.rrd`` (:func:`quadctl.recording.record_rerun`) and videos
(:func:`quadctl.video.render_video`) take a learned or random policy as they take a flight.
"""

from __future__ import annotations

import dataclasses
import math
import time as wallclock
from collections.abc import Callable, Mapping
from typing import Any

import dm_env
import numpy as np

from quadctl.controllers import CompiledController, Controller, make_controller, vehicle_gains
from quadctl.errors import CommandError, ConfigError, require
from quadctl.model import PAPER_TIMESTEP
from quadctl.params import VehicleParams
from quadctl.result import FlightResult
from quadctl.runner import nominal_params
from quadctl.signals import Signal
from quadctl.state import Reference, State

_new_tuple = tuple.__new__
_STATE_PARTS = ("position", "euler", "velocity", "euler_rates")  # State = (x, y, z, phi, theta, psi, vx, vy, vz, dphi, dtheta, dpsi)


def _observation_of(step: Any) -> Mapping[str, np.ndarray]:
    return step.observation if isinstance(step, dm_env.TimeStep) else step


class ControllerPolicy:
    """A registered controller (or a built :class:`Controller`) as a policy: ``policy(timestep) -> U``.

    The controller is reset on every FIRST step (and by ``reset()``, which dm_control's viewer calls).
    ``signals()`` returns its recorded signals after the last call (``signal_spec`` names them).
    """

    def __init__(self, controller: Controller, *, control_dt: float, gains: Any = None) -> None:
        self.controller = controller
        self.name = controller.name or type(controller).__name__
        self.control_dt = float(control_dt)
        self.gains = gains
        self.signal_spec: tuple[Signal, ...] = tuple(controller.signal_spec)
        self._compiled = isinstance(controller, CompiledController) and type(controller).python_only is None
        self._kernel = type(controller).kernel if self._compiled else None
        self._s, self._r, self._u = np.zeros(12), np.zeros(12), np.zeros(4)
        self._last_time: float | None = None
        self.reset()

    def reset(self) -> None:
        self.controller.reset()
        self._last_time = None

    def __call__(self, step: Any) -> np.ndarray:
        """The command (U1..U4) for a ``dm_env.TimeStep`` (or its observation mapping)."""
        if isinstance(step, dm_env.TimeStep) and step.first():
            self.reset()
        obs = _observation_of(step)
        s, r = self._s, self._r
        s[0:3], s[3:6], s[6:9], s[9:12] = obs["position"], obs["euler"], obs["velocity"], obs["euler_rates"]
        r[:] = obs["reference"]
        t = float(obs["time"][0])
        self._check_period(t)
        if self._compiled:
            self._kernel(self.controller.mem, self.controller.par, s, r, self._u)
            return self._u.copy()
        u = self.controller.update(t, _new_tuple(State, s.tolist()), _new_tuple(Reference, r.tolist()))
        return np.array(u, dtype=np.float64)

    def _check_period(self, t: float) -> None:
        """The controller was built for ``control_dt``: refuse an environment stepping at another."""
        last, self._last_time = self._last_time, t
        if last is not None and abs((t - last) - self.control_dt) > 1e-9 * max(1.0, self.control_dt):
            raise ConfigError(f"policy {self.name!r} was built for control_dt = {self.control_dt:g} s, but the environment steps "
                              f"{t - last:g} s; build it with quadctl.env.policy(name, env=env)")  # fmt: skip

    def signals(self) -> np.ndarray:
        """The controller's signals (``signal_spec``) after the last call."""
        ctrl = self.controller
        if self._compiled:
            return ctrl.mem[ctrl.signal_start : ctrl.signal_start + len(self.signal_spec)].copy()
        values = ctrl.signals()
        if len(values) != len(self.signal_spec):
            raise ConfigError(f"controller {self.name}: signals() returned {len(values)} values for {len(self.signal_spec)} declared signals")
        return np.array(values, dtype=np.float64)


class RandomPolicy:
    """Uniform actions in the action spec's bounds, from ``numpy.random.default_rng(seed)``; the
    stream restarts on every FIRST step, so every episode is the same."""

    signal_spec: tuple[Signal, ...] = ()

    def __init__(self, lower: np.ndarray, upper: np.ndarray, *, seed: int = 0, name: str = "random") -> None:
        self.lower, self.upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
        self.seed, self.name = int(seed), name
        self.reset()

    def reset(self) -> None:
        self._rng = np.random.default_rng(self.seed)

    def __call__(self, step: Any) -> np.ndarray:
        if isinstance(step, dm_env.TimeStep) and step.first():
            self.reset()
        return self._rng.uniform(self.lower, self.upper)

    def signals(self) -> np.ndarray:
        return np.zeros(0)


class VectorPolicy:
    """One policy per sub-environment of a vector environment (:mod:`quadctl.env.vector`):
    ``policy(observations) -> actions``, row i of the (N, 4) actions from row i of the (N, size)
    observations through policy i (its named observation, :meth:`TrackingTask.unflatten`). Policy i
    is reset where its row's time is 0 (t_k = 0 only at an episode's start: a reset or an autoreset);
    with ``normalize_actions`` its command is mapped into [-1, 1] (``action_of``)."""

    def __init__(self, policies: list[Any], env: Any) -> None:
        self.policies = list(policies)
        require(len(self.policies) == env.num_envs, "policies", f"one per sub-environment, {env.num_envs}", len(self.policies))
        self.name = getattr(self.policies[0], "name", type(self.policies[0]).__name__)
        self._task = env.task
        self._action_of = env.action_of
        self._time = self._task.observation_slices["time"][0].start
        self._size = self._task.observation_size
        self._out = np.zeros((len(self.policies), 4))

    def reset(self) -> None:
        for p in self.policies:
            p.reset()

    def __call__(self, observations: Any) -> np.ndarray:
        obs = np.asarray(observations, dtype=np.float64)
        require(obs.shape == (len(self.policies), self._size), "observations", f"shape ({len(self.policies)}, {self._size})", obs.shape)
        out, unflatten, t = self._out, self._task.unflatten, self._time
        for i, p in enumerate(self.policies):
            if obs[i, t] == 0.0:
                p.reset()
            out[i] = p(unflatten(obs[i]))
        return self._action_of(out)


def vector_policy(name: str | Controller, env: Any, **options: Any) -> VectorPolicy:
    """The registered controller ``name`` as a batched policy of the vector environment ``env``: one
    :func:`policy` per sub-environment (each with its own memory), built as :func:`policy` builds it
    for a single environment of the same options (``gains``, ``set_gains``, ``params``)."""
    require(getattr(env, "level", "wrench") == "wrench", "action", "wrench (a controller commands U1..U4)", getattr(env, "level", None))
    if isinstance(name, Controller):
        raise ConfigError("vector_policy builds one controller per sub-environment: give the controller's name")
    return VectorPolicy([policy(name, env=env, **options) for _ in range(env.num_envs)], env)


def policy(
    name: str | Controller,
    *,
    env: Any = None,
    control_dt: float | None = None,
    params: VehicleParams | None = None,
    gains: Any = None,
    set_gains: Mapping[str, Any] | None = None,
) -> ControllerPolicy:
    """The registered controller ``name`` as a policy, built as :func:`quadctl.runner.fly` builds it:
    on the nominal vehicle (``params``), for the control period of ``env`` (or ``control_dt``; default
    the paper's 0.009 s), with ``gains`` (or its defaults) and ``set_gains`` (field paths to values)."""
    if env is not None:
        dt_env = float(env.control_timestep())
        if control_dt is not None:
            require(abs(float(control_dt) - dt_env) <= 1e-12 * dt_env, "control_dt", f"the environment's {dt_env:g} s", control_dt)
        control_dt = dt_env
    control_dt = PAPER_TIMESTEP if control_dt is None else float(control_dt)
    require(math.isfinite(control_dt) and control_dt > 0.0, "control_dt", "> 0 s", control_dt)
    if isinstance(name, Controller):
        if gains is not None or set_gains:
            raise ConfigError("gains and set_gains apply to a controller given by name; this one was built already")
        return ControllerPolicy(name, control_dt=control_dt, gains=getattr(name, "gains", None))
    nominal = params if params is not None else (getattr(env, "nominal", None) or nominal_params())
    flown_gains = vehicle_gains(name, nominal.name, gains, set_gains)  # the vehicle's shipped gains, as quadctl fly takes them
    ctrl = make_controller(name, params=nominal, dt=control_dt, gains=flown_gains)
    return ControllerPolicy(ctrl, control_dt=control_dt, gains=flown_gains)


def random_policy(env: Any, *, seed: int = 0) -> RandomPolicy:
    """Uniform random actions inside ``env.action_spec()`` (eq. (76)), seeded."""
    spec = env.action_spec()
    return RandomPolicy(spec.minimum, spec.maximum, seed=seed)


def record_episode(env: Any, policy: Callable[[Any], Any], *, name: str | None = None) -> FlightResult:
    """Fly one episode of ``env`` (from :func:`quadctl.env.load`) with ``policy`` and return it as the
    :class:`FlightResult` a flight returns: the environment's flight's own result
    (:meth:`quadctl.runner.Flight.result`: sample k holds the state at t_k, the command flown over the
    step, the inputs applied, the disturbance at t_k; the spec, the draws and the law in ``info``) with
    the policy's ``signals()``, and, at a command level other than the wrench (``load(...,
    action="rates")``), the policy's actions as the signals ``action_<name>`` beside the wrench they
    were completed into. A diverged episode keeps the samples before its failure, as a flight does; a
    NaN action ends it with the flight's ``command U<i> is NaN`` failure."""
    from quadctl.env.levels import ACTION_CHANNELS
    from quadctl.env.task import TrackingTask

    task, flight = env.task, getattr(env.physics, "flight", None)
    if not isinstance(task, TrackingTask) or flight is None:
        raise ConfigError(f"record_episode needs an environment from quadctl.env.load, got a task {type(task).__name__}")
    level = getattr(task, "level", "wrench")
    own = tuple(getattr(policy, "signal_spec", ()) or ())
    signals_of = getattr(policy, "signals", None) if own else None
    actions = tuple(Signal(f"action_{c}", None, None, unit) for c, unit in zip(*ACTION_CHANNELS[level])) if level != "wrench" else ()
    spec, n = own + actions, task.steps
    signals = np.zeros((n, len(spec)))
    began, cpu_began = wallclock.perf_counter(), wallclock.process_time()
    step = env.reset()
    k, total = 0, 0.0
    if task.failure is None:
        while True:
            action = np.asarray(policy(step), dtype=np.float64)
            if signals_of is not None:
                signals[k, : len(own)] = signals_of()
            if actions:
                signals[k, len(own) :] = action
            try:
                step = env.step(action)
            except CommandError:  # a NaN action: the flight's failure, this sample dropped
                break
            total += float(step.reward)
            k += 1
            if step.last():
                break
    wall, cpu = wallclock.perf_counter() - began, wallclock.process_time() - cpu_began
    label = str(name or getattr(policy, "name", None) or type(policy).__name__)
    gains = getattr(policy, "gains", None)
    flown = flight.result(controller=label, gains=gains if dataclasses.is_dataclass(gains) else None)
    m = len(flown.time)
    info = {
        **flown.info,
        "loop": {"compiled": False, "whole_flight": False, "python_parts": ["policy: flown through quadctl.env (dm_control Environment)"]},
        "wall_s": wall,
        "cpu_s": cpu,
        "env": {"policy": label, "action": level, "return": total, "steps": m, "reward": dataclasses.asdict(task.reward), "preview": list(task.preview)},
    }
    return dataclasses.replace(flown, signals=signals[:m].copy(), signal_spec=spec, info=info)


__all__ = ["policy", "vector_policy", "random_policy", "record_episode", "ControllerPolicy", "RandomPolicy", "VectorPolicy"]
