"""PettingZoo conformance of the team environment: PettingZoo's own API, seed, max-cycles,
render and state tests, plus registration and observation layout."""

from __future__ import annotations

import types

import numpy as np
import pettingzoo
import pytest
from pettingzoo.test import max_cycles_test, parallel_api_test, parallel_seed_test, render_test
from pettingzoo.test.state_test import test_parallel_env as state_parallel_test

import firefront


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_parallel_api(uav):
    parallel_api_test(firefront.parallel_env(uav=uav), num_cycles=1000)


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_parallel_seed(uav):
    parallel_seed_test(lambda: firefront.parallel_env(uav=uav, length=40), num_cycles=40)


def test_max_cycles():
    max_cycles_test(types.SimpleNamespace(parallel_env=firefront.parallel_env, env=firefront.env))


def test_render():
    # render_test builds an env with render_mode="human" only to read metadata["render_modes"],
    # then checks every declared mode; Firefront declares "rgb_array" only (no window).
    def make(render_mode=None):
        return firefront.env(render_mode=None if render_mode == "human" else render_mode)

    render_test(make)
    frame = firefront.parallel_env(render_mode="rgb_array", render_scale=2)
    frame.reset(seed=1)
    img = frame.render()
    # firefront render's picture: two 100-cell panels and a 1-cell gap, 2 pixels per cell wide;
    # the panels' 200 rows plus the title bar and the legend high.
    assert img.shape[1:] == (402, 3) and img.shape[0] > 200 and img.dtype == np.uint8
    for _ in range(5):
        frame.step(dict.fromkeys(frame.agents, 0))
    assert (frame.render() != img).any()  # the UAVs moved, the title's step changed
    with pytest.warns(UserWarning, match="render_mode"):
        assert firefront.parallel_env().render() is None  # no render mode: nothing drawn


def test_state():
    env = firefront.parallel_env()
    state_parallel_test(env, seed=5)
    state = env.state()
    assert state.shape == (2 * 100 * 100 + 4 * 3,) and state.dtype == np.float32
    assert np.all(state[10_000:20_000] == 1.0)  # nothing measured yet: coverage "never"
    obs, *_ = env.step(dict.fromkeys(env.agents, 0))
    state = env.state()
    assert env.state_space.contains(state)
    np.testing.assert_array_equal(state[-12:].reshape(3, 4), env.poses().astype(np.float32))
    assert state[10_000:20_000].min() == 0.0  # measured in the last step


def test_truncation_empties_agents():
    env = firefront.parallel_env(length=5)
    env.reset(seed=0)
    for t in range(5):
        assert env.agents == env.possible_agents
        _, rewards, terms, truncs, infos = env.step(dict.fromkeys(env.agents, 1))
        assert not any(terms.values())
        assert all(truncs.values()) == (t == 4)
        assert infos["uav_0"]["t"] == t and set(rewards) == set(env.possible_agents)
    assert env.agents == []
    assert 0.0 <= infos["uav_0"]["score"] <= 1.0


def test_default_length_is_320():
    env = firefront.parallel_env()
    env.reset(seed=2)
    steps = 0
    while env.agents:
        env.step(dict.fromkeys(env.agents, steps % 2))
        steps += 1
    assert steps == 320


def test_spaces():
    env = firefront.parallel_env()
    assert env.action_space("uav_0").n == 2
    assert firefront.parallel_env(uav="multi-copter").action_space("uav_2").n == 4
    space = env.observation_space("uav_1")
    assert space["image"].shape == (2, 100, 100) and space["vector"].shape == (1 + 4 * 2,)
    assert env.observation_space("uav_1") is space and env.action_space("uav_0") is env.action_space("uav_0")


def test_observations_are_fresh_views():
    env = firefront.parallel_env()
    first, _ = env.reset(seed=4)
    second, *_ = env.step(dict.fromkeys(env.agents, 0))
    # One array per step shared by the agents' views (no copy) ...
    assert second["uav_0"]["image"].base is second["uav_2"]["image"].base is not None
    # ... and a new one every step, so that kept observations never change.
    assert not np.shares_memory(first["uav_0"]["image"], second["uav_0"]["image"])
    assert all(obs in env.observation_space(a) for a, obs in second.items())


def test_registered():
    assert isinstance(pettingzoo.make("parallel", firefront.ENV_ID, agents=2), firefront.FirefrontParallelEnv)
    aec = pettingzoo.make("aec", firefront.ENV_ID, uav="multi-copter")
    assert aec.possible_agents == ["uav_0", "uav_1", "uav_2"]
