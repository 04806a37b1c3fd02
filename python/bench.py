"""Benchmark: UAV-team steps per second of the Python environments against the Rust core alone.

Scenario: 3 fixed-wing UAVs, paper preset (100 × 100 grid, 2 × 100 × 100 image observations
rendered for every UAV at every step). The same random joint actions, prepared beforehand so
that no policy is timed, are played

- through ``firefront.parallel_env`` (a Python loop of ``step(dict)`` calls), and by
  ``_firefront.bench_env``, the same loop in Rust over one ``Env`` with no Python inside;
- through ``firefront.vector_env(num_envs, agents=3)`` (one ``step(array)`` per batch step), and
  by ``_firefront.bench_batch``, the same ``EnvBatch`` loop in Rust.

Both sides reset whenever the episodes end (every 320 steps) and render every observation.
Each measurement is repeated, Python and Rust runs interleaved, and the fastest run of each
kept (the numbers are meant for a quiet machine; on a loaded one they vary from run to run).
Overhead = Python time / Rust time − 1.

    .venv/bin/python python/bench.py [--steps 3200] [--envs 8] [--threads 0] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

# This script sits next to the package's Python sources, which lack the compiled core: import
# the installed package (scripts/test-python.sh or `pip install ./python`) instead.
sys.path = [p for p in sys.path if Path(p or ".").resolve() != Path(__file__).resolve().parent]

import firefront  # noqa: E402
from firefront import _firefront  # noqa: E402
from firefront._config import config_json  # noqa: E402


def parallel_seconds(steps: int, seed: int, actions: np.ndarray) -> float:
    env = firefront.parallel_env(uav="fixed-wing", agents=3)
    joint = [dict(zip(env.possible_agents, map(int, row))) for row in actions]
    start = time.perf_counter()
    episode = seed
    env.reset(seed=episode)
    for a in joint:
        env.step(a)
        if not env.agents:
            episode += 1
            env.reset(seed=episode)
    return time.perf_counter() - start


def vector_seconds(num_envs: int, threads: int, seed: int, actions: np.ndarray) -> float:
    envs = firefront.vector_env(num_envs=num_envs, uav="fixed-wing", agents=3, threads=threads)
    start = time.perf_counter()
    envs.reset(seed=seed)
    done = 0
    while done < len(actions):
        *_, infos = envs.step(actions[done])
        done += "t" in infos  # the autoreset step after a truncation simulates nothing
    return time.perf_counter() - start


def fastest(repeat: int, python, rust) -> tuple[float, float]:
    """The fastest of ``repeat`` runs of each, interleaved so that both see the same load."""
    times = [(python(), rust()) for _ in range(repeat)]
    return min(t[0] for t in times), min(t[1] for t in times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=3200, help="UAV-team steps per measurement (single env)")
    parser.add_argument("--envs", type=int, default=8, help="environments of the vector env")
    parser.add_argument("--batch-steps", type=int, default=1000, help="batch steps per measurement (vector env)")
    parser.add_argument("--threads", type=int, default=0, help="Rust threads of the vector env (0: one per core)")
    parser.add_argument("--repeat", type=int, default=5, help="runs of each measurement; the fastest counts")
    parser.add_argument("--seed", type=int, default=1)
    args = parser.parse_args()
    rng = np.random.default_rng(0)
    cfg = config_json(uav="fixed-wing", agents=3)

    single = rng.integers(0, 2, size=(args.steps, 3))
    py, rust = fastest(
        args.repeat,
        lambda: parallel_seconds(args.steps, args.seed, single),
        lambda: _firefront.bench_env(cfg, args.seed, single),
    )
    print(
        f"parallel_env  : {args.steps / py:9.0f} steps/s   Rust Env     : {args.steps / rust:9.0f} steps/s   "
        f"overhead {py / rust - 1:+.1%}"
    )

    batch = rng.integers(0, 2, size=(args.batch_steps, args.envs, 3))
    flat = batch.reshape(args.batch_steps, -1)
    py, rust = fastest(
        args.repeat,
        lambda: vector_seconds(args.envs, args.threads, args.seed, batch),
        lambda: _firefront.bench_batch(cfg, args.envs, args.threads, args.seed, flat),
    )
    team_steps = args.batch_steps * args.envs
    print(
        f"vector_env({args.envs}) : {team_steps / py:9.0f} steps/s   Rust EnvBatch: {team_steps / rust:9.0f} steps/s   "
        f"overhead {py / rust - 1:+.1%}"
    )


if __name__ == "__main__":
    main()
