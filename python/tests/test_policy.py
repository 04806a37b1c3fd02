"""Trained teams and baselines from Python (:mod:`firefront.policy`): metadata and errors of
``load_policy``; ``evaluate`` equal to ``firefront eval --json`` (every per-episode score) for
every shipped model and the heuristic; a Python loop over ``policy.act`` playing the same
episodes; a Python callable evaluated like a Rust policy; and the ONNX export run with
onnxruntime against the native network's Q-values."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import firefront

ROOT = Path(__file__).resolve().parents[2]
MODELS = sorted(p for p in (ROOT / "models").iterdir() if (p / "model.safetensors").is_file())
SEEDS = 10
# Every shipped model is evaluated from Python and by the CLI: fewer episodes each, to keep CI short.
MODEL_SEEDS = 4


def cli_binary():
    from test_rust_equality import cli_binary as find

    return find()


def cli_eval(policy: str, episodes: int = SEEDS, agents: int = 3, uav: str | None = None) -> dict:
    binary = cli_binary()
    if binary is None:
        pytest.skip("the firefront CLI is not built (cargo build -p firefront-cli)")
    cmd = [str(binary), "eval", "--policy", policy, "--json", "--agents", str(agents), "--episodes", str(episodes)]
    cmd += ["--threads", "2"] + (["--uav", uav] if uav else [])
    run = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


def test_metadata_of_a_shipped_model():
    p = firefront.load_policy(ROOT / "models" / "qmix-fixed-wing-cpu")
    assert (p.name, p.method, p.uav, p.trained_agents) == ("qmix:qmix-fixed-wing-cpu", "qmix", "fixed-wing", 3)
    assert p.team_sizes is None and p.serves(5)
    assert p.observation == {"size": 16, "scales": [2, 8]}
    assert p.config["network"]["conv_channels"] == [16, 32, 32]
    indi = firefront.load_policy(ROOT / "models" / "indi-fixed-wing-cpu" / "model.safetensors")
    assert indi.team_sizes == (3,) and not indi.serves(4)
    env = p.env()
    assert (env.kind, len(env.possible_agents), env.config["observation"]) == ("fixed-wing", 3, p.observation)
    msta = firefront.load_policy(ROOT / "models" / "msta-multi-copter-cpu-nstep5")
    assert len(msta.env(agents=5).possible_agents) == 5 and msta.env().kind == "multi-copter"
    assert firefront.heuristic_policy().method is None and firefront.heuristic_policy().serves(7)


def test_errors_name_the_problem(tmp_path):
    with pytest.raises(ValueError, match="no such file or directory"):
        firefront.load_policy(tmp_path / "nowhere")
    with pytest.raises(ValueError, match="needs `config.toml` and `model.safetensors`"):
        firefront.load_policy(tmp_path)
    (tmp_path / "config.toml").write_text((ROOT / "models/vdn-fixed-wing-cpu/config.toml").read_text())
    (tmp_path / "model.safetensors").write_bytes(b"\x02\x00\x00\x00\x00\x00\x00\x00{}")
    with pytest.raises(ValueError, match="`conv0.bias` missing"):
        firefront.load_policy(tmp_path)
    (tmp_path / "model.safetensors").write_bytes(b"junk")
    with pytest.raises(ValueError, match="unreadable safetensors"):
        firefront.load_policy(tmp_path)
    indi = firefront.load_policy(ROOT / "models" / "indi-fixed-wing-cpu")
    with pytest.raises(ValueError, match="serves only that team size, not 2"):
        firefront.evaluate(indi, agents=2, episodes=1)
    with pytest.raises(ValueError, match="serves only that team size, not 4"):
        indi.env(agents=4)
    # Its pose features are positions over the trained 100 × 100 grid: another grid is refused.
    with pytest.raises(ValueError, match="100×100 grid .* not a 60×60"):
        indi.env(height=60, width=60)
    vdn = firefront.load_policy(ROOT / "models" / "vdn-fixed-wing-cpu")
    with pytest.raises(ValueError, match="trained for fixed-wing UAVs, not multi-copter"):
        firefront.evaluate(vdn, uav="multi-copter", episodes=1)
    wrong = firefront.parallel_env(size=32, scales=[1, 4])
    obs, _ = wrong.reset(seed=1)
    with pytest.raises(ValueError, match="trained on observations"):
        vdn.act(obs, wrong)
    with pytest.raises(ValueError, match="trained on observations"):
        vdn.check(wrong)
    with pytest.raises(ValueError, match="trained for fixed-wing UAVs, not multi-copter"):
        vdn.check(firefront.parallel_env(uav="multi-copter", size=16, scales=[2, 8]))
    with pytest.raises(ValueError, match="a policy acts on a firefront.parallel_env"):
        vdn.act(obs, None)
    with pytest.raises(ValueError, match="has no network"):
        firefront.heuristic_policy().q_values(obs, wrong)
    with pytest.raises(ValueError, match="episodes must be at least 1"):
        firefront.evaluate(vdn, episodes=0)


def test_spreading_is_a_deployment_choice():
    # Two shipped models with one network: `-spread`'s config adds `[act] spread = 10`.
    argmax, spreading = ROOT / "models/vdn-multi-copter-cpu-sets", ROOT / "models/vdn-multi-copter-cpu-sets-spread"

    def scores(path, **kw):
        return firefront.evaluate(firefront.load_policy(path, **kw), agents=5, episodes=1, first_seed=7).scores

    plain, spread = scores(argmax), scores(spreading)
    assert plain != spread
    assert scores(argmax, spread=10) == spread and scores(spreading, spread=None) == plain
    assert firefront.load_policy(argmax, spread=10).config["act"]["spread"] == 10
    for bad in ["argmax", -1, 2.5, True]:
        with pytest.raises(ValueError, match="spread must be"):
            firefront.load_policy(argmax, spread=bad)
    with pytest.raises(ValueError, match="act.spread"):
        firefront.load_policy(argmax, spread=2000)
    with pytest.raises(ValueError, match="JOINT"):
        firefront.load_policy(ROOT / "models/joint-fixed-wing-cpu", spread=3)


def test_the_belief_rule_is_a_deployment_choice():
    # The team's belief rule (SPEC §10, [act] belief) replaces the world's where the model flies.
    model = ROOT / "models/qmix-fixed-wing-cpu-general"
    noisy = dict(detection=0.8, false_alarm=0.02, length=60)

    def scores(rule="model", **world):
        policy = firefront.load_policy(model, belief=rule)
        return firefront.evaluate(policy, episodes=2, threads=1, **noisy, **world).scores

    bayes = scores("bayes")
    assert bayes == scores("world", belief="bayes") == scores("bayes", belief="last")
    assert bayes != scores("last") and scores("last") == scores("world") == scores("last", belief="bayes")
    policy = firefront.load_policy(model, belief="bayes")
    assert policy.config["act"]["belief"] == "bayes"
    assert policy.env_config(scenario=str(ROOT / "scenarios/sensing.toml"))["belief"] == "bayes"
    assert policy.env_config(**noisy)["belief"] == "bayes"
    with pytest.raises(ValueError, match="belief must be"):
        firefront.load_policy(model, belief="kalman")


@pytest.mark.parametrize("model", MODELS, ids=[m.name for m in MODELS])
def test_evaluate_equals_cli_eval(model):
    ours = firefront.evaluate(firefront.load_policy(model), agents=3, episodes=MODEL_SEEDS, threads=2)
    cli = cli_eval(str(model), episodes=MODEL_SEEDS)
    first = firefront.TEST_SEEDS.start
    assert ours.seeds == cli["seeds"] == list(range(first, first + MODEL_SEEDS))
    assert ours.scores == cli["scores"]
    assert [ours.all, ours.best, ours.intermediate, ours.worst] == [cli["summary"][k] for k in ours.report["summary"]]
    assert ours.fire_miss_mean == cli["fire_miss_mean"] and ours.policy == cli["policy"]
    assert ours.interval[0] <= ours.all <= ours.interval[1]


def test_an_ensemble_acts_on_its_members_mean_q_values():
    base = ROOT / "models/vdn-multi-copter-cpu-sets-spread-msta-demo"
    ensemble = firefront.load_policy(f"{base}-ensemble")
    members = [firefront.load_policy(base), firefront.load_policy(f"{base}-seed2")]
    assert (ensemble.members, members[0].members, firefront.heuristic_policy().members) == (2, 1, 0)
    env = ensemble.env(agents=5)
    obs, _ = env.reset(seed=firefront.TEST_SEEDS.start)
    for _ in range(20):
        q = ensemble.q_values(obs, env)
        np.testing.assert_allclose(q, sum(m.q_values(obs, env) for m in members) / 2, rtol=1e-6, atol=1e-6)
        obs, *_ = env.step(ensemble.act(obs, env))


@pytest.mark.parametrize("uav", ["fixed-wing", "multi-copter"])
def test_heuristic_evaluate_equals_cli_eval(uav):
    ours = firefront.evaluate(firefront.heuristic_policy(), uav=uav, agents=3, episodes=SEEDS)
    cli = cli_eval("heuristic", uav=uav)
    assert ours.scores == cli["scores"] and ours.returns == cli["returns"]
    assert [ours.all, ours.best, ours.intermediate, ours.worst] == [cli["summary"][k] for k in ours.report["summary"]]


def play(policy, env, seed):
    """One episode of ``env`` with ``policy.act`` from Python; returns the score and the actions."""
    obs, _ = env.reset(seed=seed)
    actions = []
    while env.agents:
        a = policy.act(obs, env)
        actions.append([a[x] for x in env.possible_agents])
        obs, _, _, _, infos = env.step(a)
    return infos["uav_0"]["score"], np.array(actions)


@pytest.mark.parametrize(
    "name,obs_format",
    [("qmix-fixed-wing-cpu", "dict"), ("indi-multi-copter-cpu", "flat"), ("joint-fixed-wing-cpu", "dict")],
)
def test_act_from_python_plays_the_evaluated_episodes(name, obs_format):
    policy = firefront.load_policy(ROOT / "models" / name)
    seeds = [firefront.TEST_SEEDS.start, firefront.TEST_SEEDS.start + 1]
    ref = firefront.evaluate(policy, episodes=2, threads=1)
    env = policy.env(obs_format=obs_format)
    assert [play(policy, env, s)[0] for s in seeds] == ref.scores
    # The bound callable is the same policy; Q-values agree with the greedy actions.
    obs, _ = env.reset(seed=seeds[0])
    act = policy.bind(env)
    q = policy.q_values(obs, env)
    chosen = [act(obs)[a] for a in env.possible_agents]
    if policy.method == "joint":
        # Joint action index: UAV 0's action is the least significant digit.
        assert q.shape == (2**3,) and int(np.argmax(q)) == sum(a * 2**i for i, a in enumerate(chosen))
    else:
        assert q.shape == (3, env.action_space("uav_0").n) and list(np.argmax(q, axis=1)) == chosen


def test_spreading_model_acts_by_its_rule_from_python():
    """A model with ``[act] spread`` (the shipped multi-copter team-size model): Python's loop
    plays the evaluated episodes, and its actions are not always each UAV's argmax."""
    policy = firefront.load_policy(ROOT / "models" / "vdn-multi-copter-cpu-sets-spread")
    assert policy.config["act"]["spread"] == 10
    seeds = [firefront.TEST_SEEDS.start, firefront.TEST_SEEDS.start + 1]
    ref = firefront.evaluate(policy, agents=5, episodes=2, threads=1)
    env = policy.env(agents=5)
    assert [play(policy, env, s)[0] for s in seeds] == ref.scores
    obs, _ = env.reset(seed=seeds[0])
    differ = 0
    while env.agents:
        a = policy.act(obs, env)
        differ += [a[x] for x in env.possible_agents] != list(np.argmax(policy.q_values(obs, env), axis=1))
        obs, *_ = env.step(a)
    assert differ > 0


@pytest.mark.parametrize("name", ["heuristic", "random", "still"])
def test_builtin_act_equals_the_rust_rollout(name):
    from firefront import _firefront
    from firefront._config import config_json

    policy = {
        "heuristic": firefront.heuristic_policy,
        "random": firefront.random_policy,
        "still": firefront.still_policy,
    }
    ref = _firefront.policy_rollout(config_json(), 42, name)
    score, actions = play(policy[name](), firefront.parallel_env(), 42)
    np.testing.assert_array_equal(actions, ref["actions"])
    assert score == ref["score"]


def test_python_callable_evaluates_like_a_rust_policy():
    heuristic = firefront.heuristic_policy()
    env = firefront.parallel_env(uav="multi-copter")
    rust = firefront.evaluate(heuristic, uav="multi-copter", episodes=4, first_seed=500)
    py = firefront.evaluate(heuristic.bind(env), env=env, episodes=4, first_seed=500, name="heuristic")
    assert py.scores == rust.scores and py.returns == rust.returns
    assert (py.all, py.best, py.intermediate, py.worst, py.interval) == (
        rust.all,
        rust.best,
        rust.intermediate,
        rust.worst,
        rust.interval,
    )
    assert py.fire_miss_mean == rust.fire_miss_mean and py.fire_miss_sd == rust.fire_miss_sd
    # A Rust policy on a given env: that env's scenario.
    assert firefront.evaluate(heuristic, env=env, episodes=4, first_seed=500).scores == rust.scores
    with pytest.raises(ValueError, match="give either env or its config"):
        firefront.evaluate(heuristic, env=env, episodes=1, kappa=0.1)


#: What the wheel needs at run time (its dependencies and theirs): all a fresh venv gets.
RUNTIME = ("numpy", "gymnasium", "pettingzoo", "cloudpickle", "typing_extensions", "farama_notifications")


def test_the_wheel_runs_in_a_fresh_venv_without_torch(tmp_path):
    """The wheel (as scripts/test-python.sh builds it) installed into a fresh venv that holds
    only its run-time dependencies (linked from this interpreter's, no torch) loads a shipped
    model and evaluates it, with no libtorch mapped into the process."""
    import importlib.util
    import venv

    wheels = sorted((ROOT / "target" / "wheels").glob("firefront-*.whl"))
    if not wheels:
        pytest.skip("no wheel in target/wheels (scripts/test-python.sh builds one)")
    fresh = tmp_path / "venv"
    venv.create(fresh, with_pip=True, symlinks=True)
    python = fresh / "bin" / "python"
    run = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", str(wheels[-1])])
    assert run.returncode == 0
    deps = tmp_path / "deps"
    deps.mkdir()
    for name in RUNTIME:
        spec = importlib.util.find_spec(name)
        src = Path(spec.submodule_search_locations[0]) if spec.submodule_search_locations else Path(spec.origin)
        (deps / src.name).symlink_to(src)
        for libs in src.parent.glob(f"{name}.libs"):  # NumPy's bundled BLAS
            (deps / libs.name).symlink_to(libs)
    site = next((fresh / "lib").glob("python3*/site-packages"))
    (site / "runtime-deps.pth").write_text(str(deps) + "\n")
    code = f"""
import importlib.util
assert importlib.util.find_spec("torch") is None, "the fresh venv has no torch"
import firefront
p = firefront.load_policy({str(ROOT / "models" / "msta-fixed-wing-cpu-nstep5")!r})
r = firefront.evaluate(p, episodes=2, threads=1)
assert len(r.scores) == 2 and 0 < r.all < 1, r
maps = open("/proc/self/maps").read()
assert "libtorch" not in maps and "libc10" not in maps
print("ok", firefront.__file__)
"""
    run = subprocess.run([str(python), "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert run.returncode == 0, run.stderr
    assert run.stdout.startswith("ok") and str(fresh) in run.stdout


def recorded_inputs(policy, rows: int = 1000, **env_options):
    """At least ``rows`` input rows per agent network (what ``policy.network_inputs`` gives),
    recorded along the heuristic's episodes (in ``policy.env(**env_options)``), with the native
    network's Q-values."""
    env = policy.env(**env_options)
    heuristic = firefront.heuristic_policy()
    (c, s, _), _, _ = policy._core.network_shape
    got: dict[int, list] = {}
    seed = firefront.TEST_SEEDS.start
    obs, _ = env.reset(seed=seed)
    while len(got) < policy._core.networks or min(sum(len(p[2]) for p in x) for x in got.values()) < rows:
        for net, n, images, vectors, q in policy._passes(obs, env):
            # A teammate embedding's rows are longer than v: one block per teammate.
            got.setdefault(net, []).append((images.reshape(n, c, s, s), vectors.reshape(n, -1), q.reshape(n, -1)))
        obs, _, _, _, _ = env.step(heuristic.act(obs, env))
        if not env.agents:
            seed += 1
            obs, _ = env.reset(seed=seed)
    return got


def attention_model(tmp_path) -> Path:
    """A model directory of the attention pool (``network.teammates = "attention"``): the shipped
    deep-sets multi-copter team with a random query layer ``team_query`` [E, V] added to its
    safetensors file (written here by hand: 8-byte header length, JSON header, raw data)."""
    src = ROOT / "models" / "vdn-multi-copter-cpu-sets"
    dst = tmp_path / "attention-model"
    dst.mkdir()
    config = (src / "config.toml").read_text()
    assert config.count('teammates = "deep-sets"') == 1
    (dst / "config.toml").write_text(config.replace('teammates = "deep-sets"', 'teammates = "attention"'))
    raw = (src / "model.safetensors").read_bytes()
    n = int.from_bytes(raw[:8], "little")
    header, data = json.loads(raw[8 : 8 + n]), raw[8 + n :]
    e, v = header["team1.weight"]["shape"][0], header["vec0.weight"]["shape"][1]
    rng = np.random.default_rng(7)
    extra = {
        "team_query.weight": (rng.standard_normal((e, v)) / np.sqrt(v)).astype("<f4"),
        "team_query.bias": (rng.standard_normal(e) * 0.2).astype("<f4"),
    }
    for name, t in extra.items():
        header[name] = {"dtype": "F32", "shape": list(t.shape), "data_offsets": [len(data), len(data) + t.nbytes]}
        data += t.tobytes()
    head = json.dumps(header).encode()
    (dst / "model.safetensors").write_bytes(len(head).to_bytes(8, "little") + head + data)
    return dst


@pytest.mark.parametrize("model", MODELS + ["attention"], ids=[m.name for m in MODELS] + ["attention"])
def test_onnx_export_equals_the_native_network(model, tmp_path):
    ort = pytest.importorskip("onnxruntime")
    onnx = pytest.importorskip("onnx")
    if model == "attention":
        model = attention_model(tmp_path)
    policy = firefront.load_policy(model)
    if policy.members > 1:
        with pytest.raises(ValueError, match=r"ensemble of \d+ models: export one member"):
            policy.export_onnx(tmp_path / "ensemble.onnx")
        return
    # A teammate embedding reads one block per teammate: one file serves every team size.
    sets = (policy.config or {}).get("network", {}).get("teammates") in ("deep-sets", "attention")
    inputs = recorded_inputs(policy)
    if sets:
        for agents in (1, 2, 9):
            for net, passes in recorded_inputs(policy, rows=300, agents=agents).items():
                inputs[net] += passes
    for net, passes in inputs.items():
        path = policy.export_onnx(tmp_path / f"{model.name}-{net}.onnx", agent=net)
        proto = onnx.load(str(path))
        onnx.checker.check_model(proto)
        meta = {p.key: p.value for p in proto.metadata_props}
        assert json.loads(meta["firefront.observation"]) == policy.observation
        assert (meta["firefront.method"], meta["firefront.uav"]) == (policy.method, policy.uav)
        session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
        assert [i.name for i in session.get_inputs()] == ["image", "vector"]
        # One run per vector width (a team size), all recorded Q-values compared.
        by_width: dict[int, list] = {}
        for p in passes:
            by_width.setdefault(p[1].shape[1], []).append(p)
        assert len(by_width) == (4 if sets else 1)
        q, want = [], []
        for group in by_width.values():
            images = np.concatenate([p[0] for p in group])
            vectors = np.concatenate([p[1] for p in group])
            q.append(session.run(["q_values"], {"image": images, "vector": vectors})[0])
            want.append(np.concatenate([p[2] for p in group]))
        q, want = np.concatenate(q), np.concatenate(want)
        assert q.shape == want.shape and len(want) >= 1000
        # Within 1e-5 relative to the value (absolutely for |q| < 1): at |q| ≈ 40 an f32 step
        # is 4e-6, and ONNX Runtime sums its products in another order than the native network.
        np.testing.assert_allclose(q, want, rtol=1e-5, atol=1e-5)


def test_cli_export_writes_the_same_file(tmp_path):
    binary = cli_binary()
    if binary is None:
        pytest.skip("the firefront CLI is not built (cargo build -p firefront-cli)")
    model = ROOT / "models" / "qmix-fixed-wing-cpu"
    out = tmp_path / "cli.onnx"
    run = subprocess.run(
        [str(binary), "export", "--onnx", str(out), "--policy", str(model)], capture_output=True, text=True, timeout=120
    )
    assert run.returncode == 0, run.stderr
    py = firefront.load_policy(model).export_onnx(tmp_path / "py.onnx")
    assert out.read_bytes() == py.read_bytes()
    with pytest.raises(ValueError, match="agent must be below 1"):
        firefront.load_policy(model).export_onnx(tmp_path / "x.onnx", agent=1)


def test_the_newcomers_five_lines():
    """docs/python.md "Use the shipped teams": the five lines, from the repository root."""
    code = """
import firefront

policy = firefront.load_policy("models/qmix-fixed-wing-cpu")
result = firefront.evaluate(policy, agents=3)               # 100 test seeds, Table 5's protocol
print(f"{result.all:.3f}")                                  # 0.132
"""
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600, cwd=ROOT)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip() == "0.132"


def test_write_gif_of_a_trained_team(tmp_path):
    policy = firefront.load_policy(ROOT / "models" / "vdn-fixed-wing-cpu")
    path = firefront.write_gif(policy, tmp_path / "episode.gif", every=40, scale=1, length=80)
    data = path.read_bytes()
    # Width: render()'s picture, two 100-cell panels and a 1-cell gap at 1 pixel per cell.
    assert data[:6] == b"GIF89a" and int.from_bytes(data[6:8], "little") == 201
    # Frames 0, 40 and 80: three image descriptors (0x2C after a graphic control extension).
    assert data.count(b"\x21\xf9\x04") == 3
    with pytest.raises(ValueError, match="every must be at least 1"):
        firefront.write_gif(policy, tmp_path / "x.gif", every=0)
