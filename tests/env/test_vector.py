"""The vector environment (quadctl.env.vector): N single environments, bit for bit, in one compiled call.

Every comparison is against ``gymnasium.make("quadctl/Track-v0", ...)`` environments stepped with the
same actions and reset with the same seeds (or Gymnasium's own ``SyncVectorEnv`` of them), array for
array with ``assert_array_equal``: observations, rewards, terminations, truncations, across
Gymnasium's next-step autoresets (each drawing the next vehicle), on MuJoCo and on eq. (6).
"""

from __future__ import annotations

import dataclasses

import gymnasium
import numpy as np
import pytest
from gymnasium.vector import AutoresetMode

import quadctl.env as qe
from quadctl.bounds import MAX_FLIGHT_BYTES
from quadctl.env.vector import TrackVectorEnv
from quadctl.errors import ConfigError
from quadctl.runner import nominal_params
from quadctl.scenarios import get_scenario

TINY = dataclasses.replace(get_scenario("2"), duration=0.5, transient=0.1)  # 56 control steps an episode
HOVER = nominal_params().hover_thrust


def vector(n, **kwargs):
    return gymnasium.make_vec(qe.GYM_ID, num_envs=n, vectorization_mode="vector_entry_point", **kwargs)


def singles(n, seed=0, **kwargs):
    return [gymnasium.make(qe.GYM_ID, seed=seed + i, **kwargs) for i in range(n)]


def actions_for(rng, n, k, normalize=False):
    """Hover with noise; sub-environment 0 every 90 steps gets a full roll torque for 30 steps (the
    tilt limit ends its episode: terminations beside the truncations at the scenario's end)."""
    if normalize:
        a = rng.uniform(-1.2, 1.2, (n, 4)) * [0.2, 0.3, 0.3, 0.3]
        a[:, 0] += 0.1
    else:
        a = np.tile([HOVER, 0.0, 0.0, 0.0], (n, 1)) + rng.normal(0.0, 1.0, (n, 4)) * [1.0, 0.05, 0.05, 0.02]
    if k % 90 >= 60:
        a[0, 1] = 1.0 if normalize else 50.0
    return a


def assert_vector_is_singles(venv, envs, steps, *, seed=7, reseed_at=None, normalize=False):
    """Step ``venv`` and the single ``envs`` ``steps`` times with the same actions, Gymnasium's
    next-step autoreset emulated on the singles; every array equal, bit for bit."""
    n = len(envs)
    rng = np.random.default_rng(seed)
    obs, info = venv.reset(seed=seed)
    expected = np.stack([env.reset(seed=seed + i)[0] for i, env in enumerate(envs)])
    np.testing.assert_array_equal(obs, expected, strict=True)
    assert info["seed"].tolist() == [seed + i for i in range(n)]
    ended = np.zeros(n, dtype=bool)
    counts = {"terminated": 0, "truncated": 0, "autoresets": 0}
    for k in range(steps):
        if reseed_at is not None and k == reseed_at:
            obs, _ = venv.reset(seed=seed + 100)
            np.testing.assert_array_equal(obs, np.stack([env.reset(seed=seed + 100 + i)[0] for i, env in enumerate(envs)]), strict=True)
            ended[:] = False
        a = actions_for(rng, n, k, normalize)
        obs, rewards, terminated, truncated, info = venv.step(a)
        for i, env in enumerate(envs):
            if ended[i]:
                o, r, te, tr = env.reset()[0], 0.0, False, False
                counts["autoresets"] += 1
            else:
                o, r, te, tr, single_info = env.step(a[i])
            np.testing.assert_array_equal(obs[i], o, err_msg=f"step {k}, sub-environment {i}", strict=True)
            assert (rewards[i], terminated[i], truncated[i]) == (r, te, tr), (k, i)
            if not ended[i]:
                assert info["seed"][i] == single_info["seed"] and info["time"][i] == single_info["time"]
                if te:
                    assert info["failure"][i] == single_info["failure"]
        counts["terminated"] += int(terminated.sum())
        counts["truncated"] += int(truncated.sum())
        ended = terminated | truncated
    return counts


@pytest.mark.parametrize("plant", ["mujoco", "analytic", "mujoco-generalized"])
def test_vector_is_n_single_environments_bit_for_bit(plant):
    """250 steps of 3 vehicles (4 episodes each, ended by truncation and by the tilt limit, each
    autoreset drawing the next vehicle from the sub-environment's seeded generator), a reseed in
    between: every observation, reward, termination and truncation equal to the single envs'."""
    n = 3
    counts = assert_vector_is_singles(vector(n, scenario=TINY, plant=plant), singles(n, scenario=TINY, plant=plant), 250, reseed_at=170)
    assert counts["terminated"] >= 2 and counts["truncated"] >= 4 and counts["autoresets"] >= 6, counts


@pytest.mark.parametrize(
    "kwargs",
    [
        dict(action="rates", normalize_actions=True, mass_variation=0.1),
        dict(action="attitude", plant="analytic"),
        dict(normalize_actions=True, plant="analytic", start="reference", inertia_variation=0.0, mass_variation=0.1),
        dict(physics_dt=0.0045, control_dt=0.009, disturbance_scale=1.5, randomize_vehicle=False),
    ],
    ids=["rates-normalized-mass", "attitude-eq6", "eq6-normalized-reference-mass", "two-substeps-same-vehicle"],
)
def test_levels_normalized_actions_and_timing_are_the_single_environments(kwargs):
    normalize = kwargs.get("normalize_actions", False)
    counts = assert_vector_is_singles(vector(2, scenario=TINY, **kwargs), singles(2, scenario=TINY, **kwargs), 120, normalize=normalize)
    assert counts["truncated"] >= 2


@pytest.mark.parametrize("plant", ["mujoco", "analytic"])
def test_environment_stages_drawn_from_each_vehicles_seed(plant):
    """Dryden wind is drawn from the flight's seed: sub-environment i's table is that of seed + i."""
    from quadctl.stages import Push, Wind
    from quadctl.wind import DrydenTurbulence

    stages = [Wind(DrydenTurbulence(airspeed=5.0, altitude=10.0, intensity="moderate"), drag=(0.3, 0.3, 0.3)),
              Push(start=0.2, duration=0.1, force=(2.0, 0.0, -1.0))]  # fmt: skip
    kwargs = dict(scenario=TINY, plant=plant, stages=stages, seed=3)
    venv = vector(2, **kwargs)
    envs = [gymnasium.make(qe.GYM_ID, **{**kwargs, "seed": 3 + i}) for i in range(2)]
    assert not np.array_equal(venv.unwrapped._tables[0], venv.unwrapped._tables[1])
    assert_vector_is_singles(venv, envs, 70, seed=3)


def test_gymnasiums_sync_vector_env_matches():
    """Against Gymnasium's own SyncVectorEnv of the single environment (Gymnasium 1.4 has no checker
    of vector environments; its ``check_environments_match`` takes one environment's booleans):
    spaces, seeded resets, then 250 steps of the action space's seeded random actions: observations,
    rewards, terminations, truncations, across autoresets."""
    for plant in ("mujoco", "analytic"):
        ours = vector(3, scenario=TINY, plant=plant)
        sync = gymnasium.make_vec(qe.GYM_ID, num_envs=3, vectorization_mode="sync", scenario=TINY, plant=plant)
        assert ours.metadata["autoreset_mode"] == sync.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
        assert ours.single_action_space == sync.single_action_space and ours.single_observation_space == sync.single_observation_space
        obs, info = ours.reset(seed=11)
        np.testing.assert_array_equal(obs, sync.reset(seed=11)[0], strict=True)
        assert {"time", "seed", "_time", "_seed"} <= set(info)
        assert ours.observation_space.shape == (3, ours.single_observation_space.shape[0]) and ours.action_space.shape == (3, 4)
        assert ours.observation_space.contains(obs)
        ours.action_space.seed(5)
        ended = 0
        for _ in range(250):
            a = ours.action_space.sample()
            mine, theirs = ours.step(a), sync.step(a)
            for x, y in zip(mine[:4], theirs[:4]):
                np.testing.assert_array_equal(x, y, strict=True)
            ended += int((mine[2] | mine[3]).sum())
        assert ended >= 6
        sync.close()


def test_threads_give_the_serial_numbers():
    """Split over 2 threads, every number is the serial one's (each thread steps its own vehicles)."""
    runs = []
    for threads in (1, 2):
        venv = vector(5, scenario=TINY, plant="analytic", threads=threads)
        rng = np.random.default_rng(3)
        out = [venv.reset(seed=2)[0]]
        for k in range(130):
            out.extend(venv.step(actions_for(rng, 5, k))[:4])
        venv.close()
        runs.append(out)
    for a, b in zip(*runs):
        np.testing.assert_array_equal(a, b, strict=True)


def test_one_seed_in_same_numbers_out():
    """Reset with one seed twice (two environments, or one reset again): the same numbers; another
    seed flies other vehicles."""

    def run(venv, seed):
        rng = np.random.default_rng(0)
        out = [venv.reset(seed=seed)[0]]
        for k in range(80):
            out.extend(venv.step(actions_for(rng, 2, k))[:2])
        return out

    a, b = vector(2, scenario=TINY), vector(2, scenario=TINY)
    first = run(a, 5)
    for x, y in zip(first, run(b, 5)):
        np.testing.assert_array_equal(x, y, strict=True)
    for x, y in zip(first, run(a, 5)):
        np.testing.assert_array_equal(x, y, strict=True)
    assert not all(np.array_equal(x, y) for x, y in zip(first, run(a, 6)))


def test_every_vehicle_flies_on_one_model():
    """N MjData of one MjModel (a copy per thread): a nominal draw patches nothing; the paper's
    inertia draw patches the arrays MuJoCo derives from mass and inertia, each vehicle's bytes written
    in before its steps (the bitwise tests above fly them)."""
    nominal = vector(4, scenario=TINY, inertia_variation=0.0).unwrapped
    assert len(nominal._shared.models) == 1 and len({id(d) for d in nominal._data}) == 4 and nominal._shared.fields == []
    drawn = vector(4, scenario=TINY, threads=2).unwrapped
    assert len(drawn._shared.models) == 2 and {"body_inertia", "dof_M0"} <= set(drawn._shared.fields) and "body_mass" not in drawn._shared.fields
    assert len({bytes(row) for row in drawn._patch}) == 4  # four vehicles, four sets of bytes


def one_line(exc_info):
    text = str(exc_info.value)
    assert "\n" not in text
    return text


@pytest.mark.parametrize("num_envs", [0, -3, 2.5, "4", True, None])
def test_bad_num_envs_is_one_line(num_envs):
    with pytest.raises(ConfigError, match=r"^num_envs must be an integer") as exc:
        TrackVectorEnv(num_envs, scenario=TINY)
    assert repr(num_envs) in one_line(exc) or str(num_envs) in one_line(exc)


def test_num_envs_above_the_memory_bound_is_refused_before_anything_is_built():
    venv = vector(1, scenario=TINY).unwrapped
    per_vehicle = venv._vehicle_bytes(qe.load(TINY), venv.task, False)
    limit = MAX_FLIGHT_BYTES // per_vehicle
    assert 1_000 < limit < 10_000_000
    with pytest.raises(ConfigError, match=rf"^num_envs must be an integer in \[1, {limit:,}\]") as exc:
        TrackVectorEnv(limit + 1, scenario=TINY)
    one_line(exc)


def test_bad_actions_seeds_and_threads_are_one_line():
    venv = vector(2, scenario=TINY)
    with pytest.raises(ConfigError, match="^step"):
        venv.step(np.zeros((2, 4)))  # before reset
    venv.reset(seed=0)
    for bad, message in [(np.zeros((2, 3)), r"^actions must be shape \(2, 4\)"), (np.zeros(4), r"^actions must be shape \(2, 4\)"),
                         (np.zeros((3, 4)), r"^actions must be shape"), (np.array([["a"] * 4] * 2), r"^actions must be real numbers"),
                         (np.zeros((2, 4), dtype=complex), r"^actions must be real numbers")]:  # fmt: skip
        with pytest.raises(ConfigError, match=message) as exc:
            venv.step(bad)
        one_line(exc)
    nan = np.tile([HOVER, 0.0, 0.0, 0.0], (2, 1))
    nan[1, 2] = np.nan
    with pytest.raises(ConfigError, match=r"^actions\[1, 2\] must be a number \(U3 of sub-environment 1 is NaN\), got nan$"):
        venv.step(nan)
    venv.step(np.tile([HOVER, 0, 0, 0], (2, 1)).astype(np.int64))  # integers are numbers
    for seed, message in [(-1, r"^seed must be an integer in \[0, 2\*\*63 - 1\]"), (2**63 - 1, r"^seed \+ num_envs - 1 must be"),
                          ("3", r"^seed must be an integer"), ([1], r"^seed must be one seed \(or None\) per sub-environment"),
                          ([1, -2], r"^seed must be an integer")]:  # fmt: skip
        with pytest.raises(ConfigError, match=message) as exc:
            venv.reset(seed=seed)
        one_line(exc)
    with pytest.raises(ConfigError, match=r"^seed \+ num_envs - 1 must be"):
        TrackVectorEnv(2, scenario=TINY, seed=2**63 - 1)
    for threads in (0, 3, 1.5):
        with pytest.raises(ConfigError, match=r"^threads must be an integer in \[1, 2\]"):
            TrackVectorEnv(2, scenario=TINY, threads=threads)
    with pytest.raises(ConfigError, match="^legacy_step does not apply"):
        TrackVectorEnv(2, scenario=TINY, legacy_step=True)


def test_every_registered_controller_is_a_batched_policy():
    """quadctl.env.vector_policy(name, venv): the controller of each sub-environment, computing its
    actions from its row of observations, flies the single environment's episode of that controller
    (quadctl.env.policy), bit for bit, across the autoreset that restarts it."""
    from quadctl.controllers import controller_names

    n = 2
    for name in controller_names():
        venv = vector(n, scenario=TINY)
        batched = qe.vector_policy(name, venv)
        envs = singles(n, scenario=TINY)
        policies = [qe.policy(name, env=env.unwrapped.dm_env) for env in envs]
        obs, _ = venv.reset(seed=4)
        single_obs = [env.reset(seed=4 + i)[0] for i, env in enumerate(envs)]
        ended = np.zeros(n, dtype=bool)
        for k in range(70):
            actions = batched(obs)
            for i, env in enumerate(envs):
                if ended[i]:  # the autoreset: a new episode, its controller restarted
                    single_obs[i] = env.reset()[0]
                    policies[i].reset()
                    continue
                u = policies[i](env.unwrapped.observation_dict(single_obs[i]))
                np.testing.assert_array_equal(actions[i], u, err_msg=f"{name} step {k}", strict=True)
                single_obs[i] = env.step(u)[0]
            obs, _, terminated, truncated, _ = venv.step(actions)
            np.testing.assert_array_equal(obs, np.stack(single_obs), err_msg=name, strict=True)
            ended = terminated | truncated
