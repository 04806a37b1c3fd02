"""Trained teams and the baselines as policies, and the paper's Table 5 protocol from Python.

- :func:`load_policy`: a model directory (``models/…``, a training run's ``model/`` or
  ``best-model/``) as a :class:`Policy` on the native Rust network inside the wheel: no
  libtorch, no ``torch`` import;
- :func:`heuristic_policy`, :func:`random_policy`, :func:`still_policy`: the baselines of
  ``firefront eval --policy heuristic | random | still``, with the same interface;
- :func:`evaluate`: Table 5's protocol (All / Best / Interm. / Worst over the test seeds, the
  95 % bootstrap interval of All, the mean fire-miss curve). A :class:`Policy` runs in Rust on
  worker threads, exactly as ``firefront eval --json`` does (same numbers); any other callable
  from an observation dict to an action dict (an SB3 or RLlib agent, see docs/python.md) is
  stepped from Python, one episode after the other.

A :class:`Policy` acts on the team of a :class:`~firefront.parallel.FirefrontParallelEnv`:
``policy.act(observations, env)`` takes that env's observation dict (all agents, in any
``obs_format``) and returns the greedy action dict. It needs the env as well as the
observations because a trained network's vector input holds the UAVs' poses (its pose and
forest-centre features, see docs/learning.md), which the observations do not carry, and the
heuristic steers by the team's belief map; ``policy.bind(env)`` is the plain callable
``observations → actions``.
"""

from __future__ import annotations

import json
import os
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable

import numpy as np

from . import _firefront
from ._config import config_json, keyword_arguments, scenario_name
from ._firefront import TEST_SEEDS

__all__ = [
    "Evaluation",
    "Policy",
    "evaluate",
    "heuristic_policy",
    "load_policy",
    "random_policy",
    "rllib_policy",
    "sb3_policy",
    "still_policy",
]


def _env_of(env: Any) -> Any:
    """The parallel env a policy acts on; ``ValueError`` for anything else."""
    from .parallel import FirefrontParallelEnv

    if not isinstance(env, FirefrontParallelEnv):
        raise ValueError(
            f"a policy acts on a firefront.parallel_env (its team and state), got {type(env).__name__}: "
            "pass the env the observations came from"
        )
    return env


def _arrays(observations: Mapping[str, Any], env: Any) -> tuple[np.ndarray, np.ndarray]:
    """The team's ``(images [N, C, S, S], vectors [N, V])`` from an observation dict of ``env``;
    a UAV that is absent (SPEC §10) and has no observation there gets zeros (it does not act)."""
    if not isinstance(observations, Mapping):
        raise ValueError(f"observations must be a dict {{agent: observation}}, got {type(observations).__name__}")
    present = env._present()
    required = env.possible_agents if present is None else present
    missing = [a for a in required if a not in observations]
    if missing:
        raise ValueError(f"observations lack the agent(s) {missing}: a policy acts for the whole team")
    c, s, v = env._sim.observation_shape
    images = np.zeros((len(env.possible_agents), c, s, s), np.float32)
    vectors = np.zeros((len(env.possible_agents), v), np.float32)
    for i, a in enumerate(env.possible_agents):
        if a in observations:
            images[i], vectors[i] = env._layout.decode(observations[a])
    return images, vectors


class Policy:
    """A trained model on the native network, or a built-in baseline, acting in Rust.

    Metadata: :attr:`name`, :attr:`method` (``"msta"``, ``"vdn"``, … or ``None`` for a
    baseline), :attr:`uav` (the UAV type it was trained for), :attr:`trained_agents`,
    :attr:`team_sizes` (``None``: any team; else the one team it serves), :attr:`observation`
    (the observation config ``{"size", "scales"}`` it needs), :attr:`config` (the whole
    training config) and :attr:`members` (an ensemble's training seeds, whose Q-values the team
    averages: ``firefront ensemble``; 1 for a single model, 0 for a baseline).
    """

    def __init__(self, core: Any):
        self._core = core
        self.name: str = core.name
        self.config: dict[str, Any] | None = json.loads(core.config_json) if core.config_json else None
        cfg = self.config
        self.method: str | None = cfg["method"] if cfg else None
        self.uav: str | None = cfg["env"]["uav"]["kind"] if cfg else None
        self.trained_agents: int | None = cfg["env"]["uav"]["agents"] if cfg else None
        self.observation: dict[str, Any] | None = cfg["env"]["observation"] if cfg else None
        self.team_sizes: tuple[int, ...] | None = None if core.any_team_size else (self.trained_agents,)
        self.members: int = core.members

    def __repr__(self) -> str:
        return f"<firefront.Policy {self.name}>"

    def serves(self, agents: int) -> bool:
        """Whether the policy acts for a team of ``agents`` UAVs."""
        return self.team_sizes is None or agents in self.team_sizes

    def env_config(self, **overrides: Any) -> dict[str, Any]:
        """The keyword arguments of the env to run this policy in: the paper preset with
        ``overrides``, and a model's UAV type, observation config, belief rule where it has one
        (``[act] belief``) and (unless ``agents`` is given) its trained team for a team model;
        ``ValueError`` if they do not fit. With a ``scenario``, the ``overrides`` themselves (the
        scenario among them, so that its per-episode ranges stay ranges) with the UAV type,
        team, observation and belief rule deployed."""
        nested = json.loads(self._core.deployment_config(config_json(**overrides)))
        if "scenario" not in overrides:
            return keyword_arguments(nested)
        u, o = nested["uav"], nested["observation"]
        # The belief rule too: a model's [act] belief replaces the world's.
        belief = nested.get("sensor", {}).get("belief", "last")
        deployed = {"uav": u["kind"], "agents": u["agents"], "size": o["size"], "scales": o["scales"], "belief": belief}
        return {**overrides, **deployed}

    def env(self, **overrides: Any) -> Any:
        """The ``parallel_env`` this policy runs in (see :meth:`env_config`), e.g.
        ``policy.env(agents=5, render_mode="rgb_array")``."""
        from .parallel import FirefrontParallelEnv

        extra = {k: overrides.pop(k) for k in ("render_mode", "render_scale", "obs_format") if k in overrides}
        return FirefrontParallelEnv(**self.env_config(**overrides), **extra)

    def check(self, env: Any) -> None:
        """``ValueError`` naming the mismatch (UAV type, observation config, team size) if
        ``env`` does not fit the policy."""
        self._core.check(_env_of(env)._sim)

    def act(self, observations: Mapping[str, Any], env: Any) -> dict[str, int]:
        """The greedy action of every UAV from the team's ``observations`` of ``env`` (the
        dict ``reset``/``step`` returned, any ``obs_format``)."""
        env = _env_of(env)
        images, vectors = _arrays(observations, env)
        actions = self._core.act(env._sim, images, vectors)
        return dict(zip(env.possible_agents, actions))

    def bind(self, env: Any) -> Callable[[Mapping[str, Any]], dict[str, int]]:
        """``observations → actions`` on ``env``: the policy as a plain callable."""
        self.check(env)
        return lambda observations: self.act(observations, env)

    def _passes(self, observations: Mapping[str, Any], env: Any) -> list[tuple]:
        env = _env_of(env)
        images, vectors = _arrays(observations, env)
        return self._core.forward_passes(env._sim, images, vectors)

    def q_values(self, observations: Mapping[str, Any], env: Any) -> np.ndarray:
        """The Q-values behind :meth:`act`: ``[N, |A|]``, one row per UAV, or for a JOINT model
        ``[|A|^N]``, one per joint action (``ValueError`` for a baseline). :meth:`act` takes each
        row's argmax, or with the model's ``[act] spread`` (``config["act"]``) the best action
        that keeps the UAV's next cell away from the earlier UAVs' (crates/learn/src/method/spread.rs)."""
        passes = self._passes(observations, env)
        q = np.concatenate([p[4] for p in passes])
        return q if self._core.joint else q.reshape(len(env.possible_agents), -1)

    def network_inputs(self, observations: Mapping[str, Any], env: Any) -> list[dict[str, np.ndarray]]:
        """What the network(s) see for these observations, as the ONNX export's inputs: one
        ``{"network", "image" [rows, C, S, S], "vector" [rows, V]}`` per forward pass (one pass
        over the team for a shared network, one per UAV for INDI, one joint row for JOINT)."""
        (c, s, _), v, _ = self._core.network_shape
        return [
            {"network": net, "image": img.reshape(rows, c, s, s), "vector": vec.reshape(rows, v)}
            for net, rows, img, vec, _ in self._passes(observations, env)
        ]

    def export_onnx(self, path: str | os.PathLike, agent: int = 0) -> Path:
        """Writes the Q-network (agent network ``agent``: an INDI model has one per UAV) as an
        ONNX file, as ``firefront export --onnx``; returns the path. ``ValueError`` for an
        ensemble: export one of its members."""
        self._core.export_onnx(str(path), agent)
        return Path(path)


def load_policy(path: str | os.PathLike, spread: int | None | str = "model", belief: str = "model") -> Policy:
    """The model directory at ``path`` (or its ``model.safetensors``) as a :class:`Policy` on
    the native network; ``ValueError`` names what is missing or wrong.

    ``spread`` is how the team acts, a deployment choice that leaves the network as trained:
    ``"model"`` (the default) the config's ``[act] spread``, ``None`` each UAV's argmax (the
    paper's), an integer ``R`` spreading at separation ``R`` cells (``firefront eval --spread``).

    ``belief`` is the team's belief rule where it is deployed (SPEC §10; ``firefront eval
    --belief``): ``"model"`` (the default) the config's ``[act] belief``, ``"world"`` the
    environment's ``sensor.belief``, ``"last"`` or ``"bayes"``. :meth:`Policy.env_config`,
    :meth:`Policy.env` and :func:`evaluate` apply it."""
    rule = None if belief == "model" else belief  # the core checks the name
    if spread == "model":
        return Policy(_firefront.RustPolicy.load(str(path), False, None, rule))
    if spread is not None and (isinstance(spread, bool) or not isinstance(spread, int) or spread < 0):
        raise ValueError(f'spread must be "model", None or a separation in cells, got {spread!r}')
    return Policy(_firefront.RustPolicy.load(str(path), True, spread, rule))


def heuristic_policy() -> Policy:
    """The front-following heuristic (``firefront eval --policy heuristic``)."""
    return Policy(_firefront.RustPolicy.builtin("heuristic"))


def oracle_policy() -> Policy:
    """The perfect-information reference (``firefront eval --policy oracle``): the heuristic's
    rule acting on the truth (the true fire, true positions, every present teammate, no sensing
    error), what knowledge alone buys beside the heuristic (SPEC §10)."""
    return Policy(_firefront.RustPolicy.builtin("oracle"))


def random_policy() -> Policy:
    """Uniform random actions drawn from each episode seed's policy stream, so that an episode
    replays exactly and :func:`evaluate` equals ``firefront eval --policy random``."""
    return Policy(_firefront.RustPolicy.builtin("random"))


def still_policy() -> Policy:
    """Hold position as well as the UAV allows (``firefront eval --policy still``)."""
    return Policy(_firefront.RustPolicy.builtin("still"))


def sb3_policy(model: Any, deterministic: bool = True) -> Callable[[Mapping[str, Any]], dict[str, int]]:
    """A Stable-Baselines3 model trained on one UAV's observation (a shared policy, e.g. through
    SuperSuit) as a team policy for :func:`evaluate`: every UAV's action from
    ``model.predict`` on its own observation, in one batched call."""

    def act(observations: Mapping[str, Any]) -> dict[str, int]:
        agents = list(observations)
        first = observations[agents[0]]
        if isinstance(first, Mapping):
            batch: Any = {k: np.stack([observations[a][k] for a in agents]) for k in first}
        else:
            batch = np.stack([observations[a] for a in agents])
        actions, _ = model.predict(batch, deterministic=deterministic)
        return {a: int(x) for a, x in zip(agents, np.asarray(actions).reshape(-1))}

    act.__name__ = f"sb3:{type(model).__name__}"
    return act


def rllib_policy(module: Any) -> Callable[[Mapping[str, Any]], dict[str, int]]:
    """An RLlib ``RLModule`` (new API stack; e.g. ``algo.get_module("shared")``) trained with a
    shared policy as a team policy for :func:`evaluate`: the greedy action of
    ``module.forward_inference`` for every UAV's observation, in one batch (needs torch, as
    RLlib's torch modules do)."""
    import torch

    def act(observations: Mapping[str, Any]) -> dict[str, int]:
        agents = list(observations)
        batch = torch.as_tensor(np.stack([np.asarray(observations[a], np.float32) for a in agents]))
        with torch.no_grad():
            logits = module.forward_inference({"obs": batch})["action_dist_inputs"]
        return {a: int(x) for a, x in zip(agents, logits.argmax(dim=-1).tolist())}

    act.__name__ = f"rllib:{type(module).__name__}"
    return act


@dataclass
class Evaluation:
    """A policy's evaluation (``firefront eval --json``'s fields): Table 5's row (:attr:`all`,
    :attr:`best`, :attr:`intermediate`, :attr:`worst`; lower is better), :attr:`interval` (the
    95 % percentile bootstrap interval of All, as ``firefront report``'s), the per-episode
    :attr:`scores` in :attr:`seeds` order, the per-episode :attr:`own_scores` (SPEC §8) and
    :attr:`false_flags` (SPEC §10: the mean over the episode's steps of the share of flagged
    cells that have never burnt) with their mean :attr:`false_flags_mean`, the per-step means over
    the episodes, and :attr:`scenario`, the scenario file's name (``None`` without one)."""

    policy: str
    uav: str
    agents: int
    seeds: list[int]
    scores: list[float]
    returns: list[int]
    all: float
    best: float
    intermediate: float
    worst: float
    interval: tuple[float, float]
    fire_miss_mean: list[float]
    fire_miss_sd: list[float]
    burning_mean: list[float]
    missed_mean: list[float]
    seconds: float
    own_scores: list[float]
    false_flags: list[float]
    false_flags_mean: float
    scenario: str | None
    report: dict[str, Any] = field(repr=False)

    def __str__(self) -> str:
        lo, hi = self.interval
        where = f" in {self.scenario}" if self.scenario else ""
        flags = f", false flags {self.false_flags_mean:.3f}" if self.false_flags_mean > 0 else ""
        return (
            f"{self.policy}, {self.agents} {self.uav} UAV(s){where}, {len(self.seeds)} episode(s): All {self.all:.3f} "
            f"[{lo:.3f}, {hi:.3f}], Best {self.best:.3f}, Interm. {self.intermediate:.3f}, Worst {self.worst:.3f}"
            f"{flags}"
        )


def _evaluation(report: dict[str, Any], uav: str, agents: int, scenario: str | None) -> Evaluation:
    if scenario is not None:
        report["scenario"] = scenario  # as `firefront eval --json` names it
    s = report["summary"]
    return Evaluation(
        policy=report["policy"],
        uav=uav,
        agents=agents,
        seeds=report["seeds"],
        scores=report["scores"],
        returns=report["returns"],
        all=s["all"],
        best=s["best"],
        intermediate=s["intermediate"],
        worst=s["worst"],
        interval=tuple(report["interval"]),
        fire_miss_mean=report["fire_miss_mean"],
        fire_miss_sd=report["fire_miss_sd"],
        burning_mean=report["burning_mean"],
        missed_mean=report["missed_mean"],
        seconds=report["seconds"],
        own_scores=report["own_scores"],
        false_flags=report["false_flags"],
        false_flags_mean=report["false_flags_mean"],
        scenario=scenario,
        report=report,
    )


def _progress(done: int, total: int, start: float) -> None:
    width = 30
    filled = width * done // total
    rate = done / max(time.perf_counter() - start, 1e-9)
    sys.stderr.write(f"\reval [{'=' * filled}{' ' * (width - filled)}] {done}/{total} episodes {rate:.2f}/s")
    if done == total:
        sys.stderr.write("\n")
    sys.stderr.flush()


def evaluate(
    policy: Policy | Callable[[Mapping[str, Any]], Mapping[str, int]],
    uav: str | None = None,
    agents: int | None = None,
    episodes: int = 100,
    first_seed: int = TEST_SEEDS.start,
    threads: int | None = None,
    progress: bool | None = None,
    name: str | None = None,
    env: Any = None,
    scenario: str | os.PathLike | None = None,
    **config: Any,
) -> Evaluation:
    """Runs ``policy`` for ``episodes`` episodes of seeds ``first_seed …`` (default: the test
    seeds, never used in training) and summarises the scores as paper Table 5 does.

    ``policy`` is a :class:`Policy` (run in Rust on ``threads`` worker threads, default one per
    core; for the same policy and seeds the numbers equal ``firefront eval --json``'s) or any
    callable from an observation dict to an action dict (stepped from Python with a progress
    bar on stderr, ``progress`` defaulting to whether stderr is a terminal; ``name`` names it
    in the report). ``env``, a ``parallel_env``, is the scenario (for a callable: the env it
    steps, e.g. the one a ``policy.bind(env)`` reads); without it ``uav``, ``agents`` and
    ``config`` (keyword arguments of the env) give it, and a trained model brings its UAV type
    and observation config, and a team model its team size unless ``agents`` is given.
    ``scenario``, the path of a scenario file (SPEC §10, e.g. ``scenarios/sensing.toml``), is
    applied as ``firefront eval --scenario`` applies it: over the paper preset, ``config`` on
    top; for a :class:`Policy` the numbers then equal that command's on the same seeds.
    ``ValueError`` for a world the policy does not fit.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be at least 1, got {episodes}")
    if not 0 <= first_seed <= 2**64 - episodes:
        raise ValueError(f"first_seed {first_seed} + episodes {episodes} leaves the seed range [0, 2**64)")
    seeds = list(range(first_seed, first_seed + episodes))
    world = dict(config)
    if uav is not None:
        world["uav"] = uav
    if agents is not None:
        world["agents"] = agents
    if scenario is not None:
        world["scenario"] = scenario
    if isinstance(policy, Policy):
        if threads is not None and threads < 1:
            raise ValueError(f"threads must be at least 1, got {threads}")
        if env is not None:
            if world:
                raise ValueError(f"give either env or its config ({', '.join(sorted(world))}), not both")
            policy.check(env)
            cfg = env._config_json  # the env's own overrides: a scenario's ranges included
        else:
            cfg = config_json(**world)
        report = json.loads(_firefront.evaluate(policy._core, cfg, seeds, threads or (os.cpu_count() or 1)))
        env_cfg = json.loads(policy._core.deployment_config(cfg))["uav"]
        return _evaluation(report, env_cfg["kind"], env_cfg["agents"], scenario_name(cfg))
    if not callable(policy):
        raise ValueError(f"policy must be a firefront.Policy or a callable observations → actions, got {policy!r}")
    from .parallel import FirefrontParallelEnv

    if env is None:
        world.setdefault("uav", "fixed-wing")
        world.setdefault("agents", 3)
        env = FirefrontParallelEnv(**world)
    elif world:
        raise ValueError(f"give either env or its config ({', '.join(sorted(world))}), not both")
    env = _env_of(env)
    show = sys.stderr.isatty() if progress is None else progress
    scores, returns, burning, missed, own_scores, false_flags = [], [], [], [], [], []
    start = time.perf_counter()
    for k, seed in enumerate(seeds):
        observations, _ = env.reset(seed=seed)
        b, m, ret = [], [], 0
        while env.agents:
            observations, rewards, _, _, infos = env.step(policy(observations))
            info = next(iter(infos.values()))
            for passed in env._passed:  # steps the env ran on while no UAV was present
                b.append(passed[0])
                m.append(passed[1])
            b.append(info["burning"])
            m.append(info["missed"])
            ret += int(max(rewards.values()))  # the team reward (0 for a UAV that joined)
        scores.append(env.score)
        own_scores.append(env._sim.own_score)
        false_flags.append(env.false_flags)
        returns.append(ret)
        burning.append(b)
        missed.append(m)
        if show:
            _progress(k + 1, len(seeds), start)
    label = name or getattr(policy, "__name__", None) or type(policy).__name__
    seconds = time.perf_counter() - start
    report = json.loads(
        _firefront.episodes_report(label, seeds, scores, returns, burning, missed, own_scores, false_flags, seconds)
    )
    return _evaluation(report, env.kind, len(env.possible_agents), scenario_name(env._config_json))
