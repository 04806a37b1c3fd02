"""One UAV alone as a Gymnasium ``Env``: the setting in which the paper trains MSTA (a single
agent whose network is then copied to every UAV of a team).

Observations are ``{"image", "vector"}`` of that UAV (see :mod:`firefront.spaces`), actions
``Discrete(2)`` (fixed-wing) or ``Discrete(4)`` (multi-copter). The episode is truncated after
``length`` steps; it terminates (``terminated=True``) only when the UAV is lost (SPEC §10,
``loss_rate`` above 0), never in the paper's world. ``info`` holds ``t``, ``fire_miss``,
``score``, ``burning``, ``missed``, ``own_fire_miss`` and ``own_score`` (SPEC §8: the UAV's own
map, which alone is the team's, so the same values), ``false_flags`` and ``false_flags_mean``
(SPEC §10, as for :mod:`firefront.parallel`) after a step, the episode ``seed`` after a reset.
Seeding follows
Gymnasium: ``reset(seed=s)`` seeds ``np_random`` and plays the simulator's episode ``s``; a
``reset()`` without a seed plays an episode seed drawn from ``np_random``.

``obs_format="flat"`` or ``"image"`` gives one array instead of the dict (see
:mod:`firefront.spaces`). The env pickles and copies at any point, mid-episode included (see
:mod:`firefront._replay`).
"""

from __future__ import annotations

import json
import operator
from typing import Any

import gymnasium
import numpy as np

from ._config import check_seed, config_json
from ._replay import Replayable
from .spaces import Layout


class FirefrontEnv(Replayable, gymnasium.Env):
    """A single UAV of type ``uav`` (paper preset by default); keyword arguments as for
    :class:`firefront.parallel.FirefrontParallelEnv`, except that the team size is 1."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 2}

    def __init__(
        self,
        uav: str = "fixed-wing",
        render_mode: str | None = None,
        render_scale: int = 4,
        obs_format: str = "dict",
        **config: Any,
    ):
        if config.get("agents", 1) != 1:
            raise ValueError(
                f"gym_env is the single-UAV environment (agents=1), got agents={config['agents']}; "
                "use parallel_env or vector_env(agents=...) for teams"
            )
        config.pop("agents", None)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise ValueError(f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}")
        self._config_json = config_json(uav=uav, agents=1, **config)
        self._sim = self._new_core()
        self._episode: int | None = None
        self._log: list[list[int]] = []
        self._sim.render(render_scale)  # checks the scale now rather than at the first render
        self.render_mode = render_mode
        self.render_scale = render_scale
        self.config: dict[str, Any] = json.loads(self._sim.config_json())
        self.kind: str = self.config["uav"]["kind"]
        self._layout = Layout(self.config, self._sim.observation_shape, obs_format)
        self.observation_space = self._layout.space
        self.action_space = gymnasium.spaces.Discrete(self._sim.n_actions)
        self._over = True

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[dict, dict]:
        """Starts an episode; ``options`` are accepted for API compatibility and unused."""
        episode = check_seed(seed) if seed is not None else None
        super().reset(seed=seed)
        if episode is None:
            episode = int(self.np_random.integers(0, 2**63))
        images, vectors = self._sim.reset(episode)
        self._episode, self._log = episode, []
        self._over = False
        return self._layout.encode(images[0], vectors[0]), {"seed": episode}

    def step(self, action: int) -> tuple[dict, float, bool, bool, dict]:
        """One UAV step."""
        if self._over:
            raise ValueError("the episode is over (truncated, or the UAV lost) or not started: call reset() first")
        try:
            a = operator.index(action)
        except TypeError:
            raise ValueError(f"the action must be an integer, got {action!r}") from None
        if not 0 <= a < self.action_space.n:
            raise ValueError(f"action {a} is out of range: a {self.kind} UAV has actions 0..{self.action_space.n}")
        images, vectors, stats = self._sim.step([a])
        t, reward, burning, missed, fire_miss, truncated, score, own_miss, own_score, false_flags, false_mean = stats
        self._log.append([a])
        presence = self._sim.presence()
        terminated = presence is not None and not presence[0]  # the UAV is lost (SPEC §10)
        self._over = truncated or terminated
        info = {"t": t, "fire_miss": fire_miss, "score": score, "burning": burning, "missed": missed}
        info |= {"own_fire_miss": own_miss, "own_score": own_score}
        info |= {"false_flags": false_flags, "false_flags_mean": false_mean}
        return self._layout.encode(images[0], vectors[0]), float(reward), terminated, truncated, info

    def render(self) -> np.ndarray | None:
        """The picture ``firefront render`` draws (see
        :meth:`firefront.parallel.FirefrontParallelEnv.render`) in ``rgb_array`` mode; ``None``
        otherwise."""
        if self.render_mode is None:
            gymnasium.logger.warn("render() called without a render_mode; create the env with render_mode='rgb_array'")
            return None
        return self._sim.render(self.render_scale)

    def poses(self) -> np.ndarray:
        """The UAV's pose ``[[x, y, ψ, φ]]`` (cells, radians), float64."""
        return self._sim.poses()
