"""Pickling and copying (``pickle``, ``copy.deepcopy``, cloudpickle) of every environment class,
before the first reset, after it, mid-episode and after an autoreset: a copy continues exactly
like the original (the same observations, rewards and infos for the same actions), and the
two stay independent afterwards."""

from __future__ import annotations

import copy
import pickle

import cloudpickle
import gymnasium
import numpy as np
import pytest

import firefront

# Small and short: 8-pixel images, 12-step episodes.
TINY = {"size": 8, "scales": [4], "length": 12}

COPIERS = {
    "pickle": lambda env: pickle.loads(pickle.dumps(env)),
    "deepcopy": copy.deepcopy,
    "cloudpickle": lambda env: cloudpickle.loads(cloudpickle.dumps(env)),
}


def assert_same(a, b):
    """Equal nested observations / infos / rewards (dicts, arrays, numbers)."""
    if isinstance(a, dict):
        assert a.keys() == b.keys()
        for k in a:
            assert_same(a[k], b[k])
    elif isinstance(a, (list, tuple)):
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y)
    else:
        np.testing.assert_array_equal(a, b)


def check_copies(env, copier, play, segments):
    """For each segment length ``n``: copies ``env`` with ``copier``, then plays ``n`` steps of
    the same random actions in both (``play(env, rng, n)`` returns what the steps returned) and
    requires the same results; the original has then moved on by ``n`` steps."""
    for k, n in enumerate(segments):
        twin = COPIERS[copier](env)
        assert_same(play(env, np.random.default_rng(k), n), play(twin, np.random.default_rng(k), n))
    # Independent afterwards: stepping a copy leaves the original alone.
    before = copy.deepcopy(env)
    play(COPIERS[copier](env), np.random.default_rng(99), 3)
    assert_same(play(env, np.random.default_rng(5), 3), play(before, np.random.default_rng(5), 3))


def play_parallel(env, rng, steps):
    """``steps`` random team steps, resetting (unseeded) at each episode's end."""
    out = []
    for _ in range(steps):
        if env.agents:
            out.append(env.step({a: int(rng.integers(env.action_space(a).n)) for a in env.agents}))
        else:
            out.append(env.reset())
        out.append((env.state(), env.score, list(env.agents)))
    return out


def play_aec(env, rng, steps):
    out = []
    for _ in range(steps):
        if not env.agents:
            env.reset()
        else:
            agent = env.agent_selection
            env.step(None if env.truncations[agent] else int(rng.integers(env.action_space(agent).n)))
        out.append((env.agent_selection if env.agents else None, env.last() if env.agents else None))
    return out


def play_gym(env, rng, steps):
    # `_over`: truncated, so the next call is an (unseeded) reset.
    return [
        env.reset() if env.unwrapped._over else env.step(int(rng.integers(env.action_space.n))) for _ in range(steps)
    ]


def play_vector(env, rng, steps):
    return [
        env.step(
            rng.integers(
                env.single_action_space.n if env.team == 1 else env.single_action_space.nvec,
                size=env.action_space.shape,
            )
        )
        for _ in range(steps)
    ]


# After the reset: 5 steps (mid-episode), 7 (to the truncation), 20 (across unseeded resets).
SEGMENTS = [5, 7, 20]


@pytest.mark.parametrize("copier", COPIERS)
@pytest.mark.parametrize("obs_format", ["dict", "flat"])
def test_parallel_env_copies(copier, obs_format):
    env = firefront.parallel_env(uav="multi-copter", agents=2, obs_format=obs_format, **TINY)
    twin = COPIERS[copier](env)  # before any reset
    assert_same(env.reset(seed=4), twin.reset(seed=4))
    check_copies(env, copier, play_parallel, SEGMENTS)


@pytest.mark.parametrize("copier", COPIERS)
def test_aec_env_copies(copier):
    env = firefront.env(agents=2, **TINY)
    twin = COPIERS[copier](env)
    env.reset(seed=3)
    twin.reset(seed=3)
    assert_same(play_aec(env, np.random.default_rng(0), 3), play_aec(twin, np.random.default_rng(0), 3))
    check_copies(env, copier, play_aec, [3, 20, 40])  # 3 agent turns: mid-cycle


@pytest.mark.parametrize("copier", COPIERS)
@pytest.mark.parametrize("obs_format", ["dict", "image"])
def test_gym_env_copies(copier, obs_format):
    for env in (
        firefront.gym_env(obs_format=obs_format, **TINY),
        gymnasium.make(firefront.ENV_ID, obs_format=obs_format, **TINY),
    ):
        twin = COPIERS[copier](env)
        assert_same(env.reset(seed=5), twin.reset(seed=5))
        check_copies(env, copier, play_gym, SEGMENTS)
        assert COPIERS[copier](env).unwrapped.spec == env.unwrapped.spec  # what gymnasium.make set survives


@pytest.mark.parametrize("copier", COPIERS)
@pytest.mark.parametrize("agents", [1, 2])
def test_vector_env_copies(copier, agents):
    env = firefront.vector_env(num_envs=3, agents=agents, threads=1, **TINY)
    twin = COPIERS[copier](env)
    assert_same(env.reset(seed=10), twin.reset(seed=10))
    # 5 (mid-episode), 7 (truncated: the autoreset pending), 1 (the autoreset), 20 (the next
    # episodes and another autoreset).
    check_copies(env, copier, play_vector, [5, 7, 1, 20])
