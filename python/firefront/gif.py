"""An episode of any policy as an animated GIF: the frames of ``render()`` (the picture of
``firefront render``: truth and belief side by side, see
:meth:`firefront.parallel.FirefrontParallelEnv.render`), encoded in Rust."""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Callable

from ._firefront import TEST_SEEDS
from ._firefront import write_gif as _encode_gif


def write_gif(
    policy: Any,
    path: str | os.PathLike,
    seed: int = TEST_SEEDS.start,
    every: int = 4,
    scale: int = 4,
    delay: int = 20,
    env: Any = None,
    **config: Any,
) -> Path:
    """Plays the episode ``seed`` with ``policy`` (a :class:`firefront.Policy`, acting on its
    own env, or a callable ``observations → actions``) and writes every ``every``-th frame
    (and the last), ``scale`` pixels per cell, ``delay`` hundredths of a second apart, to
    ``path``. The env is ``env``, else ``policy.env(**config)`` for a :class:`~firefront.Policy`,
    else ``parallel_env(**config)``."""
    from .parallel import FirefrontParallelEnv
    from .policy import Policy

    if every < 1:
        raise ValueError(f"every must be at least 1, got {every}")
    if env is None:
        extra = {"render_mode": "rgb_array", "render_scale": scale}
        env = policy.env(**config, **extra) if isinstance(policy, Policy) else FirefrontParallelEnv(**config, **extra)
    elif config:
        raise ValueError(f"give either env or its config ({', '.join(sorted(config))}), not both")
    act: Callable[[Mapping[str, Any]], Mapping[str, int]] = policy.bind(env) if isinstance(policy, Policy) else policy
    observations, _ = env.reset(seed=seed)
    frames = [env._sim.render(env.render_scale)]
    t = 0
    while env.agents:
        observations, *_ = env.step(act(observations))
        t += 1
        if t % every == 0 or not env.agents:
            frames.append(env._sim.render(env.render_scale))
    _encode_gif(str(path), frames, delay)
    return Path(path)
