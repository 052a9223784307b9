"""The tracking task of a scenario as a ``dm_control.rl.control.Task``, and :func:`load`.

An episode of this task is a flight of ``quadctl fly``, step for step, because it is one:
:func:`load` builds the :class:`quadctl.runner.Flight` of its spec, and the environment's physics is
that flight's (:meth:`quadctl.env.physics.QuadrotorPhysics.of_flight`, the plant's own ``MjData``):

* the vehicle, start pose, reference table and disturbance table (the environment stages, wind and
  pushes, included) are the flight's;
* ``before_step`` hands the action (U1..U4) to the physics, and ``Physics.step`` flies the flight's
  control step with it (:meth:`quadctl.runner.Flight.step`, the flight loop's own compiled
  statements): the clamp to the actuators' limits (eq. (76)), each physics step's disturbance row
  written as the ``plant`` writes it ("mujoco": ``xfrc_applied``, the world torque at the attitude of
  that moment; "mujoco-generalized": ``qfrc_applied``; "analytic": eq. (6)'s own plant, the MuJoCo
  model only carrying its state, :class:`quadctl.env.physics.Eq6Physics`), MuJoCo's reset check;
* the same end: the scenario's end (n = ceil(T / control_dt) control steps; a truncation, discount
  1), or divergence with the flight's limits and ``divergence_code`` (a termination, discount 0):
  the state not finite, |x - x_d| + |y - y_d| + |z - z_d| > ``max_position_error``, |phi| or |theta|
  > ``max_tilt``, MuJoCo resetting itself, or a NaN action (which also raises the flight's
  :class:`~quadctl.errors.CommandError`). :attr:`TrackingTask.failure` then holds the same failure
  dict as ``FlightResult.failure``.

Observations (an ``OrderedDict`` of float64 arrays, :data:`OBSERVATIONS`), at t_k:
``position_error`` p - p_d and ``velocity_error`` v - v_d (e of eq. (16) and its rate, world, m and
m/s), ``yaw_error`` psi - psi_d wrapped to [-pi, pi), ``position``, ``quaternion`` (w, x, y, z),
``euler`` (phi, theta, psi, ZYX), ``velocity`` (world), ``body_rates`` (p, q, r), ``euler_rates``
(inverse of eq. (2)), ``applied`` (U1..U4 the actuators applied over the last step, zeros at the
start), ``reference`` (the 12 fields of :class:`quadctl.state.Reference` at t_k), ``reference_preview``
(one row per preview time tau: x_d - x, y_d - y, z_d - z, psi_d - psi (wrapped) at t_k + tau, on the
control grid) and ``time`` (t_k = k control_dt, the flight's grid, not the accumulated ``data.time``).
``position``, ``euler``, ``velocity`` and ``euler_rates`` are exactly the measured
:class:`quadctl.state.State` of a flight (the same compiled ``mujoco_measure``).

Reward (:class:`Reward`), in [0, 1], after each step, from the state reached and the inputs applied:
``tracking * (1 - input_weight * p_u - input_rate_weight * p_du)`` where ``tracking`` is
``dm_control.utils.rewards.tolerance(|p - p_d|, bounds=(0, position_bound), margin=position_margin,
sigmoid="gaussian", value_at_margin=value_at_margin)``, ``p_u`` = mean over U2..U4 of (U_i /
U_i,max)^2 (the torques of eq. (81)'s IAU, each normalised by its eq. (76) limit) and ``p_du`` = mean
over U2..U4 of ((U_i(k) - U_i(k-1)) / (2 U_i,max))^2 (the steps of eq. (81)'s IADU). The step kernel
evaluates that formula; :meth:`Reward.evaluate` is the same reward through ``rewards.tolerance``
itself, and tests/env/test_env.py checks the two agree at every step of a flight.
"""

from __future__ import annotations

import collections
import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import specs
from quadctl.njit import njit

from quadctl.errors import ConfigError, UnknownNameError, require
from quadctl.env.physics import Eq6Physics, QuadrotorPhysics
from quadctl.frames import body_rates_from_euler_rates, euler_to_quat
from quadctl.flight.record import divergence_code, failure_dict, failure_of
from quadctl.plant.mujoco_plant import mujoco_measure
from quadctl.spec import FlightSpec
from quadctl.scenarios import Scenario
from quadctl.stages.base import EnvironmentStage

#: Plants an environment flies: name -> how disturbances reach MuJoCo (QuadrotorPhysics.wrench).
PLANTS = {"mujoco": "xfrc", "mujoco-generalized": "generalized", "analytic": "eq6"}

#: Default preview times of ``reference_preview``, s after t_k (each rounded to the control grid).
PREVIEW = (0.1, 0.25, 0.5, 1.0)


@dataclasses.dataclass(frozen=True)
class Reward:
    """The reward's constants (see the module doc for the formula)."""

    position_bound: float = 0.02  # m: tracking = 1 within this distance of the reference
    position_margin: float = 1.0  # m: beyond the bound, tracking falls to value_at_margin at this distance
    value_at_margin: float = 0.1
    input_weight: float = 0.1  # weight of p_u (torques, eq. (81) IAU)
    input_rate_weight: float = 0.1  # weight of p_du (torque steps, eq. (81) IADU)

    def __post_init__(self) -> None:
        require(math.isfinite(self.position_bound) and self.position_bound >= 0.0, "position_bound", ">= 0 m and finite", self.position_bound)
        require(math.isfinite(self.position_margin) and self.position_margin > 0.0, "position_margin", "> 0 m and finite", self.position_margin)
        require(0.0 < self.value_at_margin < 1.0, "value_at_margin", "in (0, 1)", self.value_at_margin)
        for name in ("input_weight", "input_rate_weight"):
            value = getattr(self, name)
            require(math.isfinite(value) and value >= 0.0, name, ">= 0 and finite", value)
        require(self.input_weight + self.input_rate_weight <= 1.0, "input_weight + input_rate_weight", "<= 1 (the reward stays in [0, 1])",
                self.input_weight + self.input_rate_weight)  # fmt: skip

    @property
    def gaussian_scale(self) -> float:
        """sqrt(-2 ln value_at_margin): the gaussian sigmoid's scale, as ``rewards._sigmoids`` computes it."""
        return float(np.sqrt(-2 * np.log(self.value_at_margin)))

    def evaluate(self, position_error: Sequence[float], applied: Sequence[float], previous: Sequence[float], upper: Sequence[float]) -> float:
        """The reward through ``dm_control.utils.rewards.tolerance`` itself (the definition; the step
        kernel computes the same numbers)."""
        ex, ey, ez = (float(v) for v in position_error)
        distance = math.sqrt(ex * ex + ey * ey + ez * ez)
        tracking = rewards.tolerance(distance, bounds=(0.0, self.position_bound), margin=self.position_margin, sigmoid="gaussian",
                                     value_at_margin=self.value_at_margin)  # fmt: skip
        p_u = sum((float(applied[i]) / float(upper[i])) ** 2 for i in (1, 2, 3)) / 3.0
        p_du = sum(((float(applied[i]) - float(previous[i])) / (2.0 * float(upper[i]))) ** 2 for i in (1, 2, 3)) / 3.0
        return tracking * (1.0 - self.input_weight * p_u - self.input_rate_weight * p_du)


def _observation_layout(preview_rows: int) -> tuple[tuple[str, tuple[int, ...]], ...]:
    return (
        ("position_error", (3,)), ("velocity_error", (3,)), ("yaw_error", (1,)),
        ("position", (3,)), ("quaternion", (4,)), ("euler", (3,)), ("velocity", (3,)),
        ("body_rates", (3,)), ("euler_rates", (3,)), ("applied", (4,)),
        ("reference", (12,)), ("reference_preview", (preview_rows, 4)), ("time", (1,)),
    )  # fmt: skip


#: The observation names, in order (``reference_preview`` has one row per preview time).
OBSERVATIONS = tuple(name for name, _ in _observation_layout(1))

# The kernel's constants (float64 array ``cfg``).
_DT, _BOUND, _MARGIN, _SCALE, _WU, _WDU, _MAX_ERR, _MAX_TILT, _N = range(9)
_STARTS = (0, 3, 6, 7, 10, 14, 17, 20, 23, 26, 30, 42)  # where each observation starts in the flat array (get_observation)
_PREVIEW_AT = 42  # obs[42:] = preview rows, then time


@njit(cache=True, nogil=True)
def _wrap(a):
    return (a + math.pi) % (2.0 * math.pi) - math.pi  # quadctl.frames.wrap_angle


@njit(cache=True, nogil=True)
def observe(pose, twist, force, refs, k, ahead, w, obs):
    """One step's read-out on a MuJoCo vehicle: the measured State (``mujoco_measure``, as a flight)
    and :func:`observe_state` of it, with the free joint's quaternion and body rates."""
    return observe_into(pose, twist, force, refs, k, ahead, w, obs, np.empty(12))


@njit(cache=True, nogil=True)
def observe_into(pose, twist, force, refs, k, ahead, w, obs, s):
    """:func:`observe` with the measured State written into ``s`` (no allocation: the vector kernel)."""
    mujoco_measure(pose, twist, s)
    return observe_state(s, pose[3], pose[4], pose[5], pose[6], twist[3], twist[4], twist[5], force, refs, k, ahead, w, obs)


@njit(cache=True, nogil=True)
def observe_eq6(x, u, refs, k, ahead, w, obs):
    """One step's read-out on eq. (6): the state is the measured State (a flight's ``_eq6_measure``),
    its quaternion and body rates through eq. (2); the applied inputs are the clamped command."""
    qw, qx, qy, qz = euler_to_quat(x[3], x[4], x[5])
    p, q, r = body_rates_from_euler_rates(x[3], x[4], x[9], x[10], x[11])
    return observe_state(x, qw, qx, qy, qz, p, q, r, u, refs, k, ahead, w, obs)  # read only


@njit(cache=True, nogil=True)
def observe_state(s, qw, qx, qy, qz, p, q, r, force, refs, k, ahead, w, obs):
    """The observation of measured state ``s`` into ``obs`` (layout of :data:`OBSERVATIONS`), the
    reward (module doc) and the flight's divergence code of the state against the reference at t_k
    (0 at the scenario's end, where a flight checks nothing). ``w``: the actuators' upper limits (4),
    the inputs applied one step before (4, updated to these), the constants (``cfg``)."""
    upper, prev, cfg = w[0:4], w[4:8], w[8:]
    r_k = refs[k]
    obs[0], obs[1], obs[2] = s[0] - r_k[0], s[1] - r_k[1], s[2] - r_k[2]
    obs[3], obs[4], obs[5] = s[6] - r_k[3], s[7] - r_k[4], s[8] - r_k[5]
    obs[6] = _wrap(s[5] - r_k[9])
    for i in range(3):
        obs[7 + i] = s[i]  # position
        obs[14 + i] = s[3 + i]  # euler
        obs[17 + i] = s[6 + i]  # velocity
        obs[23 + i] = s[9 + i]  # euler rates
    obs[10], obs[11], obs[12], obs[13] = qw, qx, qy, qz  # quaternion
    obs[20], obs[21], obs[22] = p, q, r  # body rates
    for i in range(4):
        obs[26 + i] = force[i]  # applied
    for i in range(12):
        obs[30 + i] = r_k[i]
    j = _PREVIEW_AT
    for i in range(ahead.shape[0]):
        rp = refs[k + ahead[i]]
        obs[j], obs[j + 1], obs[j + 2], obs[j + 3] = rp[0] - s[0], rp[1] - s[1], rp[2] - s[2], _wrap(rp[9] - s[5])
        j += 4
    obs[j] = k * cfg[_DT]
    # reward: rewards.tolerance(distance, bounds=(0, b), margin, "gaussian") * (1 - w_u p_u - w_du p_du)
    distance = math.sqrt(obs[0] * obs[0] + obs[1] * obs[1] + obs[2] * obs[2])
    if distance <= cfg[_BOUND]:
        tracking = 1.0
    else:
        scaled = (distance - cfg[_BOUND]) / cfg[_MARGIN] * cfg[_SCALE]
        tracking = math.exp(-0.5 * (scaled * scaled))
    p_u, p_du = 0.0, 0.0
    for i in range(1, 4):
        a = force[i] / upper[i]
        p_u += a * a
        b = (force[i] - prev[i]) / (2.0 * upper[i])
        p_du += b * b
    reward = tracking * (1.0 - cfg[_WU] * (p_u / 3.0) - cfg[_WDU] * (p_du / 3.0))
    for i in range(4):
        prev[i] = force[i]
    code = 0
    if k < cfg[_N]:
        code = divergence_code(s, r_k, cfg[_MAX_ERR], cfg[_MAX_TILT])
    return code, reward


@njit(cache=True, nogil=True)
def normalized_action(action, mid, half, out):
    """A normalised action in [-1, 1] (clipped to it) mapped affinely onto the limits: mid + half a."""
    for i in range(4):
        a = action[i]
        out[i] = mid[i] + half[i] * (-1.0 if a < -1.0 else (1.0 if a > 1.0 else a))


class TrackingTask(control.Task):
    """Track one scenario's reference under its disturbances (module doc: observations, reward, end)."""

    def __init__(self, flight: Any, *, preview: Sequence[float] = PREVIEW, reward: Reward = Reward()) -> None:
        """The task of ``flight`` (a :class:`quadctl.runner.Flight`, which :func:`load` builds from its
        spec): its scenario, timing, start and limits, its tables (the references, then the preview
        past their end; the disturbances, the world's stages included), flown by its physics
        (:meth:`QuadrotorPhysics.of_flight`). ``preview``: s ahead in ``reference_preview``."""
        preview = tuple(float(v) for v in preview)
        require(len(preview) >= 1 and all(math.isfinite(v) and v > 0.0 for v in preview), "preview", "one or more times > 0 s", preview)
        if not isinstance(reward, Reward):
            raise ConfigError(f"reward must be a quadctl.env.Reward, got {reward!r}")
        super().__init__()
        spec, timing = flight.spec, flight.timing
        scen, control_dt, n = timing.scenario, timing.control_dt, flight.steps
        self.scenario = scen
        self.start = spec.start
        self.control_dt, self.physics_dt, self.substeps = float(control_dt), float(timing.physics_dt), timing.substeps
        self.disturbance_scale, self.disturbance_time_shift = float(spec.disturbance_scale), float(spec.disturbance_time_shift)
        self.start_offset = spec.start_offset
        self.limits = limits = spec.limits
        self.reward = reward
        self.preview = preview
        self.plant = spec.plant
        self.stages = [stage.describe() for stage, _, _ in flight.prepared["environment"]]  # the world's and the spec's
        self.steps = n
        self.time = flight.t_control
        self.ahead = np.array([max(1, round(tau / control_dt)) for tau in preview], dtype=np.int64)
        extra = np.arange(n, n + 1 + int(self.ahead.max())) * control_dt  # t_n and the preview past the end
        self.references = np.ascontiguousarray(np.concatenate([flight.references, scen.reference(extra)]))
        self.disturbances = flight.disturbances
        self.pose = flight.start_pose

        self._layout = _observation_layout(len(preview))
        sizes = [int(np.prod(shape)) for _, shape in self._layout]
        bounds = np.cumsum([0, *sizes])
        self.observation_size = int(bounds[-1])
        self._slices = [(name, slice(int(a), int(b)), shape) for (name, shape), a, b in zip(self._layout, bounds[:-1], bounds[1:])]
        self._preview_slice = next(sl for name, sl, _ in self._slices if name == "reference_preview")
        self._preview_shape = (len(preview), 4)
        self._time_slice = next(sl for name, sl, _ in self._slices if name == "time")
        if [(name, sl.start, sl.stop) for name, sl, _ in self._slices[:11]] != list(zip(OBSERVATIONS[:11], _STARTS[:11], _STARTS[1:12])):
            raise AssertionError("observation layout and get_observation disagree")  # a developer's error, caught at construction
        cfg = np.zeros(9)
        cfg[[_DT, _BOUND, _MARGIN, _SCALE, _WU, _WDU, _MAX_ERR, _MAX_TILT, _N]] = (
            control_dt, reward.position_bound, reward.position_margin, reward.gaussian_scale, reward.input_weight,
            reward.input_rate_weight, limits.max_position_error, limits.max_tilt, n)  # fmt: skip
        self._work = np.concatenate([np.zeros(8), cfg])  # upper limits (set per physics), previous inputs, constants
        self._prev = self._work[4:8]
        self._obs = np.zeros(self.observation_size)
        self._k = 0
        self._code = 0
        self._reward = 0.0
        self.failure: dict | None = None

    # --- dm_control's Task --------------------------------------------------------------------------
    def initialize_episode(self, physics: QuadrotorPhysics) -> None:
        self._require_physics(physics)
        self._work[0:4] = physics._upper
        physics.begin()  # the flight's start: its pose, its stages, its tables
        self._k = 0
        self._prev[:] = 0.0
        self.failure = None
        self._observe(physics)
        if self._code:  # diverged at the start: a flight would keep no sample; the first step ends the episode
            self.failure = failure_dict(failure_of(self._code, 0.0, 0.0, self.limits.max_position_error, self.limits.max_tilt))

    def before_step(self, action, physics: QuadrotorPhysics) -> None:  # noqa: ANN001 - dm_control's signature
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (4,):
            raise ConfigError(f"action must be 4 values (U1, U2, U3, U4), got shape {a.shape}")
        physics.hold(a)

    def after_step(self, physics: QuadrotorPhysics) -> None:
        self._k += 1
        self._observe(physics)

    def _observe(self, physics: QuadrotorPhysics) -> None:
        self._obs = np.empty(self.observation_size)  # a new array each step: observations are never overwritten
        if physics.wrench == "eq6":
            self._code, self._reward = observe_eq6(physics._state, physics._force, self.references, self._k, self.ahead, self._work, self._obs)
        else:
            self._code, self._reward = observe(physics._pose, physics._twist, physics._force, self.references, self._k, self.ahead, self._work,
                                               self._obs)  # fmt: skip

    def get_observation(self, physics: QuadrotorPhysics) -> collections.OrderedDict:
        o = self._obs  # the layout of _observation_layout, written out: the step's largest Python cost
        out = collections.OrderedDict()
        out["position_error"] = o[0:3]
        out["velocity_error"] = o[3:6]
        out["yaw_error"] = o[6:7]
        out["position"] = o[7:10]
        out["quaternion"] = o[10:14]
        out["euler"] = o[14:17]
        out["velocity"] = o[17:20]
        out["body_rates"] = o[20:23]
        out["euler_rates"] = o[23:26]
        out["applied"] = o[26:30]
        out["reference"] = o[30:42]
        out["reference_preview"] = o[self._preview_slice].reshape(self._preview_shape)
        out["time"] = o[self._time_slice]
        return out

    def get_reward(self, physics: QuadrotorPhysics) -> float:
        return self._reward

    def get_termination(self, physics: QuadrotorPhysics) -> float | None:
        if self.failure is not None:
            return 0.0
        if physics.failure is not None:
            self.failure = failure_dict(physics.failure)
            return 0.0
        if self._k >= self.steps:
            return 1.0
        if self._code:
            self.failure = failure_dict(failure_of(self._code, self._k * self.control_dt, physics.physics_steps * self.physics_dt,
                                                   self.limits.max_position_error, self.limits.max_tilt))  # fmt: skip
            return 0.0
        return None

    def action_spec(self, physics: QuadrotorPhysics) -> specs.BoundedArray:
        """U1..U4 within the actuators' ctrlrange, eq. (76) (thrust N, torques N m)."""
        lower, upper = physics.limits
        return specs.BoundedArray((4,), np.float64, lower, upper, name="U1,U2,U3,U4")

    def observation_spec(self, physics: QuadrotorPhysics) -> collections.OrderedDict:
        return collections.OrderedDict((name, specs.Array(shape, np.float64, name=name)) for name, shape in self._layout)

    # --- read-outs for policies and recorders -----------------------------------------------------
    @property
    def step_index(self) -> int:
        """k: control steps taken since the reset (the observation is of t_k = k control_dt)."""
        return self._k

    @property
    def flat_observation(self) -> np.ndarray:
        """The last observation as one float64 array (the order of :data:`OBSERVATIONS`, preview row by row)."""
        return self._obs

    @property
    def observation_slices(self) -> dict[str, tuple[slice, tuple[int, ...]]]:
        """Name -> (slice of the flat observation, shape)."""
        return {name: (sl, shape) for name, sl, shape in self._slices}

    def unflatten(self, flat: np.ndarray) -> collections.OrderedDict:
        """The named observation of a flat one (views into ``flat``)."""
        flat = np.asarray(flat, dtype=np.float64)
        require(flat.shape == (self.observation_size,), "observation", f"a flat array of {self.observation_size} values", flat.shape)
        return collections.OrderedDict((name, flat[sl].reshape(shape)) for name, sl, shape in self._slices)

    def _require_physics(self, physics: object) -> None:
        if not isinstance(physics, QuadrotorPhysics) or physics.flight is None:
            raise ConfigError(f"TrackingTask needs the physics of its flight (QuadrotorPhysics.of_flight), got {type(physics).__name__}")


def load(
    scenario: str | Scenario | FlightSpec = "2",
    *,
    preview: Sequence[float] = PREVIEW,
    reward: Reward = Reward(),
    flat_observation: bool = False,
    legacy_step: bool = False,
    **flight: Any,
) -> TrackingEnvironment:
    """The dm_control environment of one flight: what ``quadctl fly`` flies with the same spec.

    ``load(spec)`` takes a :class:`~quadctl.spec.FlightSpec`; ``load(scenario, **flight)`` builds one
    from the same keywords as :func:`quadctl.fly` (``seed``, ``vehicle``, ``physics_dt``, ...), every
    bound checked by the spec before anything is built. The policy takes the controller's slot, so the
    spec's controller, gains, sensor and actuator stages do not apply (refused if given); ``plant`` is
    "mujoco" (disturbances through ``xfrc_applied``), "mujoco-generalized" (``qfrc_applied``) or
    "analytic" (eq. (6) with RK4, :class:`~quadctl.env.physics.Eq6Physics`);
    ``stages``: environment stages only, wind and pushes (a push by event too, acting in every step as
    in a flight), added to the disturbances after the scenario's own ``world`` as a flight adds them. Beside the spec: ``preview`` (s ahead in
    ``reference_preview``) and ``reward`` (:class:`Reward`); ``flat_observation`` and ``legacy_step``
    are dm_control's ``Environment`` options. ``legacy_step`` (dm_control's default True) adds an
    ``mj_step1`` after each step, which brings MuJoCo's derived position and velocity fields (``xpos``,
    ``xmat``, ...) up to the new state; every read-out here comes from ``qpos``, ``qvel`` and
    ``actuator_force``, which ``mj_step`` leaves current, and the trajectory is the same either way
    (tests/env/test_env.py), so it is off by default: it would cost 2 us a step. The viewer turns it on.
    """
    if isinstance(scenario, FlightSpec):
        if flight:
            raise ConfigError(f"load(spec) takes the spec alone, got also {', '.join(sorted(flight))}: change a field with spec.replace(...)")
        spec = scenario
    else:
        spec = FlightSpec(scenario=scenario, **flight)
    return environment(spec, preview=preview, reward=reward, flat_observation=flat_observation, legacy_step=legacy_step)


def environment(spec: FlightSpec, *, preview: Sequence[float] = PREVIEW, reward: Reward = Reward(), flat_observation: bool = False,
                legacy_step: bool = False) -> TrackingEnvironment:  # fmt: skip
    """The dm_control environment of ``spec`` (see :func:`load`)."""
    if spec.plant not in PLANTS:  # the environment flies the MuJoCo plants and eq. (6)
        raise UnknownNameError("plant", spec.plant, tuple(PLANTS))
    unused = [name for name, value in (("gains", spec.gains), ("set_gains", spec.set_gains), ("faults", spec.faults), ("python_loop", spec.python_loop),
                                       ("record_signals", spec.record_signals)) if value]  # fmt: skip
    if spec.record_every != 1:
        unused.append("record_every")
    if spec.sensor_noise.any:
        unused.append("sensor_noise")
    if unused:
        raise ConfigError(
            f"quadctl.env flies a policy in the controller's slot: {', '.join(unused)} do not apply (what a policy sees and commands is the policy's own)"
        )
    scen = spec.timing.scenario
    physics_dt, control_dt, seed = spec.physics_dt, spec.timing.control_dt, spec.seed
    world = tuple(getattr(scen, "world", ()))  # the scenario's own world joins first, as in fly
    for stage in world:
        if not isinstance(stage, EnvironmentStage):
            raise ConfigError(f"scenario {scen.name!r} carries the {getattr(stage, 'kind', '?')} stage {stage!r}; quadctl.env flies environment "
                              "stages only (wind, pushes): what a policy sees and commands is the policy's own")  # fmt: skip
    for stage in spec.stages:
        if not isinstance(stage, EnvironmentStage):
            raise ConfigError(f"stages of quadctl.env must be environment stages (wind, pushes; quadctl.stages), got {stage!r}: "
                              "what a policy sees and commands is the policy's own")  # fmt: skip
    from quadctl.plant.mujoco_plant import pictured
    from quadctl.runner import Flight

    with pictured():  # the plant's model keeps its textures: a viewer draws this physics
        flight = Flight(spec)
    physics = Eq6Physics.of_flight(flight) if spec.plant == "analytic" else QuadrotorPhysics.of_flight(flight)
    vehicle, nominal = flight.vehicle, flight.nominal
    task = TrackingTask(flight, preview=preview, reward=reward)
    options = {"seed": int(seed), "plant": spec.plant, "vehicle": spec.vehicle, "start": spec.start, "inertia_variation": spec.inertia_variation,
               "mass_variation": spec.mass_variation, "disturbance_scale": spec.disturbance_scale, "disturbance_time_shift": spec.disturbance_time_shift,
               "start_offset": list(spec.start_offset), "physics_dt": physics_dt, "control_dt": control_dt}  # fmt: skip
    env = TrackingEnvironment(physics, task, vehicle=vehicle, nominal=nominal, options=options, flat_observation=flat_observation,
                              legacy_step=legacy_step)  # fmt: skip
    env.spec = spec
    return env


class TrackingEnvironment(control.Environment):
    """dm_control's ``Environment`` of a :class:`TrackingTask`, knowing the vehicle it flies
    (``vehicle``, ``nominal``) and the arguments it was loaded with (``options``, for records)."""

    def __init__(self, physics: QuadrotorPhysics, task: TrackingTask, *, vehicle, nominal, options: dict, **kwargs) -> None:  # noqa: ANN001
        super().__init__(physics, task, control_timestep=task.control_dt, **kwargs)
        self.vehicle, self.nominal, self.options = vehicle, nominal, dict(options)


__all__ = [
    "load",
    "TrackingEnvironment",
    "TrackingTask",
    "Reward",
    "OBSERVATIONS",
    "PREVIEW",
    "observe",
    "observe_eq6",
    "observe_state",
]
