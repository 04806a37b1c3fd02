"""Bad input raises ``ValueError`` with a message saying what was wrong — never a crash, and
never a bare ``TypeError``/``OverflowError`` from the Rust boundary."""

from __future__ import annotations

import numpy as np
import pytest

import firefront
from firefront import _firefront


@pytest.fixture
def team():
    env = firefront.parallel_env()
    env.reset(seed=0)
    return env


@pytest.mark.parametrize(
    "kwargs,message",
    [
        ({"foo": 1}, r"unknown config key `foo`; valid keys: .*kappa"),
        ({"kind": "fixed-wing"}, r"unknown config key `kind`.*uav"),
        ({"kappa": -1.0}, r"fire\.kappa"),
        ({"d_sight": float("nan")}, r"`d_sight` must be a finite number"),
        ({"wind_direction": "up"}, r"`wind_direction` \(fire\.wind_direction\)"),
        ({"size": "big"}, r"`size` \(observation\.size\)"),
        ({"scales": [0]}, r"observation\.scales"),
        ({"uav": "helicopter"}, r"uav"),
        ({"agents": 0}, r"uav\.agents"),
        ({"agents": -1}, r"`agents` \(uav\.agents\)"),
        ({"length": 0}, r"episode\.length"),
        ({"length": 10, "max_cycles": 10}, r"either `max_cycles` or `length`"),
        ({"fuel_min": 30}, r"fire\.fuel_min"),
        ({"kappa": object()}, r"numbers, strings or lists"),
        ({"render_mode": "human"}, r"render_mode"),
        ({"render_scale": 0}, r"render scale"),
    ],
)
def test_bad_config(kwargs, message):
    with pytest.raises(ValueError, match=message):
        firefront.parallel_env(**kwargs)


def test_bad_actions(team):
    with pytest.raises(ValueError, match=r"unknown agent\(s\) \['uav_9'\]"):
        team.step({"uav_0": 0, "uav_1": 0, "uav_2": 0, "uav_9": 0})
    with pytest.raises(ValueError, match=r"missing actions for \['uav_2'\]"):
        team.step({"uav_0": 0, "uav_1": 0})
    with pytest.raises(ValueError, match=r"action 2 of uav_1 is out of range: a fixed-wing UAV has actions 0..2"):
        team.step({"uav_0": 0, "uav_1": 2, "uav_2": 0})
    with pytest.raises(ValueError, match=r"action -1 of uav_0 is out of range"):
        team.step({"uav_0": -1, "uav_1": 0, "uav_2": 0})
    with pytest.raises(ValueError, match=r"must be an integer, got 0.5"):
        team.step({"uav_0": 0.5, "uav_1": 0, "uav_2": 0})
    with pytest.raises(ValueError, match=r"must be a dict"):
        team.step([0, 0, 0])
    assert team._sim.t == 0  # nothing was stepped
    team.step({"uav_0": np.int64(1), "uav_1": np.array(0), "uav_2": True})  # integer-likes are fine
    with pytest.raises(ValueError, match=r"unknown agent 'nobody'"):
        team.observation_space("nobody")


def test_step_after_truncation():
    env = firefront.parallel_env(length=1)
    env.reset(seed=0)
    env.step(dict.fromkeys(env.agents, 0))
    with pytest.raises(ValueError, match=r"episode is over.*reset"):
        env.step({})
    with pytest.raises(ValueError, match=r"call reset"):
        firefront.parallel_env().step({})


@pytest.mark.parametrize("seed", [-1, 2**64, "7", 1.5])
def test_bad_seed(seed):
    with pytest.raises(ValueError, match=r"seed"):
        firefront.parallel_env().reset(seed=seed)
    with pytest.raises(ValueError, match=r"seed"):
        firefront.gym_env().reset(seed=seed)


def test_gym_env_errors():
    with pytest.raises(ValueError, match=r"single-UAV.*agents=2"):
        firefront.gym_env(agents=2)
    env = firefront.gym_env(uav="multi-copter")
    with pytest.raises(ValueError, match=r"call reset"):
        env.step(0)
    env.reset(seed=1)
    with pytest.raises(ValueError, match=r"action 4 is out of range: a multi-copter UAV has actions 0..4"):
        env.step(4)
    with pytest.raises(ValueError, match=r"must be an integer"):
        env.step("north")


def test_vector_env_errors():
    with pytest.raises(ValueError, match=r"`num_envs` must be at least 1"):
        firefront.vector_env(num_envs=0)
    with pytest.raises(ValueError, match=r"`threads` must be an integer"):
        firefront.vector_env(threads=None)
    envs = firefront.vector_env(num_envs=2, agents=3)
    with pytest.raises(ValueError, match=r"call reset"):
        envs.step(np.zeros((2, 3), dtype=int))
    envs.reset(seed=0)
    with pytest.raises(ValueError, match=r"shape \(2, 3\)"):
        envs.step(np.zeros(2, dtype=int))
    with pytest.raises(ValueError, match=r"integers"):
        envs.step(np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"action 5 of UAV 2 of environment 1 is out of range"):
        envs.step(np.array([[0, 0, 0], [0, 0, 5]]))
    with pytest.raises(ValueError, match=r"one seed per sub-environment"):
        envs.reset(seed=[1, 2, 3])


def test_core_errors():
    with pytest.raises(ValueError, match=r"not valid JSON"):
        _firefront.Simulator("{")
    with pytest.raises(ValueError, match=r"section `fire` must be an object"):
        _firefront.Simulator('{"fire": 3}')
    with pytest.raises(ValueError, match=r"unknown policy `greedy`"):
        _firefront.policy_rollout("{}", 0, "greedy")
    with pytest.raises(ValueError, match=r"one column per UAV \(3\), got 2"):
        _firefront.rollout("{}", 0, np.zeros((4, 2), dtype=np.int64))
    with pytest.raises(ValueError, match=r"episode is over"):
        _firefront.rollout('{"episode": {"length": 2}}', 0, np.zeros((3, 3), dtype=np.int64))
