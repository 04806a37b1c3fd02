"""The training recipes of docs/python.md ("Training with other libraries"), each run for a few
hundred steps on a tiny scenario (8-pixel observations, 40-step episodes): Stable-Baselines3
DQN on the single-UAV env, Stable-Baselines3 PPO on the team through SuperSuit, and RLlib's
multi-agent PPO with a shared policy. Each test checks that training ran (steps counted, a finite
loss) and that the trained policy, deployed, completes an episode with a score in [0, 1]. The
code follows the docs line by line; only the sizes are smaller."""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
import supersuit as ss
import torch
from stable_baselines3 import DQN, PPO
from stable_baselines3.common.callbacks import BaseCallback

import firefront

TINY = {"size": 8, "scales": [4], "length": 40}


@pytest.fixture(autouse=True)
def sb3_logs_in_tmp_path(tmp_path, monkeypatch):
    """SB3's `learn` makes a log folder per call (`SB3_LOGDIR`, else a new `SB3-<time>` folder in
    the system's temporary directory, never removed): here it goes in the test's own
    `tmp_path`, which pytest cleans up."""
    monkeypatch.setenv("SB3_LOGDIR", str(tmp_path / "sb3"))


class Losses(BaseCallback):
    """Collects SB3's ``train/loss`` values as training records them."""

    def __init__(self):
        super().__init__()
        self.values: list[float] = []

    def _grab(self) -> None:
        v = self.model.logger.name_to_value.get("train/loss")
        if v is not None and (not self.values or self.values[-1] != v):
            self.values.append(float(v))

    def _on_step(self) -> bool:
        self._grab()
        return True

    def _on_rollout_start(self) -> None:
        self._grab()

    def _on_training_end(self) -> None:
        self._grab()


def team_episode(env, act, seed=1_000_000_000):
    """Plays one episode of a parallel env with ``act(agent, observation) -> action``; returns
    the score."""
    obs, _ = env.reset(seed=seed)
    while env.agents:
        obs, _, _, _, infos = env.step({a: act(a, obs[a]) for a in env.agents})
    return infos[env.possible_agents[0]]["score"]


def assert_trained(steps, want_steps, losses):
    assert steps >= want_steps, f"trained {steps} steps, wanted {want_steps}"
    assert losses and all(math.isfinite(v) for v in losses), losses


@pytest.mark.parametrize("obs_format,policy", [("dict", "MultiInputPolicy"), ("flat", "MlpPolicy")])
def test_sb3_dqn_single_uav(obs_format, policy):
    torch.set_num_threads(1)
    # docs: "Stable-Baselines3, one UAV (MSTA)"
    model = DQN(
        policy,
        firefront.gym_env(uav="fixed-wing", obs_format=obs_format, **TINY),
        gamma=0.9,
        learning_rate=3e-4,
        batch_size=16,
        buffer_size=1000,
        learning_starts=100,
        target_update_interval=50,
        exploration_fraction=0.25,
        exploration_final_eps=0.0,
        seed=0,
    )
    losses = Losses()
    model.learn(total_timesteps=300, callback=losses)
    assert_trained(model.num_timesteps, 300, losses.values)
    solo = firefront.gym_env(uav="fixed-wing", obs_format=obs_format, **TINY)
    obs, _ = solo.reset(seed=1_000_000_000)
    while True:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, _, truncated, info = solo.step(int(action))
        if truncated:
            break
    assert 0.0 <= info["score"] <= 1.0


def test_sb3_ppo_through_supersuit():
    torch.set_num_threads(1)
    # docs: "Stable-Baselines3 through SuperSuit"
    env = firefront.parallel_env(uav="fixed-wing", agents=2, **TINY)
    env = ss.pettingzoo_env_to_vec_env_v1(env)  # one SB3 env per UAV
    env = ss.concat_vec_envs_v1(env, 2, num_cpus=1, base_class="stable_baselines3")
    # No `seed=`: SB3 would call the SuperSuit vector env's seed(), which it lacks.
    model = PPO("MultiInputPolicy", env, gamma=0.9, n_steps=64, batch_size=64, n_epochs=2)
    losses = Losses()
    model.learn(total_timesteps=256, callback=losses)  # 2 UAVs × 2 copies × 64 steps
    assert_trained(model.num_timesteps, 256, losses.values)
    team = firefront.parallel_env(uav="fixed-wing", agents=2, **TINY)
    score = team_episode(team, lambda agent, o: int(model.predict(o, deterministic=True)[0]))
    assert 0.0 <= score <= 1.0


def test_sb3_agent_into_table_5():
    torch.set_num_threads(1)
    # docs: "Put your own agent into Table 5"
    scenario = {"uav": "fixed-wing", "agents": 3, **TINY}
    env = ss.pettingzoo_env_to_vec_env_v1(firefront.parallel_env(**scenario))
    env = ss.concat_vec_envs_v1(env, 2, num_cpus=1, base_class="stable_baselines3")
    model = PPO("MultiInputPolicy", env, gamma=0.9, n_steps=64, batch_size=64, n_epochs=1)
    model.learn(total_timesteps=256)
    agent = firefront.sb3_policy(model)
    result = firefront.evaluate(agent, name="ppo", episodes=3, progress=False, **scenario)
    heuristic = firefront.evaluate(firefront.heuristic_policy(), episodes=3, **scenario)
    assert result.policy == "ppo" and result.seeds == heuristic.seeds
    assert str(result).startswith("ppo, 3 fixed-wing UAV(s), 3 episode(s): All")
    # The report's scores are those of the same callable stepped by hand.
    by_hand = firefront.parallel_env(**scenario)
    for seed, score in zip(result.seeds, result.scores):
        obs, _ = by_hand.reset(seed=seed)
        while by_hand.agents:
            obs, _, _, _, infos = by_hand.step(agent(obs))
        assert infos["uav_0"]["score"] == score
    assert result.all == pytest.approx(np.mean(result.scores)) and 0.0 <= result.all <= 1.0


def test_supersuit_copies_into_processes():
    # num_cpus > 1: SuperSuit pickles the env into worker processes.
    env = ss.pettingzoo_env_to_vec_env_v1(firefront.parallel_env(uav="multi-copter", agents=2, **TINY))
    env = ss.concat_vec_envs_v1(env, 2, num_cpus=2, base_class="stable_baselines3")
    try:
        obs = env.reset()
        assert obs["image"].shape == (4, 2, 8, 8)
        for _ in range(45):  # across the truncation at step 40
            obs, rewards, dones, infos = env.step(np.ones(4, dtype=np.int64))
        assert np.isfinite(rewards).all()
    finally:
        env.close()


@pytest.fixture(scope="module")
def local_ray():
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    yield ray
    ray.shutdown()


def test_rllib_multi_agent_ppo_shared_policy(local_ray):
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig
    from ray.rllib.env.wrappers.pettingzoo_env import ParallelPettingZooEnv
    from ray.tune.registry import register_env

    # docs: "RLlib (multi-agent PPO with a shared policy)"
    env_config = {"uav": "multi-copter", "agents": 2, "obs_format": "flat", **TINY}
    register_env("firefront", lambda cfg: ParallelPettingZooEnv(firefront.parallel_env(**cfg)))
    config = (
        PPOConfig()
        .environment("firefront", env_config=env_config)
        .multi_agent(policies={"shared"}, policy_mapping_fn=lambda agent_id, *args, **kwargs: "shared")
        .env_runners(num_env_runners=0)
        .training(train_batch_size=160, minibatch_size=80, num_epochs=2)
        .rl_module(model_config=DefaultModelConfig(fcnet_hiddens=[32, 32]))
        .debugging(seed=0)
    )
    algo = config.build_algo()
    try:
        for _ in range(2):
            result = algo.train()
        runners, learner = result["env_runners"], result["learners"]["shared"]
        assert runners["num_env_steps_sampled_lifetime"] >= 2 * 160 / 2  # agent steps / 2 UAVs
        assert math.isfinite(learner["total_loss"]), learner
        assert math.isfinite(runners["episode_return_mean"]), runners
        module = algo.get_module("shared")

        def act(agent, o):
            with torch.no_grad():
                out = module.forward_inference({"obs": torch.as_tensor(o[None])})
            return int(out["action_dist_inputs"][0].argmax())

        score = team_episode(firefront.parallel_env(**env_config), act)
        assert 0.0 <= score <= 1.0
    finally:
        algo.stop()
        # RLlib makes a results folder per algorithm in ~/ray_results; this one is the test's.
        shutil.rmtree(algo.logdir, ignore_errors=True)


def test_rllib_default_cnn_takes_the_image_format(local_ray):
    # obs_format="image" is channels-last, as RLlib's default CNN encoder wants; with a side it
    # has default filters for (here 10), no model config is needed.
    import dataclasses

    from ray.rllib.algorithms.ppo.ppo_catalog import PPOCatalog
    from ray.rllib.core.rl_module.default_model_config import DefaultModelConfig

    env = firefront.parallel_env(uav="fixed-wing", agents=2, size=10, scales=[1, 4], obs_format="image")
    space = env.observation_space("uav_0")
    assert space.shape == (10, 10, 4 + 5)
    catalog = PPOCatalog(space, env.action_space("uav_0"), model_config_dict=dataclasses.asdict(DefaultModelConfig()))
    encoder = catalog.build_actor_critic_encoder(framework="torch")
    obs, _ = env.reset(seed=0)
    out = encoder({"obs": torch.as_tensor(np.stack([obs["uav_0"], obs["uav_1"]]))})
    assert all(torch.isfinite(t).all() for t in out["encoder_out"].values())
