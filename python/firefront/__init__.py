"""Firefront: wildfire front monitoring with a team of UAVs (Viseras, Meissner and Marchal,
IEEE Access 2021), a Rust simulator with PettingZoo and Gymnasium interfaces.

- :func:`parallel_env`: the team as a PettingZoo ``ParallelEnv`` (:func:`env`: as an ``AECEnv``);
- :func:`gym_env`: one UAV alone as a Gymnasium ``Env`` (the MSTA training setting);
- :func:`vector_env`: many environments as a Gymnasium ``VectorEnv`` stepped in parallel in Rust;
- :func:`load_policy` (a trained team on the native network, no libtorch), :func:`heuristic_policy`,
  :func:`random_policy`, :func:`still_policy`, and :func:`evaluate`, the paper's Table 5 protocol
  (see :mod:`firefront.policy`); :func:`write_gif`: an episode of any policy as a GIF.

Every config value of the simulator is a keyword argument, with the paper preset as default,
SPEC §10's uncertain world included, and ``scenario=PATH`` reads a scenario file such as
``scenarios/sensing.toml`` (see :mod:`firefront._config`). Registered as ``"firefront/Firefront-v0"`` with
``pettingzoo.make("parallel" | "aec", ...)`` and with ``gymnasium.make`` /
``gymnasium.make_vec``. See docs/python.md.

The episode seed ranges of the Rust side (``firefront_sim::seeds``), which keep training,
validation and test episodes apart, are Python ``range`` objects: :data:`TRAIN_SEEDS` (what the
learner trains on), :data:`VALIDATION_SEEDS` (its periodic greedy evaluation) and
:data:`TEST_SEEDS` (the test set; ``firefront eval`` starts at ``TEST_SEEDS.start`` by default).
"""

from __future__ import annotations

from typing import Any

import gymnasium
import pettingzoo
from pettingzoo.utils import parallel_to_aec

from ._config import KEYS as CONFIG_KEYS
from ._config import PAPER_PRESET
from ._firefront import TEST_SEEDS, TRAIN_SEEDS, VALIDATION_SEEDS
from .gif import write_gif
from .parallel import FirefrontParallelEnv
from .policy import (
    Evaluation,
    Policy,
    evaluate,
    heuristic_policy,
    load_policy,
    oracle_policy,
    random_policy,
    rllib_policy,
    sb3_policy,
    still_policy,
)
from .single import FirefrontEnv
from .vector import FirefrontVectorEnv

__all__ = [
    "CONFIG_KEYS",
    "ENV_ID",
    "PAPER_PRESET",
    "Evaluation",
    "Policy",
    "TEST_SEEDS",
    "TRAIN_SEEDS",
    "VALIDATION_SEEDS",
    "FirefrontEnv",
    "FirefrontParallelEnv",
    "FirefrontVectorEnv",
    "env",
    "evaluate",
    "gym_env",
    "heuristic_policy",
    "oracle_policy",
    "load_policy",
    "parallel_env",
    "random_policy",
    "rllib_policy",
    "sb3_policy",
    "still_policy",
    "vector_env",
    "write_gif",
]

#: The id under which the environments are registered with PettingZoo and Gymnasium.
ENV_ID = "firefront/Firefront-v0"


def parallel_env(uav: str = "fixed-wing", agents: int = 3, **config: Any) -> FirefrontParallelEnv:
    """The team of ``agents`` UAVs as a PettingZoo ``ParallelEnv``."""
    return FirefrontParallelEnv(uav=uav, agents=agents, **config)


def env(uav: str = "fixed-wing", agents: int = 3, **config: Any) -> pettingzoo.AECEnv:
    """The team as a PettingZoo ``AECEnv`` (the parallel env through ``parallel_to_aec``)."""
    return parallel_to_aec(parallel_env(uav=uav, agents=agents, **config))


def gym_env(uav: str = "fixed-wing", **config: Any) -> FirefrontEnv:
    """One UAV alone as a Gymnasium ``Env``."""
    return FirefrontEnv(uav=uav, **config)


def vector_env(
    num_envs: int = 8, uav: str = "fixed-wing", agents: int = 1, threads: int = 0, **config: Any
) -> FirefrontVectorEnv:
    """``num_envs`` environments as a Gymnasium ``VectorEnv``, stepped in parallel in Rust."""
    return FirefrontVectorEnv(num_envs=num_envs, uav=uav, agents=agents, threads=threads, **config)


pettingzoo.register("parallel", ENV_ID, entry_point=parallel_env)
pettingzoo.register("aec", ENV_ID, entry_point=env)
gymnasium.register(ENV_ID, entry_point=gym_env, vector_entry_point=vector_env)
