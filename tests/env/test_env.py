"""quadctl.env against the ecosystem's own checkers, and against quadctl fly.

* dm_env's ``EnvironmentTestMixin`` on the dm_control environment (an episode to its time limit, one
  to divergence), Gymnasium's ``check_env`` on the adapter and ``AsyncVectorEnv`` running it;
* seeded determinism: the same seed gives the same reset, vehicle and episode, bit for bit;
* every registered controller flown as a policy through the environment gives ``fly``'s flight bit
  for bit (states, references, commands, applied inputs, disturbances, signals, status, failure, and
  so every metric), over timings, starts, vehicles, disturbance options, divergence and NaN commands;
* the reward computed in the step kernel equals the one through ``dm_control.utils.rewards.tolerance``
  to 1 ulp at every step of a flight;
* the viewer under Xvfb: a screenshot that is not blank; with xdotool, space runs and pauses it and
  backspace resets it (each skipped, with the reason, where Xvfb or xdotool is missing).
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import subprocess
import sys
import time
import warnings

import dm_env
import gymnasium
import numpy as np
import pytest
from absl.testing import absltest
from dm_control.rl import control
from dm_control.utils import rewards
from dm_env import test_utils

import quadctl.env as qe
import quadctl.env.gym  # noqa: F401 - qe.gym, whichever test imports it first
from quadctl.cli import main as cli_main
from quadctl.controllers import controller_names
from quadctl.controllers.pid import Pid, PidGains
from quadctl.errors import CommandError, ConfigError, UnknownNameError
from quadctl.frames import euler_rates_from_body_rates, quat_to_euler, quat_to_matrix, wrap_angle
from quadctl.plant.mujoco_plant import MujocoPlant
from quadctl.runner import DivergenceLimits, fly, nominal_params, vehicle_for_flight
from quadctl.scenarios import get_scenario
from quadctl.stages import Push

SHORT = dataclasses.replace(get_scenario("2"), duration=3.0, transient=0.5)  # scenario 2's first 3 s (334 steps)
TINY = dataclasses.replace(get_scenario("1"), duration=0.5, transient=0.1)  # 56 steps
ARRAYS = ("time", "states", "references", "commands", "applied", "disturbances", "signals")


def assert_same_flight(episode, flight):
    """Bit for bit: every array, the status and the failure; then the metrics are equal too."""
    for name in ARRAYS:
        a, b = getattr(episode, name), getattr(flight, name)
        assert a.shape == b.shape, name
        np.testing.assert_array_equal(a, b, err_msg=name, strict=True)
    assert (episode.status, episode.failure) == (flight.status, flight.failure)
    assert episode.signal_spec == flight.signal_spec
    if len(flight):
        m1, m2 = episode.metrics(), flight.metrics()
        for field in ("esi", "iau", "iadu"):
            a, b = getattr(m1, field), getattr(m2, field)
            assert list(a) == list(b)
            np.testing.assert_array_equal(list(a.values()), list(b.values()), err_msg=field)  # NaN (n/a) equal to NaN


def fly_both(controller, scenario=SHORT, **kwargs):
    env = qe.load(scenario, **kwargs)
    episode = qe.record_episode(env, qe.policy(controller, env=env))
    return episode, fly(controller, scenario, **kwargs)


# --- dm_env's and Gymnasium's checkers -------------------------------------------------------------
class TimeLimitEpisodeTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """Hover thrust through TINY to its end (discount 1) and on into the next episode."""

    def make_object_under_test(self):
        return qe.load(TINY)

    def make_action_sequence(self):
        hover = np.array([nominal_params().hover_thrust, 0.0, 0.0, 0.0])
        for _ in range(self.environment.task.steps + 10):
            yield hover


class DivergedEpisodeTest(test_utils.EnvironmentTestMixin, absltest.TestCase):
    """Full roll torque until the tilt limit ends the episode (discount 0), then a new one."""

    def make_object_under_test(self):
        return qe.load(SHORT, start="reference")

    def make_action_sequence(self):
        for _ in range(200):
            yield np.array([15.0, 1.0, 0.0, 0.0])


def test_dm_control_conventions():
    env = qe.load(TINY)
    assert isinstance(env, control.Environment) and isinstance(env.physics, qe.QuadrotorPhysics)
    spec = env.action_spec()
    assert isinstance(spec, dm_env.specs.BoundedArray) and spec.shape == (4,)
    np.testing.assert_array_equal(spec.minimum, [0.0, -1.0, -1.0, -1.0])  # eq. (76)
    np.testing.assert_array_equal(spec.maximum, [26.55, 1.0, 1.0, 1.0])
    obs_spec = env.observation_spec()
    assert tuple(obs_spec) == qe.OBSERVATIONS
    first = env.reset()
    assert first.first() and isinstance(first.observation, type(obs_spec))
    for name, array in first.observation.items():
        assert array.shape == obs_spec[name].shape and array.dtype == np.float64, name
    assert first.observation["reference_preview"].shape == (len(qe.PREVIEW), 4)
    steps = [env.step(spec.maximum / 2) for _ in range(3)]
    assert all(s.mid() and s.discount == 1.0 and 0.0 <= s.reward <= 1.0 for s in steps)
    assert not np.shares_memory(steps[0].observation["position"], steps[1].observation["position"])  # never overwritten
    flat_env = qe.load(TINY, flat_observation=True)
    flat = flat_env.reset().observation[control.FLAT_OBSERVATION_KEY]  # dm_control's flattening, in the dict's order
    np.testing.assert_array_equal(flat, flat_env.task.flat_observation)


def _checker_warnings(env) -> list[str]:
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped)
    return sorted({str(w.message) for w in caught})


def test_gymnasium_check_env():
    """check_env passes; what it warns about is the unbounded Box of the observation (true: velocities
    and errors have no bound) and, with physical units, the action space not being [-1, 1]."""
    physical = _checker_warnings(gymnasium.make(qe.GYM_ID, scenario=TINY))
    assert len(physical) == 3 and all(("infinity" in w) or ("symmetric and normalized" in w) for w in physical), physical
    normalized = _checker_warnings(gymnasium.make(qe.GYM_ID, scenario=TINY, normalize_actions=True))
    assert len(normalized) == 2 and all("infinity" in w for w in normalized), normalized


def test_gymnasium_spaces_and_episode_end():
    env = gymnasium.make(qe.GYM_ID, scenario=TINY).unwrapped
    assert isinstance(env.action_space, gymnasium.spaces.Box) and isinstance(env.observation_space, gymnasium.spaces.Box)
    np.testing.assert_array_equal(env.action_space.low, [0.0, -1.0, -1.0, -1.0])
    obs, info = env.reset(seed=4)
    assert obs.shape == env.observation_space.shape and info == {"time": 0.0, "seed": 4}
    hover = np.array([env.dm_env.vehicle.hover_thrust, 0, 0, 0])
    ends = [env.step(hover) for _ in range(env.task.steps)]
    assert not any(term or trunc for _, _, term, trunc, _ in ends[:-1])
    assert ends[-1][2:4] == (False, True)  # the scenario's end: truncated
    with pytest.raises(ConfigError, match=r"^step\(\) needs a running episode: call reset\(\) first"):
        env.step(hover)
    env.reset(seed=4)
    for _ in range(100):
        _, _, term, trunc, info = env.step([26.55, 1.0, 0.0, 0.0])
        if term:
            break
    assert term and not trunc and info["failure"]["quantity"] == "attitude"


def test_normalized_actions_map_onto_the_limits():
    env = qe.gym.TrackEnv(TINY, normalize_actions=True)
    env.reset(seed=0)
    np.testing.assert_array_equal(env.action_of([0.0, -1.0, 1.0, 0.0]), [-1.0, -1.0, 1.0, 0.0])
    env.step([1.0, -1.0, 0.5, 0.0])
    np.testing.assert_allclose(env.physics.control(), [26.55, -1.0, 0.5, 0.0], rtol=0, atol=1e-15)


def test_async_vector_env_runs_the_same_episodes():
    """Two processes, seeds 1 and 2: the same observations and rewards as each env alone."""
    actions = np.random.default_rng(3).uniform([5.0, -0.2, -0.2, -0.2], [20.0, 0.2, 0.2, 0.2], size=(6, 2, 4))
    venv = gymnasium.vector.AsyncVectorEnv([lambda: gymnasium.make(qe.GYM_ID, scenario=TINY) for _ in range(2)])
    try:
        obs, info = venv.reset(seed=[1, 2])
        got = [(obs.copy(), None)]
        for a in actions:
            obs, reward, *_ = venv.step(a)
            got.append((obs.copy(), reward.copy()))
    finally:
        venv.close()
    np.testing.assert_array_equal(info["seed"], [1, 2])
    for i, seed in enumerate((1, 2)):
        env = gymnasium.make(qe.GYM_ID, scenario=TINY)
        obs, _ = env.reset(seed=seed)
        np.testing.assert_array_equal(got[0][0][i], obs)
        for j, a in enumerate(actions):
            obs, reward, *_ = env.step(a[i])
            np.testing.assert_array_equal(got[j + 1][0][i], obs)
            assert got[j + 1][1][i] == reward


# --- seeds, vehicles, disturbances, read-outs --------------------------------------------------------
def test_seeded_reset_is_deterministic():
    a, b = qe.load(SHORT, seed=7), qe.load(SHORT, seed=7)
    first = [env.reset().observation for env in (a, b, a)]
    for obs in first[1:]:
        for name in qe.OBSERVATIONS:
            np.testing.assert_array_equal(obs[name], first[0][name], strict=True)
    e1, e2 = (qe.record_episode(env, qe.random_policy(env, seed=5)) for env in (a, b))
    assert_same_flight(e1, e2)
    assert_same_flight(qe.record_episode(a, qe.random_policy(a, seed=5)), e1)  # the same env again after a reset


def test_gym_reset_seed_flies_the_vehicle_of_that_seed():
    env = qe.gym.TrackEnv(TINY)
    seeds = []
    for seed in (11, None, None, 11, None, None):
        _, info = env.reset(seed=seed)
        seeds.append(info["seed"])
        expected = vehicle_for_flight(nominal_params(), inertia_variation=0.3, mass_variation=0.0, seed=info["seed"])
        assert env.physics.params == expected
    assert seeds[0] == 11 and seeds[3:] == seeds[:3] and len(set(seeds[:3])) == 3  # a new vehicle per episode, replayable
    fixed = qe.gym.TrackEnv(TINY, randomize_vehicle=False)
    assert {fixed.reset(seed=s)[1]["seed"] for s in (3, None, None)} == {3}


def test_vehicle_and_disturbances_are_the_flights():
    """The physics is the model MujocoPlant flies for the same seed, the tables are fly's, and each
    physics step's disturbance row reaches MuJoCo as the plant writes it: "mujoco-generalized",
    qfrc_applied = (m d_p, J d_a) bit for bit; "mujoco", xfrc_applied = (m d_p, R J d_a) with R the
    attitude at the start of the step."""
    env = qe.load(SHORT, plant="mujoco-generalized", seed=9, mass_variation=0.2, physics_dt=0.0045, control_dt=0.009, disturbance_scale=2.0)
    vehicle = vehicle_for_flight(nominal_params(), inertia_variation=0.3, mass_variation=0.2, seed=9)
    plant = MujocoPlant(params=vehicle, timestep=0.0045)
    assert env.physics.params == plant.params == vehicle
    for field in ("body_mass", "body_inertia", "dof_damping", "actuator_ctrlrange", "opt.timestep", "opt.gravity"):
        obj_a, obj_b = env.physics.model.ptr, plant.model
        for part in field.split("."):
            obj_a, obj_b = getattr(obj_a, part), getattr(obj_b, part)
        np.testing.assert_array_equal(obj_a, obj_b, err_msg=field)
    task, physics = env.task, env.physics
    n = math.ceil(SHORT.duration / 0.009 - 1e-9)  # fly's tables, by fly's expressions
    np.testing.assert_array_equal(task.references[:n], SHORT.reference(np.arange(n) * 0.009))
    np.testing.assert_array_equal(task.disturbances, 2.0 * SHORT.disturbances(np.arange(2 * n) * 0.0045))
    scale = np.array([vehicle.mass] * 3 + list(vehicle.inertia))
    env.reset()
    for k in range(50):
        env.step([15.0, 0.1, 0.0, 0.0])
        np.testing.assert_array_equal(physics.disturbance_wrench(), scale * task.disturbances[2 * k + 1])  # the second physics step's row
        assert not physics.data.xfrc_applied.any()
    env = qe.load(SHORT, seed=9, mass_variation=0.2, disturbance_scale=2.0)
    task, physics = env.task, env.physics
    ts = env.reset()
    for k in range(50):
        rotation = np.array(quat_to_matrix(*ts.observation["quaternion"]))  # the attitude the step starts from
        ts = env.step([15.0, 0.1, 0.0, 0.0])
        wrench, d = physics.disturbance_wrench(), task.disturbances[k]
        np.testing.assert_array_equal(wrench[:3], scale[:3] * d[:3])
        np.testing.assert_allclose(wrench[3:], rotation @ (scale[3:] * d[3:]), rtol=0, atol=1e-15)
        assert not physics.data.qfrc_applied.any()


def test_the_environment_steps_its_flight():
    """The physics is its flight's (quadctl.runner.Flight): the same MjData the flight's plant steps,
    one control step per dm_control step, and the episode's record is the flight's own result."""
    env = qe.load(SHORT, physics_dt=0.0045, control_dt=0.009, seed=4)
    flight = env.physics.flight
    assert env.physics.data.ptr is flight.plant.data  # one MjData: what dm_control sees is what the flight flies
    ts, hover = env.reset(), [nominal_params().hover_thrust, 0.0, 0.0, 0.0]
    for k in range(1, 40):
        ts = env.step(hover)
        assert flight.step_index == env.task.step_index == k and env.physics.physics_steps == 2 * k
        np.testing.assert_array_equal(ts.observation["position"], flight.plant.state()[:3])
    stepped = flight.result()
    assert len(stepped) == 39 and (stepped.commands == hover).all()
    np.testing.assert_array_equal(stepped.applied[:, 0], np.full(39, hover[0]))
    with pytest.raises(ConfigError, match="whole control step"):
        env.physics.step(1)


def test_a_nan_action_raises_and_ends_the_episode():
    env = qe.load(SHORT)
    env.reset()
    env.step([15.0, 0.0, 0.0, 0.0])
    with pytest.raises(CommandError, match="command U2 is NaN"):
        env.step([15.0, math.nan, 0.0, 0.0])
    ts = env.step([15.0, 0.0, 0.0, 0.0])
    assert ts.last() and ts.discount == 0.0 and env.task.failure["quantity"] == "U2"


def test_gym_reset_seed_draws_that_seeds_wind_as_fly_does():
    """reset(seed=s) flies the flight of ``quadctl fly --seed s``: its vehicle and its stages' draws."""
    from quadctl.stages import Wind
    from quadctl.wind import DrydenTurbulence

    stages = (Wind(DrydenTurbulence(airspeed=5.0, altitude=10.0, intensity="moderate"), drag=(0.3, 0.3, 0.3)),)
    env = qe.gym.TrackEnv(TINY, stages=stages, seed=3)
    for seed in (3, 8, 3):
        env.reset(seed=seed)
        np.testing.assert_array_equal(env.task.disturbances, qe.load(TINY, stages=stages, seed=seed).task.disturbances, strict=True)
    assert not np.array_equal(qe.load(TINY, stages=stages, seed=8).task.disturbances, env.task.disturbances)


def test_named_readouts_and_observations():
    env = qe.load(SHORT, start="reference", preview=(0.05, 0.5))
    physics, task = env.physics, env.task
    env.reset()
    rng = np.random.default_rng(0)
    for k in range(1, 40):
        ts = env.step(rng.uniform([10.0, -0.1, -0.1, -0.1], [20.0, 0.1, 0.1, 0.1]))
        o = ts.observation
        state = physics.state()
        np.testing.assert_array_equal(np.concatenate([o["position"], o["euler"], o["velocity"], o["euler_rates"]]), state)
        np.testing.assert_array_equal(o["position"], physics.position())
        np.testing.assert_array_equal(o["quaternion"], physics.quaternion())
        np.testing.assert_array_equal(o["euler"], quat_to_euler(*physics.quaternion()))
        np.testing.assert_array_equal(o["body_rates"], physics.body_rates())
        np.testing.assert_array_equal(o["euler_rates"], euler_rates_from_body_rates(*o["euler"][:2], *o["body_rates"]))  # inverse of eq. (2)
        np.testing.assert_array_equal(o["applied"], physics.applied_inputs())
        np.testing.assert_array_equal(o["velocity"], physics.velocity())
        ref = task.references[k]
        np.testing.assert_array_equal(o["reference"], ref)
        np.testing.assert_array_equal(o["position_error"], state[0:3] - ref[0:3])
        np.testing.assert_array_equal(o["velocity_error"], state[6:9] - ref[3:6])
        assert o["yaw_error"][0] == wrap_angle(state[5] - ref[9])
        assert o["time"][0] == k * 0.009
        for row, steps in zip(o["reference_preview"], (6, 56)):  # 0.05 s and 0.5 s on the 0.009 s grid
            ahead = task.references[k + steps]
            np.testing.assert_array_equal(row[:3], ahead[:3] - state[:3])
            assert row[3] == wrap_angle(ahead[9] - state[5])
        np.testing.assert_array_equal(task.unflatten(task.flat_observation)["reference_preview"], o["reference_preview"])


def test_actions_are_clamped_to_eq_76_and_checked():
    env = qe.load(TINY)
    env.reset()
    env.step([40.0, -3.0, 0.5, 2.0])
    np.testing.assert_array_equal(env.physics.control(), [26.55, -1.0, 0.5, 1.0])
    ts = env.step([40.0, -3.0, 0.5, 2.0])
    np.testing.assert_allclose(ts.observation["applied"], [26.55, -1.0, 0.5, 1.0], rtol=0, atol=1e-12)
    with pytest.raises(ConfigError, match=r"action must be 4 values \(U1, U2, U3, U4\), got shape \(3,\)"):
        env.step([1.0, 2.0, 3.0])
    with pytest.raises(CommandError, match="t = 0.018 s: command U3 is NaN"):
        env.step([10.0, 0.0, math.nan, 0.0])


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(start="top"), "unknown start 'top'; valid: origin, reference"),
        (dict(control_dt=0.01), "control_dt must be a whole multiple of physics_dt = 0.009 s, got 0.01"),
        (dict(physics_dt=-1.0), "physics_dt must be in [1e-06, 0.1] s, got -1.0"),
        (dict(preview=(0.1, 0.0)), "preview must be one or more times > 0 s, got (0.1, 0.0)"),
        (dict(seed=1.5), "seed must be an integer in [0, 2**63 - 1], got 1.5"),
        (dict(inertia_variation=1.2), "inertia_variation must be in [0, 1), got 1.2"),
        (dict(disturbance_scale=-2.0), "disturbance_scale must be >= 0 and finite, got -2.0"),
    ],
)
def test_bad_input_is_one_line_naming_the_parameter(kwargs, message):
    with pytest.raises(ConfigError) as info:
        qe.load(TINY, **kwargs)
    assert str(info.value) == message


def test_divergence_limits_refuse_a_limit_that_is_not_positive():
    with pytest.raises(ConfigError, match=r"^limits.max_tilt must be > 0 and finite, got 0.0$"):
        DivergenceLimits(max_tilt=0.0)


def test_bad_reward_and_gym_options():
    with pytest.raises(ConfigError, match=r"^input_weight \+ input_rate_weight must be <= 1 \(the reward stays in \[0, 1\]\), got 1.2$"):
        qe.Reward(input_weight=0.6, input_rate_weight=0.6)
    with pytest.raises(ConfigError, match=r"^value_at_margin must be in \(0, 1\), got 1.0$"):
        qe.Reward(value_at_margin=1.0)
    with pytest.raises(ConfigError, match="^render_mode must be None"):
        qe.gym.TrackEnv(TINY, render_mode="human")


# --- the reward ----------------------------------------------------------------------------------
def test_reward_kernel_is_rewards_tolerance_at_every_step():
    """The step kernel's reward against Reward.evaluate (dm_control's rewards.tolerance): within 1
    ulp over a whole PID flight (numpy's exp and libm's may round the gaussian differently)."""
    reward = qe.Reward(position_bound=0.01, position_margin=0.3)
    env = qe.load(SHORT, reward=reward)
    pol = qe.policy("pid", env=env)
    ts = env.reset()
    previous = np.zeros(4)
    upper = env.physics.limits[1]
    kernel, reference = [], []
    while not ts.last():
        ts = env.step(pol(ts))
        o = ts.observation
        kernel.append(ts.reward)
        reference.append(reward.evaluate(o["position_error"], o["applied"], previous, upper))
        previous = o["applied"]
    np.testing.assert_array_max_ulp(np.array(kernel), np.array(reference), maxulp=1)
    assert all(0.0 <= r <= 1.0 for r in kernel)
    assert reward.gaussian_scale == np.sqrt(-2 * np.log(0.1))
    # inside the bound tracking is 1; at the margin past it rewards.tolerance gives value_at_margin
    assert reward.evaluate([0.005, 0.0, 0.0], [15.0, 0, 0, 0], [15.0, 0, 0, 0], upper) == 1.0
    at_margin = reward.evaluate([0.31, 0.0, 0.0], [15.0, 0, 0, 0], [15.0, 0, 0, 0], upper)
    assert at_margin == pytest.approx(rewards.tolerance(0.31, bounds=(0, 0.01), margin=0.3), rel=1e-15) == pytest.approx(0.1, rel=1e-12)
    # the input penalty: full torques on U2..U4 cost input_weight, a full-range step input_rate_weight
    assert reward.evaluate([0, 0, 0], [15.0, 1.0, -1.0, 1.0], [15.0, 1.0, -1.0, 1.0], upper) == pytest.approx(1.0 - reward.input_weight)
    assert reward.evaluate([0, 0, 0], [15.0, 0, 0, 0], [15.0, -1.0, 1.0, -1.0], upper) == pytest.approx(1.0 - 0.25 * reward.input_rate_weight)


# --- policies: the same flights as fly ---------------------------------------------------------------
@pytest.mark.parametrize("controller", controller_names())
@pytest.mark.parametrize(
    "kwargs",
    [
        dict(),
        dict(control_dt=0.018),
        dict(start="reference", seed=3, mass_variation=0.1),
        dict(physics_dt=0.0045, control_dt=0.009, disturbance_scale=1.3, disturbance_time_shift=0.5, start_offset=(0.1, -0.1, 0.2, 0.05, 0.0, 0.3)),
        dict(plant="mujoco-generalized", physics_dt=0.0045, control_dt=0.009),
        dict(plant="analytic"),
        dict(plant="analytic", physics_dt=0.0045, control_dt=0.009, start="reference", seed=3, disturbance_scale=1.3),
    ],
    ids=[
        "paper-timing",
        "control-2x-physics",
        "reference-start-mass",
        "physics-half-disturbances-offset",
        "generalized-wrench",
        "eq6",
        "eq6-physics-half-reference-start",
    ],  # fmt: skip
)
def test_policy_flies_the_flight_of_fly(controller, kwargs):
    episode, flight = fly_both(controller, **kwargs)
    assert flight.ok and len(episode) == len(flight)
    assert_same_flight(episode, flight)


def test_environment_stages_and_duration_are_the_flights():
    """Wind (Dryden turbulence, seeded by the flight's seed) and a push join the disturbances as in
    fly(stages=...); duration= flies the scenario shorter, as fly(duration=)."""
    from quadctl.stages import Push, Wind
    from quadctl.wind import DrydenTurbulence

    stages = [Wind(DrydenTurbulence(airspeed=5.0, altitude=10.0, intensity="moderate"), drag=(0.3, 0.3, 0.3)),
              Push(start=1.0, duration=0.2, force=(2.0, 0.0, -1.0), torque=(0.0, 0.02, 0.0))]  # fmt: skip
    for plant in ("mujoco", "mujoco-generalized"):
        episode, flight = fly_both("ndob-afntsm", plant=plant, seed=4, stages=stages, duration=2.5)
        assert len(flight) == 278 and flight.info["stages"]["environment"] == episode.info["stages"]["environment"]
        assert_same_flight(episode, flight)
    with pytest.raises(ConfigError, match=r"^stages must be a sequence of quadctl stages \(SensorStage, ActuatorStage, EnvironmentStage\), got \['wind'\]"):
        qe.load(TINY, stages=["wind"])
    from quadctl.stages.sensors import SensorNoise

    with pytest.raises(ConfigError, match="^stages of quadctl.env must be environment stages"):
        qe.load(TINY, stages=[SensorNoise(position=0.01)])
    with pytest.raises(UnknownNameError, match="^unknown plant 'rotors'; valid: mujoco, mujoco-generalized, analytic$"):
        qe.load(TINY, plant="rotors")


def test_scenario_files_with_a_world_are_the_flights():
    """A scenario file's [wind] and [[push]] join the episode as they join fly's flight; one whose world
    holds a sensor stage is refused in one line (the env flies environment stages only)."""
    from quadctl.resources import scenario_file

    gusts = scenario_file("figure-eight-gusts.toml")
    episode, flight = fly_both("pid", scenario=gusts, duration=3.0)
    assert flight.info["stages"]["environment"] and flight.info["stages"]["environment"] == episode.info["stages"]["environment"]
    assert_same_flight(episode, flight)
    kinds = {getattr(st, "kind", None) for st in get_scenario(scenario_file("waypoints-dryden.toml")).world}
    assert "sensor" in kinds
    with pytest.raises(ConfigError, match=r"^scenario '.*' carries the sensor stage .*; quadctl.env flies environment stages only"):
        qe.load(scenario_file("waypoints-dryden.toml"))


@pytest.mark.slow
@pytest.mark.parametrize("controller", ["ndob-afntsm", "pid"])
def test_whole_scenario_2_and_its_metrics(controller):
    episode, flight = fly_both(controller, scenario="2")
    assert len(flight) == 7778
    assert_same_flight(episode, flight)
    assert episode.metrics().to_dict() == flight.metrics().to_dict()


@pytest.mark.parametrize(
    "limits",
    [DivergenceLimits(max_tilt=0.05), DivergenceLimits(max_position_error=1.5), DivergenceLimits(max_position_error=3.5)],
    ids=["tilt", "position-at-start", "position"],
)
def test_diverged_episode_is_the_diverged_flight(limits):
    for controller in ("pid", "ndob-afntsm"):
        episode, flight = fly_both(controller, limits=limits)
        assert flight.status == "diverged"
        assert_same_flight(episode, flight)


def test_mujoco_resetting_itself_and_legacy_step_are_the_flights():
    """A disturbance MuJoCo cannot integrate (it resets itself: bad qacc) ends both the same way; and
    dm_control's legacy_step (an extra mj_step1 per step, as the viewer runs) changes no bit."""
    episode, flight = fly_both("pid", stages=(Push(0.0, 1.0, force=(1e12, 0.0, 0.0)),), start="reference")
    assert flight.failure["quantity"] == "qacc"
    assert_same_flight(episode, flight)
    env = qe.load(SHORT, legacy_step=True)
    assert env.physics.legacy_step
    episode, flight = qe.record_episode(env, qe.policy("ndob-afntsm", env=env)), fly("ndob-afntsm", SHORT)
    assert_same_flight(episode, flight)
    assert episode.info["law"] == flight.info["law"] and episode.info["law"]["eq15"] == "continuous"  # which law and reading flew
    assert episode.info["spec"] == {**flight.info["spec"], "controller": episode.info["spec"]["controller"]}


def test_a_push_by_event_is_flown_as_fly_flies_it():
    """A push that reacts to the flight (EventPush: from the first step within 0.2 m of the start)
    acts in the environment's steps as in the flight's, bit for bit; without it the flight differs."""
    from quadctl.env.vector import TrackVectorEnv
    from quadctl.stages import EventPush

    push = (EventPush((1.0, 1.0, 3.0), 0.2, 0.5, force=(3.0, 0.0, 0.0)),)
    episode, flight = fly_both("pid", stages=push, start="reference")
    assert_same_flight(episode, flight)
    assert np.abs(flight.states - fly("pid", SHORT, start="reference").states).max() > 0.1  # the push moved it
    with pytest.raises(ConfigError, match=r"the vector environment .* EventPush\(near=\(1\.0, 1\.0, 3\.0\).* reacts to the flight"):
        TrackVectorEnv(2, SHORT, stages=push)


class _PythonPid(Pid):
    """PID flown through Python methods (fly's Python step); NaN thrust after 1 s when ``nan``."""

    nan = False

    def update(self, t, state, ref):
        u = super().update(t, state, ref)
        return (math.nan, *u[1:]) if self.nan and t > 1.0 else u

    def signals(self):
        return super().signals()


@pytest.mark.parametrize("nan", [False, True], ids=["python-controller", "nan-command"])
def test_python_controllers_and_nan_commands(nan):
    def make():
        c = _PythonPid(params=nominal_params(), dt=0.009, gains=PidGains())
        c.nan = nan
        return c

    env = qe.load(SHORT)
    episode, flight = qe.record_episode(env, qe.policy(make(), env=env)), fly(make(), SHORT)
    assert not flight.info["loop"]["compiled"]
    assert flight.ok is not nan and (not nan or flight.failure["quantity"] == "U1")
    assert_same_flight(episode, flight)


def test_gym_policy_flies_the_flight_of_fly():
    env = gymnasium.make(qe.GYM_ID, scenario=SHORT, seed=2).unwrapped
    pol = qe.policy("ndob-afntsm", env=env.dm_env)
    obs, _ = env.reset(seed=2)
    states, done = [], False
    while not done:
        named = env.observation_dict(obs)
        states.append(np.concatenate([named["position"], named["euler"], named["velocity"], named["euler_rates"]]))
        obs, _, term, trunc, _ = env.step(env.action_of(pol(named)))
        done = term or trunc
    np.testing.assert_array_equal(np.array(states), fly("ndob-afntsm", SHORT, seed=2).states)


def test_policy_refuses_another_control_period_and_bad_names():
    env = qe.load(TINY, control_dt=0.018)
    pol = qe.policy("pid", control_dt=0.009)
    ts = env.reset()
    pol(ts)
    with pytest.raises(ConfigError, match=r"policy 'pid' was built for control_dt = 0.009 s, but the environment steps 0.018 s"):
        pol(env.step(pol(ts)))
    with pytest.raises(UnknownNameError, match="unknown controller 'lqr'"):
        qe.policy("lqr")
    with pytest.raises(ConfigError, match="control_dt must be the environment's 0.018 s, got 0.009"):
        qe.policy("pid", env=env, control_dt=0.009)


# --- any policy's episode is a FlightResult: metrics, figures, .rrd, video ----------------------------
@pytest.mark.system  # the tier rule cannot see it (docs/testing.md)
def test_random_policy_episode_feeds_metrics_figures_rerun_and_video(tmp_path):
    from quadctl.plots import write_figures
    from quadctl.recording import record_rerun
    from quadctl.result import FlightResult
    from quadctl.video import render_video

    env = qe.load(SHORT, start="reference")
    rand = qe.random_policy(env, seed=1)
    episode = qe.record_episode(env, rand)
    again = qe.record_episode(env, qe.random_policy(env, seed=1))
    assert_same_flight(episode, again)
    assert episode.controller == "random" and episode.status == "diverged" and episode.failure["quantity"] == "attitude"
    metrics = episode.metrics()
    assert all(math.isnan(metrics.esi[a]) for a in ("phi", "theta")) and metrics.iau["u2"] > 0.0  # no desired attitude: n/a
    assert episode.info["env"]["steps"] == len(episode) and episode.info["env"]["return"] > 0.0
    pid = qe.record_episode(env, qe.policy("pid", env=env))
    figures = write_figures({"random": episode, "pid": pid}, tmp_path / "figs")
    assert figures and all(p.stat().st_size > 0 for p in figures)
    rrd = record_rerun([episode, pid], tmp_path / "both.rrd")
    assert rrd.stat().st_size > 0
    video = render_video(pid, tmp_path / "pid.mp4", fps=5, width=160, height=120, duration=1.0, draft=True)
    assert video.stat().st_size > 0
    loaded = FlightResult.load(pid.save(tmp_path / "pid.npz"))
    assert_same_flight(loaded, pid)
    assert loaded.info == pid.info


def test_bench_runs():
    from quadctl.env.bench import format_table, measure

    us = measure(steps=60, repeats=1)
    assert set(us) >= {"mj_step", "Physics.step", "env.step", "quadctl fly (pid)"} and all(v > 0 for v in us.values())
    assert "the wrapper's own overhead" in format_table(us)


def test_vector_bench_runs():
    """python -m quadctl.env.bench --vector on a budget of a few vector steps (no AsyncVectorEnv)."""
    from quadctl.env.bench import format_vector_table, measure_vector

    us = measure_vector(repeats=1, threads=1, sizes=(1, 2), env_steps=40, sync_envs=2, async_envs=0)
    assert set(us) == {"mj_step (bare Python loop)", "eq. (6) SyncVectorEnv N=2", "MuJoCo SyncVectorEnv N=2", "eq. (6) vector N=1", "eq. (6) vector N=2",
                       "MuJoCo vector N=1", "MuJoCo vector N=2"}  # fmt: skip
    assert all(row["cpu_us"] > 0 and row["wall_us"] > 0 for row in us.values())
    table = format_vector_table(us)
    assert "| MuJoCo vector N=2 |" in table and "less CPU per env-step than SyncVectorEnv" in table


# --- the viewer ------------------------------------------------------------------------------------
def test_the_viewer_draws_the_reference_path_and_its_camera_follows_the_vehicle():
    """No window needed: the scene callback quadctl view gives dm_control adds the scenario's reference
    path (thinned, its ends exact) as line geoms to a rendered scene, within the scene's room, and the
    camera is latched onto the vehicle's body (dm_control's tracking mode)."""
    import mujoco
    from dm_control.mujoco import wrapper
    from dm_control.viewer import renderer

    from quadctl.env.viewer import follow_vehicle, frame_path, reference_path_drawer
    from quadctl.params import VEHICLE_BODY

    env = frame_path(qe.load("2", seed=0))
    physics = env.physics
    scene = wrapper.MjvScene(physics.model)
    mujoco.mjv_updateScene(physics.model.ptr, physics.data.ptr, mujoco.MjvOption(), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, scene)
    before = scene.ngeom
    reference_path_drawer([env])(physics.model, physics.data, scene)
    added = list(scene.geoms[before:])  # dm_control's scene lists the geoms in use
    assert 10 <= len(added) <= scene.maxgeom - before - 1
    assert all(g.type == mujoco.mjtGeom.mjGEOM_LINE for g in added)
    refs = env.task.references[: env.task.steps, 0:3]
    # a line geom (mjv_connector) starts at its pos and runs size[2] along its z axis
    ends = [(g.pos.copy(), g.pos + g.mat.reshape(3, 3)[:, 2] * g.size[2]) for g in added]
    np.testing.assert_allclose(ends[0][0], refs[0], atol=1e-5)
    np.testing.assert_allclose(ends[-1][1], refs[-1], atol=1e-5)
    for (_, b), (a, _) in zip(ends[:-1], ends[1:]):
        np.testing.assert_allclose(a, b, atol=1e-5)  # one connected line
    full = wrapper.MjvScene(physics.model, max_geom=before + 1)  # no room: nothing drawn, nothing overrun
    mujoco.mjv_updateScene(physics.model.ptr, physics.data.ptr, mujoco.MjvOption(), None, mujoco.MjvCamera(), mujoco.mjtCatBit.mjCAT_ALL, full)
    n = full.ngeom
    reference_path_drawer([env])(physics.model, physics.data, full)
    assert full.ngeom == n <= full.maxgeom
    camera = renderer.SceneCamera(physics.model, physics.data, renderer.RenderSettings())
    assert camera.settings.type_ == mujoco.mjtCamera.mjCAMERA_FREE
    follow_vehicle(camera, physics)
    assert camera.settings.type_ == mujoco.mjtCamera.mjCAMERA_TRACKING
    assert camera.settings.trackbodyid == physics.model.name2id(VEHICLE_BODY, "body")


def test_view_without_a_display_is_one_line_and_exit_2(monkeypatch, capsys):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    assert cli_main(["view", "--controller", "ndob-afntsm", "--scenario", "2"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("quadctl: error: no display: quadctl view opens a window")


XVFB = shutil.which("Xvfb")
XDOTOOL = shutil.which("xdotool")


@pytest.fixture(scope="module")
def xvfb():
    """A virtual display of this module's own (Xvfb picks a free number and writes it to a pipe)."""
    if XVFB is None:
        pytest.skip("Xvfb is not installed (Debian: apt-get install xvfb); the viewer needs a display")
    read, write = os.pipe()
    server = subprocess.Popen([XVFB, "-displayfd", str(write), "-screen", "0", "800x600x24", "-nolisten", "tcp"], pass_fds=(write,),
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    os.close(write)
    with os.fdopen(read) as pipe:
        number = pipe.readline().strip()
    try:
        yield f":{number}"
    finally:
        server.terminate()
        server.wait(timeout=10)


def _screenshot(display):
    from PIL import ImageGrab

    return np.asarray(ImageGrab.grab(xdisplay=display))[:360, :480].astype(int)


@pytest.fixture(scope="module")
def live_view(xvfb):
    """``quadctl view`` on the virtual display (a 480x360 window at its top left), once it draws."""
    env = {**os.environ, "DISPLAY": xvfb}
    env.pop("MUJOCO_GL", None)
    command = [sys.executable, "-m", "quadctl", "view", "--controller", "ndob-afntsm", "--scenario", "2", "--size", "480x360"]
    viewer = subprocess.Popen(command, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        began = time.monotonic()
        while _screenshot(xvfb).std() <= 10.0:
            if viewer.poll() is not None:
                raise AssertionError(f"quadctl view exited with {viewer.returncode}: {viewer.stderr.read()}")
            if time.monotonic() - began > 120.0:
                raise AssertionError("the viewer drew nothing in 120 s")
            time.sleep(0.5)
        time.sleep(2.0)  # a few more frames: the first ones may still be drawing
        yield xvfb, env
    finally:
        viewer.terminate()
        viewer.wait(timeout=20)


def test_viewer_under_xvfb_draws_the_scene(live_view):
    """The window shows a picture: floor, vehicle and status panel, not a blank screen."""
    shot = _screenshot(live_view[0])
    colours = len(np.unique(shot.reshape(-1, 3), axis=0))
    assert shot.std() > 10.0 and colours > 50, (shot.std(), colours)


def test_viewer_pauses_runs_and_resets(live_view):
    """It opens paused (nothing moves); space runs the flight (the picture changes); space pauses,
    backspace resets it to the first picture."""
    if XDOTOOL is None:
        pytest.skip("xdotool is not installed (Debian: apt-get install xdotool): no key presses to drive the viewer with")
    display, env = live_view

    def key(name):
        wid = subprocess.run([XDOTOOL, "search", "--name", "quadctl"], env=env, capture_output=True, text=True).stdout.split()
        assert wid, "no viewer window"
        subprocess.run([XDOTOOL, "key", "--window", wid[0], name], env=env, check=True)

    scene = np.ones((360, 480), dtype=bool)
    scene[185:, :200] = False  # all but the status panel, whose FPS figure changes even when paused
    paused = _screenshot(display)
    time.sleep(1.0)
    assert np.array_equal(_screenshot(display)[scene], paused[scene])  # paused: nothing moves
    key("space")
    time.sleep(4.0)
    assert not np.array_equal(_screenshot(display)[scene], paused[scene])  # flying
    key("space")
    time.sleep(0.5)
    key("BackSpace")
    time.sleep(3.0)
    assert np.array_equal(_screenshot(display)[scene], paused[scene])  # reset to t = 0, still paused


def test_readme_example_prints_both_tables(capsys):
    """The ten lines of docs/environment.md's first example run, and the PID table is quadctl fly's."""
    from pathlib import Path

    from quadctl.report import format_metrics_table

    section = (Path(__file__).resolve().parents[2] / "docs" / "environment.md").read_text(encoding="utf-8")
    code = section[section.index("```python\n") + len("```python\n") :]
    code = code[: code.index("```")]
    assert len(code.strip().splitlines()) == 10
    exec(compile(code, "docs/environment.md", "exec"), {})
    out = capsys.readouterr().out
    assert "random on scenario 2 (mujoco plant): diverged" in out and "pid on scenario 2 (mujoco plant): ok" in out
    flown = format_metrics_table(fly("pid", "2", seed=0)).splitlines()
    printed = out.splitlines()
    start = printed.index(flown[0])
    assert printed[start + 1 : start + 4] == flown[1:4]  # ESI, IAU, IADU lines, digit for digit
