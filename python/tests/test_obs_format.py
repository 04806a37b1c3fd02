"""The ``obs_format`` layouts: ``"flat"`` and ``"image"`` hold exactly the ``"dict"``
observation (rearranged, the image layout's vector planes rescaled from the vector bounds),
lie in their spaces, pass Gymnasium's and PettingZoo's checkers, batch in the vector env, and an
unknown name is refused with the accepted ones."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import parallel_api_test

import firefront
from firefront.spaces import vector_bounds

TINY = {"size": 8, "scales": [2, 8], "length": 12}


def dict_and(obs_format, uav, agents):
    """The observations of the same steps in the ``"dict"`` layout and in ``obs_format``."""
    ref = firefront.parallel_env(uav=uav, agents=agents, **TINY)
    env = firefront.parallel_env(uav=uav, agents=agents, obs_format=obs_format, **TINY)
    pairs = [(ref.reset(seed=2)[0], env.reset(seed=2)[0])]
    for t in range(6):
        actions = {a: t % ref.action_space(a).n for a in ref.agents}
        pairs.append((ref.step(actions)[0], env.step(actions)[0]))
    return ref, env, pairs


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_flat_is_the_dict_flattened(uav):
    ref, env, pairs = dict_and("flat", uav, 3)
    c, s, v = 4, 8, ref.observation_space("uav_0")["vector"].shape[0]
    assert env.observation_space("uav_0").shape == (c * s * s + v,)
    for d, f in pairs:
        for a in env.possible_agents:
            assert f[a] in env.observation_space(a) and f[a].dtype == np.float32
            np.testing.assert_array_equal(f[a], np.concatenate([d[a]["image"].ravel(), d[a]["vector"]]))


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_image_is_channels_last_with_vector_planes(uav):
    ref, env, pairs = dict_and("image", uav, 2)
    low, high = vector_bounds(ref.config)
    v = low.size
    assert env.observation_space("uav_0").shape == (8, 8, 4 + v)
    for d, im in pairs:
        for a in env.possible_agents:
            assert im[a] in env.observation_space(a)
            np.testing.assert_array_equal(im[a][..., :4], np.moveaxis(d[a]["image"], 0, -1))
            planes = im[a][..., 4:]
            assert (planes == planes[:1, :1]).all()  # constant planes
            np.testing.assert_allclose(planes[0, 0] * (high - low) + low, d[a]["vector"], rtol=1e-5, atol=1e-3)


@pytest.mark.parametrize("obs_format", ["flat", "image"])
def test_checkers_pass(obs_format):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(firefront.gym_env(obs_format=obs_format, **TINY), skip_render_check=True)
    parallel_api_test(firefront.parallel_env(agents=2, obs_format=obs_format, **TINY), num_cycles=15)


@pytest.mark.parametrize("obs_format,single", [("flat", (2, 4 * 64 + 5)), ("image", (2, 8, 8, 4 + 5)), ("dict", None)])
def test_vector_env_layouts(obs_format, single):
    envs = firefront.vector_env(num_envs=3, agents=2, threads=1, obs_format=obs_format, **TINY)
    obs, _ = envs.reset(seed=0)
    for _ in range(13):  # across the truncation and the autoreset
        assert obs in envs.observation_space
        obs, *_ = envs.step(envs.action_space.sample())
    if single is not None:
        assert envs.single_observation_space.shape == single and obs.shape == (3, *single)
    solo = firefront.vector_env(num_envs=2, agents=1, threads=1, obs_format="flat", **TINY)
    assert solo.reset(seed=0)[0].shape == (2, 4 * 64 + 1)


def test_unknown_obs_format_names_the_accepted_ones():
    for make in (firefront.parallel_env, firefront.gym_env, firefront.vector_env):
        with pytest.raises(ValueError, match=r"unknown obs_format 'box'; accepted: 'dict', 'flat', 'image'"):
            make(obs_format="box")
