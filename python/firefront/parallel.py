"""The multi-UAV team as a PettingZoo ``ParallelEnv`` (and, through PettingZoo's converter, an
``AECEnv``).

Agents are ``"uav_0" … "uav_{N-1}"``. All UAVs share the team reward (SPEC §4: cells newly
measured as burning). In the paper's world nothing terminates; every episode is truncated after
``length`` steps (320, paper preset), after which ``agents`` is empty until the next ``reset``.
Each step's ``infos[agent]`` holds ``t``, ``fire_miss`` (eq. 4, ``M_t``), ``score`` (eq. 5 so
far: the paper's score once truncated), ``burning``, ``missed``, ``own_fire_miss`` and
``own_score``, the same on each UAV's own map averaged over the UAVs (SPEC §8; equal to
``fire_miss`` and ``score`` with perfect communication), and ``false_flags`` and
``false_flags_mean``, the share of the cells flagged burning that have never burnt at this step
and its mean over the episode so far (SPEC §10; 0 when reports are the truth); ``reset`` infos
hold the episode ``seed``, which reproduces the episode in the Rust core and the CLI.

Restricted communication: ``comm_range``, ``comm_loss``, ``comm_relay`` (see
:mod:`firefront._config`); each UAV then observes its own map and only the teammates it
reaches (the ``present`` key of :mod:`firefront.spaces`). The uncertain world (SPEC §10) and
``scenario=PATH``: see :mod:`firefront._config`.

Team changes (SPEC §10: ``start_launch_interval`` above 0, ``loss_rate`` above 0):
``possible_agents`` is the whole team and ``agents`` the UAVs present, which alone act. A UAV
launched at step ``t`` joins: it is in ``agents`` and in the observations from the step before
(reward 0 in that step's dict: it did not act). A lost UAV leaves: the step in which it is lost
returns it with ``terminations[agent] = True`` (and its last observation), and it is gone from
``agents`` from then on. Actions given for absent agents are ignored. If every launched UAV is
lost before the next launch, ``step`` runs the simulator on (nobody acts, nothing is measured)
until a UAV is launched or the episode is truncated, so that ``agents`` is empty only once the
episode is over; the infos are then those of the last simulator step (``t`` tells).

Seeding: ``reset(seed=s)`` plays the simulator's episode ``s``; a ``reset()`` without a seed
draws the next episode seed from a generator seeded by the last explicit seed (or by fresh
entropy if there was none), so a seeded sequence of resets is reproducible.

Observations are ``{"image", "vector"}`` dicts, or one array per UAV with ``obs_format="flat"``
or ``"image"`` (see :mod:`firefront.spaces`). The env pickles and copies (``pickle``,
``copy.deepcopy``, cloudpickle) at any point, mid-episode included: see :mod:`firefront._replay`.
"""

from __future__ import annotations

import json
import operator
from collections.abc import Mapping
from typing import Any

import gymnasium
import numpy as np
from pettingzoo import ParallelEnv

from ._config import check_seed, config_json
from ._replay import Replayable
from .spaces import Layout, state_space


class FirefrontParallelEnv(Replayable, ParallelEnv):
    """A team of ``agents`` UAVs of type ``uav`` monitoring a wildfire (paper preset by default).

    Keyword arguments: ``render_mode`` (``None`` or ``"rgb_array"``), ``render_scale`` (pixels
    per cell of ``render()``), ``obs_format`` (``"dict"``, ``"flat"`` or ``"image"``, see
    :mod:`firefront.spaces`), and any config key of :mod:`firefront._config`
    (e.g. ``kappa=0.1, wind_max=0, d_sight=8, size=32, scales=[1, 4]``).
    """

    metadata = {"render_modes": ["rgb_array"], "name": "firefront_v0", "is_parallelizable": True, "render_fps": 2}

    def __init__(
        self,
        uav: str = "fixed-wing",
        agents: int = 3,
        render_mode: str | None = None,
        render_scale: int = 4,
        obs_format: str = "dict",
        **config: Any,
    ):
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self._config_json = config_json(uav=uav, agents=agents, **config)
        self._sim = self._new_core()
        self._episode: int | None = None
        self._log: list[list[int]] = []
        self._sim.render(render_scale)  # checks the scale now rather than at the first render
        self.render_mode = render_mode
        self.render_scale = render_scale
        self.config: dict[str, Any] = json.loads(self._sim.config_json())
        self.kind: str = self.config["uav"]["kind"]
        self.possible_agents: list[str] = [f"uav_{i}" for i in range(self._sim.agents)]
        self.agents: list[str] = []
        self._index = {a: i for i, a in enumerate(self.possible_agents)}
        self._n_actions = self._sim.n_actions
        self._passed: list[tuple[int, int]] = []  # (burning, missed) of steps run on without agents
        self._layout = Layout(self.config, self._sim.observation_shape, obs_format)
        self.observation_spaces = {a: self._layout.space for a in self.possible_agents}
        self.action_spaces = {a: gymnasium.spaces.Discrete(self._n_actions) for a in self.possible_agents}
        self.state_space = state_space(self.config)
        self._rng = np.random.default_rng()

    def observation_space(self, agent: str) -> gymnasium.spaces.Space:
        """``{"image": Box, "vector": Box}`` of one UAV, or its ``Box`` with ``obs_format``
        ``"flat"`` or ``"image"`` (see :mod:`firefront.spaces`)."""
        return self.observation_spaces[self._agent(agent)]

    def action_space(self, agent: str) -> gymnasium.spaces.Discrete:
        """``Discrete(2)`` (fixed-wing: bank left, right) or ``Discrete(4)`` (multi-copter: N, E, S, W)."""
        return self.action_spaces[self._agent(agent)]

    def _agent(self, agent: Any) -> str:
        if agent not in self._index:
            raise ValueError(f"unknown agent {agent!r}; the agents are {self.possible_agents}")
        return agent

    def _observations(self, images: np.ndarray, vectors: np.ndarray, agents: list[str] | None = None) -> dict:
        """The observations of ``agents`` (default: every UAV)."""
        # "dict": views into the step's fresh arrays, no copy.
        present = self._sim.reachable() if self._layout.present else None
        return {
            a: self._layout.encode(images[i], vectors[i], None if present is None else present[i])
            for i, a in enumerate(self.possible_agents)
            if agents is None or a in agents
        }

    def _present(self) -> list[str] | None:
        """The UAVs present now (they act in the next step); ``None`` in a world where no UAV
        can be absent."""
        presence = self._sim.presence()
        if presence is None:
            return None
        return [a for a, p in zip(self.possible_agents, presence) if p]

    def reset(self, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Starts an episode; ``options`` are accepted for API compatibility and unused."""
        if seed is not None:
            episode = check_seed(seed)
            self._rng = np.random.default_rng(episode)
        else:
            episode = int(self._rng.integers(0, 2**63))
        images, vectors = self._sim.reset(episode)
        self._episode, self._log, self._passed = episode, [], []
        present = self._present()
        self.agents = self.possible_agents[:] if present is None else present
        return self._observations(images, vectors, present), {a: {"seed": episode} for a in self.agents}

    def _joint_action(self, actions: Any) -> list[int]:
        if not self.agents:
            raise ValueError("the episode is over (all agents are truncated): call reset() before step()")
        if not isinstance(actions, Mapping):
            raise ValueError(f"actions must be a dict {{agent: action}}, got {type(actions).__name__}")
        unknown = [a for a in actions if a not in self._index]
        if unknown:
            raise ValueError(f"unknown agent(s) {unknown} in actions; the agents are {self.possible_agents}")
        missing = [a for a in self.agents if a not in actions]
        if missing:
            raise ValueError(f"missing actions for {missing}: every live agent needs one")
        joint = []
        live = set(self.agents)
        for a in self.possible_agents:
            if a not in live:  # absent (SPEC §10): the simulator ignores its action
                joint.append(0)
                continue
            value = actions[a]
            try:
                action = operator.index(value)
            except TypeError:
                raise ValueError(f"the action of {a} must be an integer, got {value!r}") from None
            if not 0 <= action < self._n_actions:
                raise ValueError(
                    f"action {action} of {a} is out of range: a {self.kind} UAV has actions 0..{self._n_actions}"
                )
            joint.append(action)
        return joint

    def step(self, actions: dict[str, int]) -> tuple[dict, dict, dict, dict, dict]:
        """One UAV step for the whole team; returns observations, rewards, terminations,
        truncations and infos, one entry per agent that acted or joined (see the module docs)."""
        joint = self._joint_action(actions)
        images, vectors, stats = self._sim.step(joint)
        self._log.append(joint)
        self._passed = []
        present = self._present()
        if present is None:
            agents = self.possible_agents
            observations = self._observations(images, vectors)
            rewards = dict.fromkeys(agents, float(stats[1]))
            terminations = dict.fromkeys(agents, False)
        else:
            acting = set(self.agents)
            total = float(stats[1])
            while not present and not stats[5]:  # nobody left to act before the next launch
                self._passed.append((stats[2], stats[3]))
                idle = [0] * len(self.possible_agents)
                images, vectors, stats = self._sim.step(idle)
                self._log.append(idle)
                total += stats[1]
                present = self._present() or []
            now = set(present)
            agents = [a for a in self.possible_agents if a in acting or a in now]
            observations = self._observations(images, vectors, agents)
            rewards = {a: total if a in acting else 0.0 for a in agents}
            terminations = {a: a not in now for a in agents}
        t, _, burning, missed, fire_miss, truncated, score, own_miss, own_score, false_flags, false_mean = stats
        truncations = dict.fromkeys(agents, truncated)
        info = {"t": t, "fire_miss": fire_miss, "score": score, "burning": burning, "missed": missed}
        info |= {"own_fire_miss": own_miss, "own_score": own_score}
        info |= {"false_flags": false_flags, "false_flags_mean": false_mean}
        infos = {a: dict(info) for a in agents}
        if truncated:
            self.agents = []
        elif present is not None:
            self.agents = present
        return observations, rewards, terminations, truncations, infos

    def state(self) -> np.ndarray:
        """Global state: belief and coverage of every cell, then ``[x, y, ψ, φ]`` per UAV."""
        return self._sim.state()

    def poses(self) -> np.ndarray:
        """UAV poses, one row ``[x, y, ψ, φ]`` per UAV (cells, radians), in float64."""
        return self._sim.poses()

    def render(self) -> np.ndarray | None:
        """In ``rgb_array`` mode the picture ``firefront render`` draws (uint8 RGB, north up):
        the truth and the team's belief side by side (``(2 · width + 1) · scale`` pixels wide),
        the UAVs with their sensor range and last 20 positions, a title bar (step, last M_t,
        score) and a legend; ``None`` (with a warning) without a render mode."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; create the env with render_mode='rgb_array'")
            return None
        return self._sim.render(self.render_scale)

    def close(self) -> None:
        """Nothing to release."""

    @property
    def score(self) -> float:
        """The score (eq. 5) of the current episode so far."""
        return self._sim.score

    @property
    def false_flags(self) -> float:
        """The false flags (SPEC §10) of the current episode so far: the mean over its steps of
        the share of flagged cells that have never burnt (0 when reports are the truth)."""
        return self._sim.false_flags
