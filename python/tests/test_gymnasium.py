"""Gymnasium conformance: ``check_env`` on the single-UAV environment, and the batched
``VectorEnv`` (spaces, lockstep autoreset, seeding, registration)."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import firefront


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_check_env(uav):
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # any checker warning fails the test
        check_env(firefront.gym_env(uav=uav), skip_render_check=True)
        made = gymnasium.make(firefront.ENV_ID, uav=uav)
        check_env(made.unwrapped)  # with a spec: also checks the rgb_array render mode


def test_single_episode():
    env = firefront.gym_env(length=10)
    obs, info = env.reset(seed=9)
    assert info == {"seed": 9} and obs["image"].shape == (2, 100, 100) and obs["vector"].shape == (1,)
    for t in range(10):
        obs, reward, terminated, truncated, info = env.step(t % 2)
        assert not terminated and truncated == (t == 9) and info["t"] == t
        assert obs in env.observation_space and reward >= 0.0
    assert 0.0 <= info["score"] <= 1.0


def test_unseeded_resets_follow_the_seed():
    a, b = firefront.gym_env(), firefront.gym_env()
    a.reset(seed=3)
    b.reset(seed=3)
    assert a.reset()[1] == b.reset()[1]  # the same drawn episode seed


@pytest.mark.parametrize("agents", [1, 3])
def test_vector_env(agents):
    envs = firefront.vector_env(num_envs=4, agents=agents, length=6, threads=2)
    single = (2, 100, 100) if agents == 1 else (agents, 2, 100, 100)
    assert envs.single_observation_space["image"].shape == single
    assert envs.observation_space["image"].shape == (4, *single)
    obs, infos = envs.reset(seed=10)
    assert list(infos["seed"]) == [10, 11, 12, 13] and infos["_seed"].all()
    assert obs in envs.observation_space
    envs.action_space.seed(0)
    for t in range(6):
        obs, rewards, terms, truncs, infos = envs.step(envs.action_space.sample())
        assert obs in envs.observation_space and rewards.shape == (4,)
        assert not terms.any() and truncs.all() == (t == 5)
        assert (infos["t"] == t).all() and infos["_score"].all()
    # NEXT_STEP autoreset: the step after the truncation starts new episodes.
    obs, rewards, terms, truncs, infos = envs.step(envs.action_space.sample())
    assert not rewards.any() and not truncs.any() and "seed" in infos
    obs, rewards, terms, truncs, infos = envs.step(envs.action_space.sample())
    assert (infos["t"] == 0).all()
    envs.close()


def test_vector_env_seeding():
    def episode_seeds():
        envs = firefront.vector_env(num_envs=2, length=2)
        envs.reset(seed=5)
        for _ in range(3):
            *_, infos = envs.step(np.zeros(2, dtype=np.int64))
        return list(infos["seed"])

    assert episode_seeds() == episode_seeds()  # autoreset seeds drawn from the seeded np_random
    envs = firefront.vector_env(num_envs=3)
    _, infos = envs.reset(seed=[7, 70, 700])
    assert list(infos["seed"]) == [7, 70, 700]


def test_make_vec():
    envs = gymnasium.make_vec(firefront.ENV_ID, num_envs=3, uav="multi-copter")
    assert isinstance(envs.unwrapped, firefront.FirefrontVectorEnv)
    assert envs.single_action_space == gymnasium.spaces.Discrete(4)
    envs.reset(seed=0)
    envs.step(np.array([0, 1, 3]))
