"""``python -m firefront.sweep``: the grid expansion (both kinds of team size, bad input, with
the method table the binary reports), and a 2 × 2 sweep of tiny training configs on a local Ray
that is killed mid-way, resumed to the end (with a summary of validation and test scores for
every run), and then found finished.

The sweep runs the CLI: ``$FIREFRONT`` (scripts/test.sh sets it to the binary its ``cargo test``
has just built), else ``target/release/firefront``, else ``target/debug/firefront``."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import firefront
from firefront import sweep

ROOT = Path(__file__).resolve().parents[2]


def _cli() -> Path:
    if os.environ.get("FIREFRONT"):
        return Path(os.environ["FIREFRONT"])
    release = ROOT / "target" / "release" / "firefront"
    return release if release.is_file() else ROOT / "target" / "debug" / "firefront"


FIREFRONT = _cli()
EPISODES = 12

# The tiny setup of crates/learn/tests/training.rs: 8-pixel observation, tiny network, 40-step
# episodes, a checkpoint every 2 episodes.
BASE = f"""
method = "msta"
seed = 3
[env.uav]
kind = "fixed-wing"
agents = 1
[env.observation]
size = 8
scales = [4]
[env.episode]
length = 40
[network]
conv_channels = [4, 4]
head_layers = [16]
vector_layers = [8]
pose_input = true
[dqn]
batch_size = 16
learning_starts = 30
replay_ratio = 0.5
target_update_every = 10
[exploration]
hold_frames = 20
mid_frames = 100
end_frames = 200
[replay]
capacity = 1000
keyframe_every = 8
[train]
episodes = {EPISODES}
eval_every = 4
eval_episodes = 2
eval_agents = 2
checkpoint_every = 2
threads = 1
"""

GRID = """
base = "base.toml"
[grid]
uav = ["fixed-wing", "multi-copter"]
seed = [1, 2]
agents = [2]
[eval]
episodes = 3
"""


def write_sweep(tmp_path: Path, grid: str = GRID) -> Path:
    (tmp_path / "base.toml").write_text(BASE)
    (tmp_path / "sweep.toml").write_text(grid)
    return tmp_path / "sweep.toml"


NO_CLI = f"the CLI {FIREFRONT} is not built (scripts/test.sh builds it: cargo test --workspace)"
needs_cli = pytest.mark.skipif(not FIREFRONT.is_file(), reason=NO_CLI)


@pytest.fixture(scope="module")
def info():
    """``firefront info --json`` of the CLI under test, read once as the sweep reads it."""
    if not FIREFRONT.is_file():
        pytest.skip(NO_CLI)
    return sweep.cli_info(str(FIREFRONT))


def test_plan_expands_the_grid(tmp_path, info):
    runs, settings = sweep.plan(
        write_sweep(tmp_path, GRID.replace("agents = [2]", 'agents = [2, 4]\nmethod = ["msta", "vdn"]')), info
    )
    assert len(runs) == 2 * 2 * 2 * 2 and settings == {"episodes": 3, "first_seed": 1_000_000_000, "threads": None}
    by_name = {r["name"]: r["config"] for r in runs}
    msta, vdn = by_name["msta-multi-copter-n4-s2"], by_name["vdn-multi-copter-n4-s2"]
    # MSTA trains one UAV and deploys N copies; a team method trains the team of N.
    assert (msta["env"]["uav"]["agents"], msta["train"]["eval_agents"]) == (1, 4)
    assert (vdn["env"]["uav"]["agents"], vdn["train"]["eval_agents"]) == (4, 4)
    assert (
        msta["seed"] == 2
        and msta["env"]["uav"]["kind"] == "multi-copter"
        and msta["network"]["conv_channels"] == [4, 4]
    )
    assert sweep.threads_of(runs[0]) == 1
    # The written TOML reads back as the same config.
    assert sweep.tomllib.loads(sweep.to_toml(msta)) == msta


def test_seed_ranges_are_the_binarys(info):
    # The package's ranges (crates/py) and the binary's (crates/cli) are firefront_sim::seeds both.
    ranges = {"train": firefront.TRAIN_SEEDS, "validation": firefront.VALIDATION_SEEDS, "test": firefront.TEST_SEEDS}
    assert {k: [r.start, r.stop] for k, r in ranges.items()} == info["seeds"]


def test_shipped_sweep_config_plans(info):
    runs, _ = sweep.plan(ROOT / "configs" / "sweep-msta-cpu-nstep5.toml", info)
    assert len(runs) == 6 and {r["uav"] for r in runs} == {"fixed-wing", "multi-copter"}
    assert all(r["config"]["env"]["uav"]["agents"] == 1 and r["config"]["train"]["eval_agents"] == 3 for r in runs)


@pytest.mark.parametrize(
    "grid,message",
    [
        (GRID.replace("seed =", "seeds ="), "unknown grid axis ['seeds']"),
        (GRID.replace("seed = [1, 2]", "seed = []"), "grid.seed must be a non-empty list"),
        (GRID.replace("seed = [1, 2]", 'seed = ["1"]'), "grid.seed: '1' is not an integer"),
        (GRID.replace('base = "base.toml"', 'base = "nope.toml"'), "cannot read the base training config"),
        (GRID + "\n[extra]\n", "unknown key(s) ['extra']"),
        (GRID.replace("episodes = 3", "episodes = 0"), "eval.episodes must be an integer ≥ 1"),
        ('name = "same"\n' + GRID, "gives the same name twice"),
        (
            GRID.replace("agents = [2]", 'agents = [2]\nmethod = ["mst"]'),
            "method 'mst' is not a method of this firefront; known: msta, indi,",
        ),
        (GRID.replace('"multi-copter"', '"helicopter"'), "uav 'helicopter' is not a UAV type of this firefront"),
    ],
)
def test_bad_sweep_configs_are_named(tmp_path, info, grid, message):
    with pytest.raises(sweep.SweepError) as e:
        sweep.plan(write_sweep(tmp_path, grid), info)
    assert message in str(e.value)


@needs_cli
def test_dry_run_and_refusals(tmp_path, capsys):
    cfg = write_sweep(tmp_path)
    args = ["--config", str(cfg), "--out", str(tmp_path / "out"), "--firefront", str(FIREFRONT), "--dry-run"]
    assert sweep.main(args) == 0
    assert capsys.readouterr().out.splitlines()[0] == "msta-fixed-wing-n2-s1: 1 CPU(s)"
    (tmp_path / "out" / "msta-fixed-wing-n2-s1").mkdir(parents=True)
    assert sweep.main(args) == 2
    assert "pass --resume" in capsys.readouterr().err
    (tmp_path / "out" / "msta-fixed-wing-n2-s1" / "run.toml").write_text("seed = 9\n")
    assert sweep.main([*args, "--resume"]) == 2
    assert "differs from the one it was started with" in capsys.readouterr().err


def test_a_binary_without_info_is_refused(tmp_path, capsys):
    cfg, fake = write_sweep(tmp_path), tmp_path / "firefront"
    fake.write_text("#!/bin/sh\necho \"error: unrecognized subcommand '$1'\" >&2\nexit 2\n")
    fake.chmod(0o755)
    assert (
        sweep.main(["--config", str(cfg), "--out", str(tmp_path / "out"), "--firefront", str(fake), "--dry-run"]) == 2
    )
    assert "cannot read" in capsys.readouterr().err


def trainers_of(out: Path) -> list[int]:
    """Pids of live processes whose command line names ``out`` (the sweep's trainers)."""
    pids = []
    for p in Path("/proc").iterdir():
        try:
            cmd = (p / "cmdline").read_bytes().decode(errors="replace")
        except OSError:
            continue
        if p.name.isdigit() and str(out) in cmd and "train" in cmd and int(p.name) != os.getpid():
            pids.append(int(p.name))
    return pids


def sweep_cmd(cfg: Path, out: Path, *extra: str) -> list[str]:
    return [
        sys.executable,
        "-m",
        "firefront.sweep",
        "--config",
        str(cfg),
        "--out",
        str(out),
        "--num-cpus",
        "2",
        "--firefront",
        str(FIREFRONT),
        *extra,
    ]


def run_sweep(cmd: list[str], timeout: float) -> subprocess.CompletedProcess:
    """Runs a sweep to its end; on timeout kills it whole (driver, Ray, trainers)."""
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    try:
        out, err = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        raise
    return subprocess.CompletedProcess(cmd, proc.returncode, out, err)


def test_a_failing_run_is_reported_not_finished(tmp_path, info):
    runs, settings = sweep.plan(write_sweep(tmp_path, GRID + "\n[override]\ndqn = { gamma = 1.5 }\n"), info)
    row = sweep.run_one(runs[0], settings, str(tmp_path / "out"), str(FIREFRONT))  # no Ray needed
    assert row["status"].startswith("failed: firefront train exited with 1"), row
    folder = tmp_path / "out" / runs[0]["name"]
    assert "dqn.gamma" in (folder / "train.log").read_text() and not (folder / "result.json").exists()


def test_sweep_killed_then_resumed(tmp_path, info):
    cfg, out = write_sweep(tmp_path), tmp_path / "out"
    names = [r["name"] for r in sweep.plan(cfg, info)[0]]
    log = open(tmp_path / "first.log", "w")
    first = subprocess.Popen(sweep_cmd(cfg, out), stdout=log, stderr=log, start_new_session=True)
    try:
        # Kill the whole sweep (driver, Ray, trainers) once some run has a checkpoint but no result.
        deadline = time.monotonic() + 600
        while not any(
            (out / n / "checkpoint" / "state.json").is_file() and not (out / n / "result.json").exists() for n in names
        ):
            assert first.poll() is None, (tmp_path / "first.log").read_text()
            assert time.monotonic() < deadline, "no checkpoint within 600 s"
            time.sleep(0.1)
    finally:
        os.killpg(first.pid, signal.SIGKILL)
        first.wait()
    deadline = time.monotonic() + 30
    while trainers_of(out):  # the trainers die with their Ray workers
        assert time.monotonic() < deadline, f"trainers outlived the sweep: {trainers_of(out)}"
        time.sleep(0.2)
    unfinished = [n for n in names if not (out / n / "result.json").exists()]
    assert unfinished, "every run finished before the kill: make the runs longer"

    done = run_sweep(sweep_cmd(cfg, out, "--resume"), timeout=900)  # about 30 s on an idle machine
    assert done.returncode == 0, done.stderr[-3000:]
    assert "resumed" in "".join((out / n / "train.log").read_text() for n in unfinished)  # --resume, not a restart
    with open(out / "summary.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["name"] for r in rows] == names
    for r in rows:
        assert r["status"] == "done" and int(r["episodes"]) == EPISODES, r
        for key in ("val_all", "test_all", "test_best", "test_worst"):
            assert 0.0 <= float(r[key]) <= 1.0, r
        episodes = [int(line.split(",")[0]) for line in (out / r["name"] / "train.csv").read_text().splitlines()[1:]]
        assert episodes == list(range(1, EPISODES + 1)), r["name"]  # each episode exactly once
        report = json.loads((out / r["name"] / "test.json").read_text())
        assert (report["agents"], report["episodes"], report["first_seed"]) == (2, 3, 1_000_000_000)
    assert (out / "summary.md").read_text().count("| done |") == 4

    # A finished sweep resumed again: nothing to run, no Ray started.
    again = run_sweep(sweep_cmd(cfg, out, "--resume"), timeout=120)
    assert again.returncode == 0 and "4 finished, 0 to run" in again.stderr, again.stderr
