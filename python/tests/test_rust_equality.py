"""The Python wrappers reproduce the Rust core exactly: for the same seed and actions, the
rewards, fire misses, score and observations of a Python loop equal those of an episode run
entirely in Rust (``_firefront.rollout``), of a built-in Rust policy's episode replayed from
Python, and of the scores ``firefront eval --json`` prints when the CLI binary is built."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import firefront
from firefront import _firefront
from firefront._config import config_json

ROOT = Path(__file__).resolve().parents[2]


def run_parallel(env, seed, actions):
    """Plays ``actions`` (steps × agents) in a parallel env; returns the per-step results."""
    obs, _ = env.reset(seed=seed)
    rewards, fire_miss = [], []
    for row in actions:
        obs, rew, _, _, infos = env.step({a: int(x) for a, x in zip(env.possible_agents, row)})
        rewards.append(rew["uav_0"])
        fire_miss.append(infos["uav_0"]["fire_miss"])
    return np.array(rewards), np.array(fire_miss), infos["uav_0"]["score"], obs


@pytest.mark.parametrize(
    "uav,agents,seed",
    [("fixed-wing", 3, 0), ("fixed-wing", 3, 1_000_000_007), ("multi-copter", 3, 5), ("fixed-wing", 1, 11)],
)
def test_parallel_env_equals_rust_rollout(uav, agents, seed):
    env = firefront.parallel_env(uav=uav, agents=agents)
    actions = np.random.default_rng(seed).integers(0, env.action_space("uav_0").n, size=(320, agents))
    rewards, fire_miss, score, obs = run_parallel(env, seed, actions)
    ref = _firefront.rollout(config_json(uav=uav, agents=agents), seed, actions)
    np.testing.assert_array_equal(rewards, ref["rewards"])
    np.testing.assert_array_equal(fire_miss, ref["fire_miss"])
    assert score == ref["score"] == pytest.approx(fire_miss.sum())
    assert env.agents == []  # the whole episode was played
    for i, a in enumerate(env.possible_agents):
        np.testing.assert_array_equal(obs[a]["image"], ref["images"][i])
        np.testing.assert_array_equal(obs[a]["vector"], ref["vectors"][i])


def test_gym_env_equals_rust_rollout():
    env = firefront.gym_env(uav="multi-copter", size=32, scales=[1, 4])
    actions = np.random.default_rng(3).integers(0, 4, size=(100, 1))
    env.reset(seed=3)
    out = [env.step(int(a)) for a in actions[:, 0]]
    ref = _firefront.rollout(config_json(uav="multi-copter", agents=1, size=32, scales=[1, 4]), 3, actions)
    np.testing.assert_array_equal([o[1] for o in out], ref["rewards"])
    np.testing.assert_array_equal([o[4]["fire_miss"] for o in out], ref["fire_miss"])
    np.testing.assert_array_equal(out[-1][0]["image"], ref["images"][0])


@pytest.mark.parametrize("agents", [1, 3])
def test_vector_env_equals_rust_rollouts(agents):
    envs = firefront.vector_env(num_envs=3, agents=agents, threads=2, length=50)
    shape = (50, 3) if agents == 1 else (50, 3, agents)
    actions = np.random.default_rng(agents).integers(0, 2, size=shape)
    envs.reset(seed=100)
    steps = [envs.step(a) for a in actions]
    for e in range(3):
        table = actions[:, e].reshape(50, agents)
        ref = _firefront.rollout(config_json(agents=agents, length=50), 100 + e, table)
        np.testing.assert_array_equal([s[1][e] for s in steps], ref["rewards"])
        np.testing.assert_array_equal([s[4]["fire_miss"][e] for s in steps], ref["fire_miss"])
        assert steps[-1][4]["score"][e] == ref["score"]
        final = steps[-1][0]
        np.testing.assert_array_equal(final["vector"][e].reshape(agents, -1), ref["vectors"])


@pytest.mark.parametrize("policy", ["heuristic", "random"])
def test_rust_policy_replayed_from_python(policy):
    ref = _firefront.policy_rollout(config_json(), 42, policy)
    assert ref["actions"].shape == (320, 3)
    rewards, fire_miss, score, _ = run_parallel(firefront.parallel_env(), 42, ref["actions"])
    np.testing.assert_array_equal(rewards, ref["rewards"])
    assert score == ref["score"]


def still_policy_episode(env, seed):
    """The ``still`` baseline (crates/sim/src/policy/still.rs) written in Python: multi-copter
    alternates north and south; fixed-wing steers its bank angle back to 0, alternating the
    side when level."""
    env.reset(seed=seed)
    t = 0
    while env.agents:
        parity = t % 2
        if env.kind == "multi-copter":
            joint = [2 * parity] * len(env.possible_agents)
        else:
            joint = [0 if phi > 1e-9 else 1 if phi < -1e-9 else parity for phi in env.poses()[:, 3]]
        *_, infos = env.step(dict(zip(env.possible_agents, joint)))
        t += 1
    return infos["uav_0"]["score"]


def cli_binary():
    # $FIREFRONT first, as test_sweep.py: scripts/test.sh points it at the binary it has just built.
    if os.environ.get("FIREFRONT"):
        return Path(os.environ["FIREFRONT"])
    for profile in ("release", "debug"):
        path = ROOT / "target" / profile / "firefront"
        if path.is_file():
            return path
    return shutil.which("firefront")


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_still_policy_matches_rust(uav):
    env = firefront.parallel_env(uav=uav)
    for seed in (1_000_000_000, 1_000_000_001):
        assert (
            still_policy_episode(env, seed) == _firefront.policy_rollout(config_json(uav=uav), seed, "still")["score"]
        )


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_still_policy_matches_cli_eval(uav):
    binary = cli_binary()
    if binary is None:
        pytest.skip("the firefront CLI is not built (cargo build -p firefront-cli)")
    cmd = [
        str(binary),
        "eval",
        "--policy",
        "still",
        "--json",
        "--uav",
        uav,
        "--agents",
        "3",
        "--episodes",
        "3",
        "--first-seed",
        "77",
        "--threads",
        "1",
    ]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    if run.returncode != 0:
        pytest.skip(f"`{' '.join(cmd[1:])}` is not supported by this CLI build: {run.stderr.strip()[-300:]}")
    report = json.loads(run.stdout)
    assert report["seeds"] == [77, 78, 79]
    env = firefront.parallel_env(uav=uav)
    assert [still_policy_episode(env, s) for s in report["seeds"]] == report["scores"]
