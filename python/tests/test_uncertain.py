"""The uncertain world (SPEC §10) from Python: every §10 key as a keyword argument, ``scenario=``
(the public suite in scenarios/, bad keys as ``ValueError``), the false flags in the infos and
reports, team changes (PettingZoo agents leaving and joining, the Gymnasium env terminating on
a loss, the vector env's presence mask), and ``evaluate(..., scenario=...)`` against
``firefront eval --scenario``."""

from __future__ import annotations

import json
import pickle
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from pettingzoo.test import api_test, parallel_api_test
from test_config import OVERRIDES
from test_rust_equality import cli_binary

import firefront
from firefront import _firefront

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = sorted((ROOT / "scenarios").glob("*.toml"))
TEAM_CHANGES = {"start_mode": "base", "start_launch_interval": 5, "loss_rate": 0.01}

# A value other than the default for every SPEC §10 key, valid together (test_config.py's).
SPEC10 = {k: v for k, v in OVERRIDES.items() if k in list(OVERRIDES)[list(OVERRIDES).index("detection") :]}


def _toml(path: Path) -> dict:
    if sys.version_info < (3, 11):
        pytest.skip("reading TOML needs Python 3.11 (tomllib)")
    import tomllib

    return tomllib.loads(path.read_text())


def _play(env, seed, steps=None, rng_seed=0):
    """One episode (or ``steps`` steps) of uniform random actions for the agents present;
    returns every step's returns."""
    rng = np.random.default_rng(rng_seed)
    observations, infos = env.reset(seed=seed)
    out = [(observations, None, None, None, infos)]
    k = 0
    while env.agents and (steps is None or k < steps):
        n = env.action_space(env.possible_agents[0]).n
        out.append(env.step({a: int(rng.integers(n)) for a in env.agents}))
        k += 1
    return out


def test_every_spec10_key_is_a_keyword_and_reaches_the_config():
    keys = firefront.CONFIG_KEYS
    assert set(SPEC10) <= set(keys)
    for key in SPEC10:
        section, field = keys[key]
        assert firefront.PAPER_PRESET[section][field] is not None
    for make in (firefront.parallel_env, firefront.gym_env, lambda **kw: firefront.vector_env(num_envs=2, **kw)):
        env = make(**SPEC10)
        for key, value in SPEC10.items():
            section, field = keys[key]
            assert env.config[section][field] == value, key


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_the_wrappers_equal_the_rust_core_in_an_uncertain_world(uav):
    """Every source of SPEC §10 but team changes on (a fixed team keeps the action table
    simple): the parallel env's rewards, fire misses, false flags and last observations equal
    the pure Rust rollout's for the same seed and actions, bit for bit."""
    kw = {k: v for k, v in SPEC10.items() if k not in ("loss_rate", "start_launch_interval")}
    env = firefront.parallel_env(uav=uav, length=60, **kw)
    rng = np.random.default_rng(5)
    actions = rng.integers(env.action_space("uav_0").n, size=(60, 3))
    env.reset(seed=21)
    infos = []
    for row in actions:
        observations, rewards, _, _, info = env.step(dict(zip(env.agents, row.tolist())))
        infos.append((rewards["uav_0"], info["uav_0"]))
    rust = _firefront.rollout(env._config_json, 21, actions)
    assert [r for r, _ in infos] == rust["rewards"].tolist()
    assert [i["fire_miss"] for _, i in infos] == rust["fire_miss"].tolist()
    assert [i["false_flags"] for _, i in infos] == rust["false_flags"].tolist()
    assert max(rust["false_flags"]) > 0 and infos[-1][1]["score"] == rust["score"]
    for k, a in enumerate(env.possible_agents):
        assert np.array_equal(observations[a]["image"], rust["images"][k])
        assert np.array_equal(observations[a]["vector"], rust["vectors"][k])


def test_docs_list_every_keyword():
    docs = (ROOT / "docs" / "python.md").read_text()
    for key in [*firefront.CONFIG_KEYS, "scenario"]:
        assert f"`{key}`" in docs, key


@pytest.mark.parametrize("make", ["parallel", "gym", "vector"])
def test_false_alarms_give_false_flags_in_the_infos(make):
    kw = {"false_alarm": 0.01, "length": 20}
    if make == "parallel":
        env = firefront.parallel_env(**kw)
        steps = _play(env, 7)
        infos = [s[4]["uav_0"] for s in steps[1:]]
        shares = [i["false_flags"] for i in infos]
        means = [i["false_flags_mean"] for i in infos]
        assert env.false_flags == means[-1]
    elif make == "gym":
        env = firefront.gym_env(**kw)
        env.reset(seed=7)
        infos = [env.step(0)[4] for _ in range(20)]
        shares = [i["false_flags"] for i in infos]
        means = [i["false_flags_mean"] for i in infos]
    else:
        env = firefront.vector_env(num_envs=2, **kw)
        env.reset(seed=7)
        infos = [env.step(np.zeros(2, dtype=np.int64))[4] for _ in range(20)]
        shares = [i["false_flags"][0] for i in infos]
        means = [i["false_flags_mean"][0] for i in infos]
    assert max(shares) > 0
    assert all(0 <= s <= 1 for s in shares)
    # The mean so far is the mean of the step shares.
    np.testing.assert_allclose(means, np.cumsum(shares) / np.arange(1, len(shares) + 1), rtol=1e-12)
    # The paper's world: reports are the truth, no false flags.
    env = firefront.parallel_env(length=20)
    assert all(s[4]["uav_0"]["false_flags"] == 0 for s in _play(env, 7)[1:])


def test_bayes_with_certain_reports_is_the_paper_bit_for_bit():
    paper = _play(firefront.parallel_env(), 11)
    bayes_env = firefront.parallel_env(detection=1.0, false_alarm=0.0, belief="bayes")
    assert bayes_env.config["sensor"]["belief"] == "bayes"
    bayes = _play(bayes_env, 11)
    assert len(paper) == len(bayes) == 321
    for (o1, r1, _, _, i1), (o2, r2, _, _, i2) in zip(paper, bayes):
        assert r1 == r2 and i1 == i2
        for a in o1:
            assert np.array_equal(o1[a]["image"], o2[a]["image"])
            assert np.array_equal(o1[a]["vector"], o2[a]["vector"])


@pytest.mark.parametrize("path", SCENARIOS, ids=[p.stem for p in SCENARIOS])
def test_public_scenarios_load(path):
    """Every file of the public suite sets its keys (a range at a value inside it) and plays."""
    keys = {where: key for key, where in firefront.CONFIG_KEYS.items()}
    env = firefront.parallel_env(scenario=path, length=30)
    for section, fields in _toml(path).get("env", {}).items():
        for field, value in fields.items():
            got = env.config[section][field]
            if isinstance(value, list) and (section, field) not in {("start", "base"), ("observation", "scales")}:
                assert value[0] <= got <= value[1], keys[(section, field)]
            else:
                assert got == value, keys[(section, field)]
    steps = _play(env, 3)
    assert steps[-1][3] and all(steps[-1][3].values())  # truncated at the end
    # A keyword on top of the scenario wins; the scenario's other keys stay.
    if path.stem == "sensing":
        env = firefront.parallel_env(scenario=path, detection=0.5)
        assert env.config["sensor"]["detection"] == 0.5
        assert env.config["sensor"]["false_alarm"] == _toml(path)["env"]["sensor"]["false_alarm"]
        result = firefront.evaluate(firefront.still_policy(), scenario=path, episodes=1, length=30)
        assert result.scenario == "sensing" and result.report["scenario"] == "sensing"
        assert " in sensing, 1 episode(s)" in str(result)


def _drawn(env, seed) -> dict:
    """The world of the episode ``seed`` (a scenario's ranges drawn)."""
    env.reset(seed=seed)
    return json.loads(env._sim.config_json())


def test_scenario_ranges_are_drawn_per_episode_and_pickle(tmp_path):
    path = tmp_path / "ranged.toml"
    path.write_text("[env.sensor]\nfalse_alarm = [0.0, 0.02]\n[env.fire]\nignitions = [1, 3]\n")
    env = firefront.parallel_env(scenario=path, length=10)
    worlds = [_drawn(env, seed) for seed in range(8)]
    rates = [w["sensor"]["false_alarm"] for w in worlds]
    assert len(set(rates)) == 8 and all(0 <= r <= 0.02 for r in rates)
    assert {w["fire"]["ignitions"] for w in worlds} <= {1, 2, 3}
    # A keyword for a ranged key fixes it; the other range draws what it drew without it.
    pinned = firefront.parallel_env(scenario=path, length=10, ignitions=2)
    for seed, world in enumerate(worlds):
        w = _drawn(pinned, seed)
        assert w["fire"]["ignitions"] == 2 and w["sensor"]["false_alarm"] == world["sensor"]["false_alarm"]
    env.reset(seed=4)
    env.step(dict.fromkeys(env.agents, 1))
    path.unlink()  # the copy needs no file: the scenario's text travels with the env
    copy = pickle.loads(pickle.dumps(env))
    a = env.step(dict.fromkeys(env.agents, 0))
    b = copy.step(dict.fromkeys(copy.agents, 0))
    assert a[4] == b[4] and np.array_equal(a[0]["uav_0"]["image"], b[0]["uav_0"]["image"])
    assert json.loads(copy._sim.config_json()) == json.loads(env._sim.config_json()) == worlds[4]


def test_scenario_errors_are_value_errors_naming_the_key(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("[env.sensor]\ndetektion = 0.9\n")
    with pytest.raises(ValueError, match="detektion"):
        firefront.parallel_env(scenario=bad)
    bad.write_text("[env.sensor]\ndetection = [0.5, 1.5]\n")
    for make in (firefront.parallel_env, firefront.gym_env, firefront.vector_env):
        with pytest.raises(ValueError, match=r"sensor\.detection"):
            make(scenario=bad)
    with pytest.raises(ValueError, match=r"sensor\.detection"):
        firefront.evaluate(firefront.still_policy(), scenario=bad, episodes=1)
    bad.write_text("[env.sensor]\ndetection = [1.0, 0.5]\n")
    with pytest.raises(ValueError, match=r"sensor\.detection"):
        firefront.parallel_env(scenario=bad)
    bad.write_text("[env.start]\nmode = 'base'\nbase = [200, 3]\n")
    with pytest.raises(ValueError, match=r"start\.base"):
        firefront.parallel_env(scenario=bad)
    with pytest.raises(ValueError, match="cannot read the scenario"):
        firefront.parallel_env(scenario=tmp_path / "missing.toml")
    # Keyword arguments are checked as without a scenario, and on top of it.
    good = ROOT / "scenarios" / "sensing.toml"
    with pytest.raises(ValueError, match=r"sensor\.false_alarm"):
        firefront.parallel_env(scenario=good, false_alarm=1.0)
    with pytest.raises(ValueError, match=r"uav\.loss_rate"):
        firefront.parallel_env(loss_rate=-0.1)
    with pytest.raises(ValueError, match="belief"):
        firefront.parallel_env(belief="median")


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
@pytest.mark.parametrize("world", ["default", "team-changes"])
def test_pettingzoo_api(uav, world):
    kw = TEAM_CHANGES if world == "team-changes" else {}
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # PettingZoo warns where keys and live agents differ
        parallel_api_test(firefront.parallel_env(uav=uav, **kw), num_cycles=400)
    # The AEC env through PettingZoo's converter (which warns about the dict observations).
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        api_test(firefront.env(uav=uav, **kw), num_cycles=400)


def test_agents_join_at_their_launch_and_leave_when_lost():
    interval = TEAM_CHANGES["start_launch_interval"]
    losses = seen_lost = 0
    for seed in range(12):
        env = firefront.parallel_env(**{**TEAM_CHANGES, "loss_rate": 0.01})
        observations, _ = env.reset(seed=seed)
        assert env.agents == ["uav_0"] and list(observations) == ["uav_0"]
        lost: set[str] = set()
        launched = {"uav_0"}
        t = 0
        while env.agents:
            acting = list(env.agents)
            observations, rewards, terminations, truncations, infos = env.step(dict.fromkeys(acting, 0))
            t = infos[next(iter(infos))]["t"] + 1  # steps taken (the env may have run on)
            due = {a for i, a in enumerate(env.possible_agents) if i * interval <= t}
            joined = set(observations) - set(acting)
            assert joined <= due - launched and all(rewards[a] == 0 for a in joined)
            launched |= joined
            gone = {a for a in acting if terminations[a]}
            lost |= gone
            assert not gone & set(env.agents)
            if not any(truncations.values()):
                assert set(env.agents) == (launched & due) - lost
                assert set(env.agents) == set(observations) - gone
        assert not lost & set(env.agents)
        losses += len(lost)
        seen_lost += bool(lost)
    # At 0.01 per UAV and step some UAVs are lost in a dozen 320-step episodes.
    assert losses > 0 and seen_lost > 0


def test_a_team_lost_before_the_next_launch_runs_on_to_it():
    """With every launched UAV lost before the next launch, the env steps on: agents is empty
    only once the episode is over, and the simulator's step count is the episode length."""
    kw = {"start_mode": "base", "start_launch_interval": 40, "loss_rate": 0.05, "length": 200}
    ran_on = 0
    for seed in range(10):
        env = firefront.parallel_env(**kw)
        env.reset(seed=seed)
        steps = 0
        while env.agents:
            *_, truncations, infos = env.step(dict.fromkeys(env.agents, 1))
            steps += 1 + len(env._passed)
            ran_on += bool(env._passed)
        assert any(truncations.values())
        assert steps == len(env._log) == 200 and infos[next(iter(infos))]["t"] == 199
    assert ran_on > 0


def test_gymnasium_env_terminates_when_its_uav_is_lost():
    env = firefront.gym_env(loss_rate=0.05)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(firefront.gym_env(loss_rate=0.05), skip_render_check=True)
    for seed in range(5):
        env.reset(seed=seed)
        terminated = truncated = False
        k = 0
        while not (terminated or truncated):
            _, _, terminated, truncated, info = env.step(k % 2)
            k += 1
        # Surviving 320 steps at 0.05 per step has probability 1e-7.
        assert terminated and not truncated and info["t"] == k - 1 < env.config["episode"]["length"] - 1
        with pytest.raises(ValueError, match="episode is over"):
            env.step(0)
    # Without losses nothing terminates.
    env = firefront.gym_env(length=30)
    env.reset(seed=0)
    assert not any(env.step(0)[2] for _ in range(30))


def test_vector_env_masks_absent_uavs():
    interval, n = 5, 3
    envs = firefront.vector_env(num_envs=2, agents=n, start_mode="base", start_launch_interval=interval, length=20)
    obs, infos = envs.reset(seed=0)
    assert infos["present"].shape == (2, n) and infos["_present"].all()
    assert envs.observation_space.contains(obs) and obs["present"].shape == (2, n, n - 1)
    for t in range(20):
        expect = np.array([a * interval <= t for a in range(n)])
        assert (infos["present"] == expect).all()
        obs, _, terminations, _, infos = envs.step(envs.action_space.sample())
        assert not terminations.any()
    single = firefront.vector_env(num_envs=4, loss_rate=0.05, length=100)
    single.reset(seed=3)
    flags = [single.step(np.zeros(4, dtype=np.int64))[4]["present"] for _ in range(99)]
    flags = np.array(flags)
    assert flags.shape == (99, 4) and not flags[-1].all()
    assert (np.diff(flags.astype(int), axis=0) <= 0).all()  # a lost UAV stays lost
    # The paper's world: no presence key.
    assert "present" not in firefront.vector_env(num_envs=2).reset(seed=0)[1]


def test_policies_act_for_a_changing_team():
    """A Python policy on the env equals the same policy run in Rust, step for step, in a
    world where UAVs join, are lost, and the team may be lost before the next launch (the env
    runs on): the same scores, false flags and fire-miss curve."""
    kw = {
        "agents": 3,
        "start_mode": "base",
        "start_launch_interval": 30,
        "loss_rate": 0.02,
        "false_alarm": 0.002,
        "length": 120,
    }
    policy = firefront.heuristic_policy()
    env = firefront.parallel_env(**kw)
    in_rust = firefront.evaluate(policy, env=env, episodes=8, first_seed=40, threads=1)
    in_python = firefront.evaluate(policy.bind(env), env=env, episodes=8, first_seed=40)
    assert in_python.scores == in_rust.scores
    assert in_python.false_flags == in_rust.false_flags and in_rust.false_flags_mean > 0
    assert in_python.fire_miss_mean == in_rust.fire_miss_mean
    assert in_python.returns == in_rust.returns
    assert f"false flags {in_rust.false_flags_mean:.3f}" in str(in_rust)


def _cli_eval(policy: str, scenario: Path, episodes: int, first_seed: int) -> dict:
    binary = cli_binary()
    if binary is None:
        pytest.skip("the firefront CLI is not built (cargo build -p firefront-cli)")
    cmd = [str(binary), "eval", "--policy", policy, "--scenario", str(scenario), "--json"]
    cmd += ["--episodes", str(episodes), "--first-seed", str(first_seed), "--threads", "1"]
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, f"`{' '.join(cmd[1:])}` failed: {run.stderr.strip()[-300:]}"
    return json.loads(run.stdout)


def test_the_oracle_policy_equals_cli_eval_and_sees_the_truth():
    scenario = ROOT / "scenarios" / "sensing.toml"
    cli = _cli_eval("oracle", scenario, 3, 1_000_000_000)
    ours = firefront.evaluate(firefront.oracle_policy(), scenario=scenario, episodes=3, first_seed=1_000_000_000)
    assert ours.policy == "oracle" and ours.scores == cli["scores"]
    # Acting on the truth, the oracle is not fooled by false alarms as the heuristic is.
    heuristic = firefront.evaluate(
        firefront.heuristic_policy(), scenario=scenario, episodes=3, first_seed=1_000_000_000
    )
    assert ours.all < heuristic.all


@pytest.mark.parametrize("name", ["sensing", "field"])
def test_evaluate_with_a_scenario_equals_cli_eval(name):
    scenario = ROOT / "scenarios" / f"{name}.toml"
    cli = _cli_eval("heuristic", scenario, 4, 1_000_000_000)
    ours = firefront.evaluate(firefront.heuristic_policy(), scenario=scenario, episodes=4, first_seed=1_000_000_000)
    assert ours.seeds == cli["seeds"]
    assert ours.scores == cli["scores"] and ours.own_scores == cli["own_scores"]
    assert ours.false_flags == cli["false_flags"] and ours.false_flags_mean == cli["false_flags_mean"]
    assert ours.fire_miss_mean == cli["fire_miss_mean"]
    assert ours.scenario == cli["scenario"] == name
    assert max(ours.false_flags) > 0
    # The same through an env built with the scenario (by hand, or as the policy's), and
    # through a Python callable on it.
    env = firefront.parallel_env(scenario=scenario)
    deployed = firefront.heuristic_policy().env(scenario=scenario)
    assert all(_drawn(deployed, seed) == _drawn(env, seed) for seed in (1_000_000_000, 1_000_000_001))
    assert (
        firefront.evaluate(firefront.heuristic_policy(), env=env, episodes=4, first_seed=1_000_000_000).scores
        == (cli["scores"])
    )
    stepped = firefront.evaluate(
        firefront.heuristic_policy().bind(env), env=env, episodes=2, first_seed=1_000_000_000, name="heuristic"
    )
    assert stepped.scores == cli["scores"][:2] and stepped.false_flags == cli["false_flags"][:2]
    assert stepped.scenario == name
