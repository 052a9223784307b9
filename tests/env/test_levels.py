"""quadctl.env.load(scenario, action=level): the action at the wrench, rates or attitude level."""

from __future__ import annotations

import numpy as np
import pytest

import quadctl.env
from quadctl.errors import ConfigError


def _run(env, action, steps):
    ts = env.reset()
    for _ in range(steps):
        ts = env.step(action)
    return ts.observation


@pytest.mark.parametrize("level, names", [("wrench", "U1,U2,U3,U4"), ("rates", "U1,p_d,q_d,r_d"), ("attitude", "U1,phi_d,theta_d,psi_d")])
def test_every_level_loads_with_its_action_spec(level, names):
    env = quadctl.env.load("2", action=level, duration=3.0)
    spec = env.action_spec()
    assert spec.name == names and spec.shape == (4,)
    assert spec.minimum[0] == 0.0 and spec.maximum[0] == pytest.approx(26.55)
    assert env.options.get("action", "wrench") == level


def test_rates_action_is_tracked():
    """r_d = 0.5 rad/s at hover thrust (zero disturbance): after 2 s the yaw rate is 0.5 to 1 % (the yaw
    loop, 20 1/s with its integral, is the slowest of the three)."""
    env = quadctl.env.load("2", action="rates", duration=3.0, disturbance_scale=0.0, inertia_variation=0.0)
    hover = env.nominal.mass * env.nominal.gravity
    obs = _run(env, np.array([hover, 0.0, 0.0, 0.5]), round(2.0 / 0.009))
    assert abs(obs["body_rates"][2] - 0.5) < 0.005 and np.abs(obs["body_rates"][:2]).max() < 1e-3


def test_attitude_action_is_reached():
    """phi_d = 0.1 rad, theta_d = -0.05 rad, psi_d = 0.3 rad: within 1 mrad after 3 s."""
    env = quadctl.env.load("2", action="attitude", duration=4.0, disturbance_scale=0.0, inertia_variation=0.0)
    hover = env.nominal.mass * env.nominal.gravity
    obs = _run(env, np.array([hover, 0.1, -0.05, 0.3]), round(3.0 / 0.009))
    assert np.allclose(obs["euler"], (0.1, -0.05, 0.3), atol=1e-3), obs["euler"]


def test_wrench_level_is_the_wrench_environment():
    a = quadctl.env.load("2", duration=3.0)
    b = quadctl.env.load("2", action="wrench", duration=3.0)
    u = np.array([15.0, 0.01, -0.01, 0.0])
    assert np.array_equal(_run(a, u, 50)["position"], _run(b, u, 50)["position"])


def test_bad_levels_are_refused():
    with pytest.raises(ConfigError, match="unknown command level"):
        quadctl.env.load("2", action="thrust")
    with pytest.raises(ConfigError, match="inner loops' gains apply to a rates or attitude action"):
        from quadctl.controllers.inner import InnerLoopGains

        quadctl.env.load("2", action="wrench", inner=InnerLoopGains())
    env = quadctl.env.load("2", action="rates", duration=3.0)
    env.reset()
    with pytest.raises(ConfigError, match="action must be 4 values at the rates level"):
        env.step(np.zeros(3))


def test_a_rates_episode_records_the_wrench_flown_and_the_actions_given():
    """record_episode at the rates level: ``commands`` are the wrench the inner loop completed (what
    the flight flew, within eq. (76)'s limits), the policy's actions are the ``action_*`` signals, and
    the info is the flight's own (its spec, which names the seed)."""
    env = quadctl.env.load("2", action="rates", duration=2.5, seed=3)
    hover = env.nominal.mass * env.nominal.gravity

    def policy(step):
        return np.array([hover, 0.0, 0.0, 0.5 * step.observation["time"][0]])

    episode = quadctl.env.record_episode(env, policy, name="ramp")
    n = len(episode.time)
    assert n == env.task.steps and episode.status == "ok"
    names = [s.name for s in episode.signal_spec]
    assert names == ["action_U1", "action_p_d", "action_q_d", "action_r_d"]
    np.testing.assert_array_equal(episode.signals[:, 3], 0.5 * episode.time)
    np.testing.assert_array_equal(episode.signals[:, 0], hover)
    lower, upper = env.physics.limits
    assert np.all((episode.applied >= lower) & (episode.applied <= upper))
    assert not np.allclose(episode.commands[:, 3], episode.signals[:, 3])  # a yaw torque, not the rate asked for
    assert episode.info["env"]["action"] == "rates" and episode.info["law"]["controller"] == "ramp"
    assert episode.info["spec"]["seed"] == 3 and episode.info["spec"]["duration"] == 2.5
    # the same flight again: the env's flight's numbers, bit for bit
    again = quadctl.env.record_episode(env, policy, name="ramp")
    np.testing.assert_array_equal(again.states, episode.states)
    np.testing.assert_array_equal(again.commands, episode.commands)
