"""Observation arrays: an array Python still holds (even through a view) is never overwritten,
dropped ones are recycled so that steady-state stepping allocates nothing, and the episode is
the same whatever the caller keeps."""

from __future__ import annotations

import numpy as np

import firefront


def test_kept_observations_never_change():
    env = firefront.parallel_env(length=12)
    obs, _ = env.reset(seed=3)
    kept = [obs]
    while env.agents:
        kept.append(env.step(dict.fromkeys(env.agents, 1))[0])
    snapshots = [{a: {k: v.copy() for k, v in o.items()} for a, o in step.items()} for step in kept]
    for _ in range(5):  # more steps after the kept ones, recycling whatever was dropped
        env.reset(seed=4)
        env.step(dict.fromkeys(env.agents, 0))
    for step, snap in zip(kept, snapshots):
        for a in step:
            np.testing.assert_array_equal(step[a]["image"], snap[a]["image"])
            np.testing.assert_array_equal(step[a]["vector"], snap[a]["vector"])


def test_a_view_keeps_its_array():
    env = firefront.gym_env()
    obs, _ = env.reset(seed=0)
    view = obs["image"][1, :10]  # a slice of a view of the step's array
    expected = view.copy()
    del obs
    for _ in range(10):
        env.step(0)
    np.testing.assert_array_equal(view, expected)


def test_dropped_arrays_are_recycled():
    envs = firefront.vector_env(num_envs=4, agents=3, length=50)
    envs.reset(seed=0)
    addresses = set()
    for _ in range(20):
        obs, *_ = envs.step(np.zeros((4, 3), dtype=np.int64))
        addresses.add(obs["image"].ctypes.data)
        del obs
    assert len(addresses) <= 2  # a couple of arrays reused, not twenty new ones


def test_recycling_does_not_change_the_episode():
    def scores(keep):
        env = firefront.parallel_env(length=30)
        env.reset(seed=8)
        kept, out = [], []
        while env.agents:
            obs, _, _, _, infos = env.step(dict.fromkeys(env.agents, len(out) % 2))
            if keep:
                kept.append(obs)
            out.append((infos["uav_0"]["score"], obs["uav_1"]["vector"].copy(), obs["uav_2"]["image"].sum()))
        return out

    for a, b in zip(scores(True), scores(False)):
        assert a[0] == b[0] and a[2] == b[2]
        np.testing.assert_array_equal(a[1], b[1])
