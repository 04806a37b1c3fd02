"""Restricted communication (SPEC §8) from Python: the ``comm_*`` keyword arguments, PettingZoo
and Gymnasium conformance with them set, the presence flags of the ``"dict"`` layout, the
own-map fire miss in the infos, equality with the Rust core and exact copies."""

from __future__ import annotations

import copy
import math
import pickle
import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test, parallel_seed_test

import firefront
from firefront import _firefront
from firefront._config import config_json

RESTRICTED = {"comm_range": 20.0, "comm_loss": 0.2, "comm_relay": False}


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_pettingzoo_api_with_comm(uav):
    parallel_api_test(firefront.parallel_env(uav=uav, **RESTRICTED), num_cycles=400)
    parallel_seed_test(lambda: firefront.parallel_env(uav=uav, length=40, **RESTRICTED), num_cycles=40)


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_gymnasium_checks_with_comm(uav):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(firefront.gym_env(uav=uav, **RESTRICTED), skip_render_check=True)
    envs = firefront.vector_env(num_envs=3, agents=3, uav=uav, length=6, **RESTRICTED)
    obs, _ = envs.reset(seed=4)
    assert envs.observation_space.contains(obs) and obs["present"].shape == (3, 3, 2)
    for _ in range(6):
        obs, _, _, _, infos = envs.step(envs.action_space.sample())
        assert envs.observation_space.contains(obs)
    assert np.all(infos["own_fire_miss"] >= infos["fire_miss"])


def test_keywords_and_defaults():
    env = firefront.parallel_env(**RESTRICTED)
    assert env.config["comm"] == {"range": 20.0, "loss": 0.2, "relay": False}
    # Perfect communication, however written, is the default: no `comm` section, no flags.
    for full in [{}, {"comm_range": math.inf}, {"comm_range": "inf", "comm_loss": 0.0}]:
        env = firefront.parallel_env(**full)
        assert env.config["comm"] == {"range": "inf", "loss": 0.0, "relay": True}
        obs, _ = env.reset(seed=1)
        assert set(obs["uav_0"]) == {"image", "vector"}
    for bad, key in [({"comm_loss": 1.0}, "comm.loss"), ({"comm_range": -1.0}, "comm.range")]:
        with pytest.raises(ValueError, match=key.replace(".", r"\.")):
            firefront.parallel_env(**bad)
    with pytest.raises(ValueError, match=r"comm\.relay"):
        firefront.parallel_env(comm_relay="yes")


def test_presence_flags_match_the_zero_blocks():
    env = firefront.parallel_env(uav="multi-copter", agents=4, comm_range=15.0)
    obs, _ = env.reset(seed=3)
    seen_absent = False
    for _ in range(60):
        for agent in env.possible_agents:
            present, vector = obs[agent]["present"], obs[agent]["vector"]
            assert env.observation_space(agent).contains(obs[agent])
            blocks = vector[2:].reshape(3, 4)
            for k, p in enumerate(present):
                if not p:
                    seen_absent = True
                    assert np.all(blocks[k] == 0.0)
                else:
                    assert blocks[k][2] <= 15.0  # in range: d ≤ comm_range (a direct link; relay may reach farther)
        obs, _, _, _, infos = env.step({a: int(env.action_space(a).sample()) for a in env.agents})
    assert seen_absent
    assert infos["uav_0"]["own_score"] >= infos["uav_0"]["score"]


def test_flat_layout_keeps_its_shape_under_restriction():
    full, cut = firefront.parallel_env(obs_format="flat"), firefront.parallel_env(obs_format="flat", **RESTRICTED)
    assert full.observation_space("uav_0") == cut.observation_space("uav_0")


def test_parallel_env_equals_rust_rollout_under_restriction():
    env = firefront.parallel_env(uav="fixed-wing", agents=3, **RESTRICTED)
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 2, size=(50, 3))
    obs, _ = env.reset(seed=17)
    fire_miss, own = [], []
    for row in actions:
        obs, _, _, _, infos = env.step({a: int(x) for a, x in zip(env.possible_agents, row)})
        fire_miss.append(infos["uav_0"]["fire_miss"])
        own.append(infos["uav_0"]["own_fire_miss"])
    ref = _firefront.rollout(config_json(uav="fixed-wing", agents=3, **RESTRICTED), 17, actions)
    np.testing.assert_array_equal(fire_miss, ref["fire_miss"])
    np.testing.assert_array_equal(own, ref["own_fire_miss"])
    assert infos["uav_0"]["own_score"] == ref["own_score"]
    for i, a in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[a]["image"], ref["images"][i])
        np.testing.assert_array_equal(obs[a]["vector"], ref["vectors"][i])
    # The team's score does not depend on who reaches whom: the same actions, perfect
    # communication, the same fire misses.
    full = _firefront.rollout(config_json(uav="fixed-wing", agents=3), 17, actions)
    np.testing.assert_array_equal(full["fire_miss"], ref["fire_miss"])
    assert full["own_score"] == full["score"] <= ref["own_score"]


def test_copies_continue_exactly():
    env = firefront.parallel_env(agents=3, **RESTRICTED)
    env.reset(seed=8)
    for _ in range(25):
        env.step(dict.fromkeys(env.agents, 1))
    twin = pickle.loads(pickle.dumps(env))
    other = copy.deepcopy(env)
    for _ in range(10):
        a = dict.fromkeys(env.agents, 0)
        o1, *_, i1 = env.step(a)
        for e in (twin, other):
            o2, *_, i2 = e.step(a)
            assert i1 == i2
            for agent in o1:
                for key in o1[agent]:
                    np.testing.assert_array_equal(o1[agent][key], o2[agent][key])
