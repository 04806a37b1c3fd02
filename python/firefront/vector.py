"""Many environments as one Gymnasium ``VectorEnv``, stepped in parallel in Rust
(``firefront_sim::EnvBatch`` on a rayon pool, the GIL released) rather than one Python
environment per process.

With ``agents=1`` (the default) every sub-environment is :class:`firefront.single.FirefrontEnv`:
single spaces ``{"image": (C, S, S), "vector": (V,)}`` and ``Discrete(n)``. With ``agents=N > 1``
every sub-environment is a whole team seen as one agent (for centralised learners such as
JOINT or VDN): ``{"image": (N, C, S, S), "vector": (N, V)}`` and ``MultiDiscrete([n] * N)``, with
the team reward.

Sub-environments run in lockstep: every episode has the same length, so all of them are
truncated at the same step. Autoreset follows Gymnasium's default ``NEXT_STEP`` mode: the
``step`` after the truncation ignores its actions, starts new episodes and returns their first
observations with reward 0. ``reset(seed=s)`` plays episodes ``s, s + 1, …``; new episodes
without an explicit seed take seeds drawn from ``np_random``. ``infos`` hold per
sub-environment ``t``, ``fire_miss``, ``score``, ``burning``, ``missed``, ``own_fire_miss`` and
``own_score`` (SPEC §8), ``false_flags`` and ``false_flags_mean`` (SPEC §10, as for
:mod:`firefront.parallel`) after a step and ``seed`` after a reset, each with Gymnasium's
``_key`` mask. Under restricted communication or with team changes a team's ``"dict"``
observation also holds ``present`` ``(N, N − 1)`` (see :mod:`firefront.spaces`).

Team changes (SPEC §10: launches, losses) keep the lockstep: a sub-environment whose UAVs are
absent (not launched yet, or lost) runs on to the common truncation, never terminates early,
and ignores the actions of its absent UAVs. In such a world the infos (after a reset and after
every step) hold ``present``, ``(num_envs,)`` with ``agents=1`` or ``(num_envs, N)``, bool:
which UAVs act in the next step; a learner masks the rows of absent UAVs with it (a lost UAV
is absent from the step after its loss on: the step in which it is lost is its last row).

``obs_format="flat"`` or ``"image"`` gives one array per sub-environment instead of the dict
(see :mod:`firefront.spaces`; with a team, one per UAV along the team axis). The vector env
pickles and copies at any point (see :mod:`firefront._replay`): the copy replays the current
episodes of every sub-environment, and an autoreset pending in the original is pending in it.
"""

from __future__ import annotations

import json
import operator
from collections.abc import Sequence
from typing import Any

import gymnasium
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _firefront
from ._config import check_seed, config_json
from ._replay import Replayable
from .spaces import Layout


def _count(name: str, value: Any, least: int) -> int:
    try:
        n = operator.index(value)
    except TypeError:
        raise ValueError(f"`{name}` must be an integer, got {value!r}") from None
    if n < least:
        raise ValueError(f"`{name}` must be at least {least}, got {n}")
    return n


class FirefrontVectorEnv(Replayable, VectorEnv):
    """``num_envs`` environments of ``agents`` UAVs of type ``uav`` on ``threads`` threads
    (0: one per core); ``obs_format`` as for :class:`firefront.parallel.FirefrontParallelEnv`;
    further keyword arguments are config keys as for that class."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": []}
    _core = "_batch"

    def __init__(
        self,
        num_envs: int = 8,
        uav: str = "fixed-wing",
        agents: int = 1,
        threads: int = 0,
        render_mode: str | None = None,
        obs_format: str = "dict",
        **config: Any,
    ):
        if render_mode is not None:
            raise ValueError(f"the vector environment does not render (render_mode must be None, got {render_mode!r})")
        self.num_envs = _count("num_envs", num_envs, 1)
        team = _count("agents", agents, 1)
        self._config_json = config_json(uav=uav, agents=team, **config)
        self._threads = _count("threads", threads, 0)
        self._batch = self._new_core()
        self._episode: list[int] | None = None  # the seeds of the current episodes
        self._log: list[np.ndarray] = []
        self.render_mode = None
        self.config: dict[str, Any] = json.loads(self._batch.config_json())
        self.kind: str = self.config["uav"]["kind"]
        self.team = team
        n_actions = self._batch.n_actions
        self._layout = Layout(self.config, self._batch.observation_shape, obs_format, () if team == 1 else (team,))
        self.single_observation_space = self._layout.space
        if team == 1:
            self.single_action_space = gymnasium.spaces.Discrete(n_actions)
        else:
            self.single_action_space = gymnasium.spaces.MultiDiscrete([n_actions] * team)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._started = False
        self._autoreset = False

    def _new_core(self) -> _firefront.Batch:
        return _firefront.Batch(self._config_json, self.num_envs, self._threads)

    def _observations(self, images: np.ndarray, vectors: np.ndarray) -> Any:
        if self.team == 1:  # views without the team axis: no copy
            return self._layout.encode(images[:, 0], vectors[:, 0])
        return self._layout.encode(images, vectors, self._batch.reachable() if self._layout.present else None)

    def _infos(self, **values: np.ndarray) -> dict[str, np.ndarray]:
        infos: dict[str, np.ndarray] = {}
        for key, value in values.items():
            infos[key] = value
            infos[f"_{key}"] = np.ones(self.num_envs, dtype=np.bool_)
        return infos

    def _presence(self) -> dict[str, np.ndarray]:
        """``{"present": flags}`` in a world with team changes, else nothing."""
        present = self._batch.presence()
        if present is None:
            return {}
        return {"present": present[:, 0] if self.team == 1 else present}

    def _start(self, seeds: list[int]) -> tuple[dict, dict]:
        images, vectors = self._batch.reset(seeds)
        self._episode, self._log = seeds, []
        self._started, self._autoreset = True, False
        infos = self._infos(seed=np.array(seeds, dtype=np.uint64), **self._presence())
        return self._observations(images, vectors), infos

    def _drawn_seeds(self) -> list[int]:
        return [int(s) for s in self.np_random.integers(0, 2**63, self.num_envs)]

    def reset(self, *, seed: int | Sequence[int] | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Starts new episodes everywhere: seeds ``seed + e``, or one seed per sub-environment
        from a list, or drawn from ``np_random``; ``options`` are unused."""
        if seed is None:
            seeds = self._drawn_seeds()
        elif isinstance(seed, Sequence):
            if len(seed) != self.num_envs:
                raise ValueError(f"give one seed per sub-environment ({self.num_envs}), got {len(seed)}")
            seeds = [check_seed(s) for s in seed]
            super().reset(seed=seeds[0])
        else:
            first = check_seed(seed)
            seeds = [check_seed(first + e) for e in range(self.num_envs)]
            super().reset(seed=first)
        return self._start(seeds)

    def step(self, actions: Any) -> tuple[dict, np.ndarray, np.ndarray, np.ndarray, dict]:
        """One UAV step in every sub-environment (or the autoreset after a truncation)."""
        if not self._started:
            raise ValueError("call reset() before step()")
        if self._autoreset:
            observations, infos = self._start(self._drawn_seeds())
            zeros = np.zeros(self.num_envs, dtype=np.bool_)
            return observations, np.zeros(self.num_envs), zeros, zeros.copy(), infos
        a = np.asarray(actions)
        if a.shape != self.action_space.shape:
            raise ValueError(
                f"actions must have shape {self.action_space.shape} "
                f"(sub-environments{'' if self.team == 1 else ' × UAVs'}), got {a.shape}"
            )
        if not np.issubdtype(a.dtype, np.integer):
            raise ValueError(f"actions must be integers, got dtype {a.dtype}")
        flat = np.array(a, dtype=np.int64).reshape(-1)  # a copy: the log must not alias the caller's array
        images, vectors, stats = self._batch.step(flat)
        rewards, fire_miss, burning, missed, truncated, scores, t, own_miss, own_scores, false_flags, false_mean = stats
        self._log.append(flat)
        self._autoreset = bool(truncated.all())
        infos = self._infos(
            t=np.full(self.num_envs, t),
            fire_miss=fire_miss,
            score=scores,
            burning=burning,
            missed=missed,
            own_fire_miss=own_miss,
            own_score=own_scores,
            false_flags=false_flags,
            false_flags_mean=false_mean,
            **self._presence(),
        )
        return self._observations(images, vectors), rewards, np.zeros(self.num_envs, dtype=np.bool_), truncated, infos
