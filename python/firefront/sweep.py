"""Training sweeps on Ray: ``python -m firefront.sweep --config sweep.toml --out DIR``.

A sweep config names a base training config (``configs/*.toml``, format of
crates/learn/src/config.rs) and a grid of axes: ``method``, ``uav`` (the UAV type), ``seed`` (the
training seed) and ``agents`` (the team size deployed). Every combination is one ``firefront
train`` run, executed as a Ray task that reserves as many CPUs as the run's libtorch threads
(``train.threads``), then evaluated on the test seeds with ``firefront eval`` on its best
validation network. Ray schedules the tasks: on this machine a local Ray started by the sweep,
on a cluster the one at ``--address`` (see docs/python.md, "Sweeps on Ray").

Sweep config (TOML; paths relative to the file)::

    base = "msta-fixed-wing-cpu-nstep5.toml"   # the training config every run starts from
    name = "{method}-{uav}-n{agents}-s{seed}"  # run folder names (this is the default)

    [grid]                  # each axis optional; a missing one keeps the base config's value
    method = ["msta"]
    uav = ["fixed-wing", "multi-copter"]
    seed = [1, 2]
    agents = [3]

    [override]              # optional: values set in every run, tables as in a training config
    train = { episodes = 600 }

    [eval]                  # optional: the test evaluation of each run
    episodes = 100          # test episodes, seeds first_seed … first_seed + episodes − 1
    threads = 1             # default: the run's train.threads
    # first_seed: the first test seed, by default firefront.TEST_SEEDS.start

Team size: a method that trains one UAV alone (``msta``) trains with ``env.uav.agents = 1`` and
deploys ``agents`` copies (``train.eval_agents``); every other method trains the team itself
(``env.uav.agents = train.eval_agents = agents``). Which methods train alone, and which methods
and UAV types there are, the sweep asks the binary it runs (``firefront info --json``), once.

Output ``DIR/``: one folder per run (``run.toml``, the config given to ``firefront train``; what
``firefront train`` writes there; ``env.toml``, the environment of the test evaluation;
``train.log``, ``eval.log``; ``test.json``, ``firefront eval --json``'s report; ``result.json``,
written last: the run is finished), and ``summary.md`` / ``summary.csv``: per run the best
validation All (the network evaluated) and the test All, Best, Intermediate and Worst.

``--resume`` continues an interrupted sweep: finished runs (with ``result.json``) are skipped,
runs with a checkpoint continue with ``firefront train --resume``, the others start afresh. A
run already in ``DIR`` must keep its config (new grid points may be added). Exit status 0 when
every run finished, 1 when some failed (the summary says which and why), 2 on bad input.
"""

from __future__ import annotations

import argparse
import csv
import itertools
import json
import math
import os
import re
import shutil
import signal
import subprocess
import sys
from pathlib import Path
from typing import Any

from . import TEST_SEEDS

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib

#: The grid axes, in run-name order.
AXES = ("method", "uav", "agents", "seed")
DEFAULT_NAME = "{method}-{uav}-n{agents}-s{seed}"
#: The sections of the environment config (`firefront eval --env-config`).
ENV_SECTIONS = ("fire", "uav", "sensor", "episode", "observation")


class SweepError(ValueError):
    """Bad sweep input: the message says what and where."""


# --- TOML out -------------------------------------------------------------------------------
# Python reads TOML (tomllib) but does not write it; training configs need only tables of
# strings, numbers, booleans and lists of them.


def _toml_key(key: str) -> str:
    return key if re.fullmatch(r"[A-Za-z0-9_-]+", key) else json.dumps(key)


def _toml_value(value: Any, where: str) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if not math.isfinite(value):
            raise SweepError(f"`{where}` must be finite, got {value}")
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v, where) for v in value) + "]"
    raise SweepError(f"`{where}`: cannot write a {type(value).__name__} to a training config")


def to_toml(table: dict[str, Any], prefix: str = "") -> str:
    """``table`` as a TOML document (plain values first, then sub-tables as ``[a.b]``)."""
    return "\n".join(_toml_lines(table, prefix)).strip("\n") + "\n"


def _toml_lines(table: dict[str, Any], prefix: str) -> list[str]:
    lines = [f"{_toml_key(k)} = {_toml_value(v, prefix + k)}" for k, v in table.items() if not isinstance(v, dict)]
    for k, v in table.items():
        if isinstance(v, dict):
            name = prefix + _toml_key(k)
            # A table holding only tables needs no header of its own.
            if not v or any(not isinstance(x, dict) for x in v.values()):
                lines += ["", f"[{name}]"]
            lines += _toml_lines(v, name + ".")
    return lines


# --- The plan -------------------------------------------------------------------------------


def _merge(into: dict[str, Any], over: dict[str, Any]) -> None:
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(into.get(k), dict):
            _merge(into[k], v)
        else:
            into[k] = v


def _table(d: dict[str, Any], *path: str) -> dict[str, Any]:
    for key in path:
        d = d.setdefault(key, {})
    return d


def _axis(grid: dict[str, Any], name: str, default: Any, kind: type) -> list[Any]:
    values = grid.get(name, [default])
    if not isinstance(values, list) or not values:
        raise SweepError(f"grid.{name} must be a non-empty list, got {values!r}")
    for v in values:
        if not isinstance(v, kind) or isinstance(v, bool):
            raise SweepError(f"grid.{name}: {v!r} is not {'an integer' if kind is int else 'a string'}")
    if len(set(values)) != len(values):
        raise SweepError(f"grid.{name} repeats a value: {values}")
    return values


def cli_info(firefront: str) -> dict[str, Any]:
    """What ``firefront info --json`` says of the binary ``firefront``: its ``methods`` (each
    ``name``, ``trains_alone``, ``any_team_size``), ``uav_kinds`` and ``seeds``."""
    try:
        out = subprocess.run([firefront, "info", "--json"], capture_output=True, text=True, check=True).stdout
        return json.loads(out)
    except (OSError, subprocess.CalledProcessError, json.JSONDecodeError) as e:
        raise SweepError(f"cannot read `{firefront} info --json` (a firefront older than this package?): {e}") from None


def plan(sweep_path: Path, info: dict[str, Any]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The runs of the sweep config at ``sweep_path``: a list of ``{"name", "method", "uav",
    "agents", "seed", "config"}`` (``config``: the training config as a dict), and the
    evaluation settings. ``info`` is :func:`cli_info` of the binary that will run them. Raises
    :class:`SweepError` on bad input."""
    alone = {m["name"] for m in info["methods"] if m["trains_alone"]}
    try:
        sweep = tomllib.loads(sweep_path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"cannot read the sweep config {sweep_path}: {e}") from None
    unknown = set(sweep) - {"base", "name", "grid", "override", "eval"}
    if unknown:
        raise SweepError(f"{sweep_path}: unknown key(s) {sorted(unknown)}; valid: base, name, grid, override, eval")
    if "base" not in sweep:
        raise SweepError(f"{sweep_path}: `base`, the training config every run starts from, is missing")
    base_path = (sweep_path.parent / sweep["base"]).resolve()
    try:
        base = tomllib.loads(base_path.read_text())
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"cannot read the base training config {base_path}: {e}") from None
    _merge(base, sweep.get("override", {}))
    grid = sweep.get("grid", {})
    bad = set(grid) - set(AXES)
    if bad:
        raise SweepError(f"{sweep_path}: unknown grid axis {sorted(bad)}; the axes are {', '.join(AXES)}")
    uav_base = base.get("env", {}).get("uav", {})
    method0 = base.get("method", "msta")
    agents0 = base.get("train", {}).get("eval_agents", 3) if method0 in alone else uav_base.get("agents", 3)
    axes = {
        "method": _axis(grid, "method", method0, str),
        "uav": _axis(grid, "uav", uav_base.get("kind", "fixed-wing"), str),
        "agents": _axis(grid, "agents", agents0, int),
        "seed": _axis(grid, "seed", base.get("seed", 0), int),
    }
    for axis, what, known in (("method", "method", info["methods"]), ("uav", "UAV type", info["uav_kinds"])):
        valid = [k["name"] for k in known]
        for v in axes[axis]:
            if v not in valid:
                raise SweepError(f"{axis} {v!r} is not a {what} of this firefront; known: {', '.join(valid)}")
    pattern = sweep.get("name", DEFAULT_NAME)
    runs, names = [], set()
    for values in itertools.product(*(axes[a] for a in AXES)):
        point = dict(zip(AXES, values))
        try:
            name = pattern.format(**point)
        except (KeyError, IndexError, ValueError) as e:
            raise SweepError(
                f"`name` {pattern!r} is not a pattern of {{method}}, {{uav}}, {{agents}}, {{seed}}: {e}"
            ) from None
        if name in names or not re.fullmatch(r"[A-Za-z0-9_.=+-]+", name):
            raise SweepError(
                f"`name` {pattern!r} gives {'the same name twice' if name in names else 'a bad folder name'}: {name!r}"
            )
        names.add(name)
        cfg = json.loads(json.dumps(base))  # a deep copy
        cfg["method"], cfg["seed"] = point["method"], point["seed"]
        _table(cfg, "env", "uav")["kind"] = point["uav"]
        _table(cfg, "env", "uav")["agents"] = 1 if point["method"] in alone else point["agents"]
        _table(cfg, "train")["eval_agents"] = point["agents"]
        runs.append({"name": name, **point, "config": cfg})
    ev = sweep.get("eval", {})
    bad = set(ev) - {"episodes", "first_seed", "threads"}
    if bad:
        raise SweepError(f"{sweep_path}: unknown eval key(s) {sorted(bad)}; valid: episodes, first_seed, threads")
    settings = {
        "episodes": ev.get("episodes", 100),
        "first_seed": ev.get("first_seed", TEST_SEEDS.start),
        "threads": ev.get("threads"),
    }
    for key, least in (("episodes", 1), ("first_seed", 0), ("threads", 1)):
        v = settings[key]
        if v is not None and (not isinstance(v, int) or isinstance(v, bool) or v < least):
            raise SweepError(f"eval.{key} must be an integer ≥ {least}, got {v!r}")
    return runs, settings


def threads_of(run: dict[str, Any]) -> int:
    """CPUs a run reserves: its libtorch threads (``train.threads``, default 1)."""
    return max(1, int(run["config"].get("train", {}).get("threads", 1)))


# --- One run (a Ray task) -------------------------------------------------------------------


def _parent_death_signal() -> Any:
    """A function for ``preexec_fn`` that makes the child get SIGKILL when its parent dies
    (Linux ``prctl(PR_SET_PDEATHSIG)``), or ``None`` where there is none. A killed sweep thus
    leaves no trainer writing into a run folder that a resumed sweep will use. Loaded here, in
    the parent: between fork and exec in a threaded Ray worker the child must not import."""
    try:
        import ctypes

        prctl = ctypes.CDLL("libc.so.6", use_errno=True).prctl
    except (OSError, AttributeError):
        return None
    kill = int(signal.SIGKILL)
    return lambda: prctl(1, kill)  # 1: PR_SET_PDEATHSIG


def _run_logged(cmd: list[str], log: Path, stdout: Path | None = None) -> int:
    with open(log, "a") as err, open(stdout, "w") if stdout else open(os.devnull, "w") as out:
        err.write(f"$ {' '.join(cmd)}\n")
        err.flush()
        env = {**os.environ, "NO_COLOR": "1"}  # plain log files, no terminal colours
        return subprocess.run(cmd, stdout=out, stderr=err, env=env, preexec_fn=_parent_death_signal()).returncode


def _validation(train_csv: Path) -> tuple[int, float]:
    """Episodes done and best validation All of a run's ``train.csv`` (NaN without validation)."""
    episodes, best = 0, math.nan
    if train_csv.is_file():
        with open(train_csv, newline="") as f:
            for row in csv.DictReader(f):
                episodes = int(row["episode"])
                if row.get("val_all"):
                    best = float(row["val_all"]) if math.isnan(best) else min(best, float(row["val_all"]))
    return episodes, best


def run_one(run: dict[str, Any], settings: dict[str, Any], out: str, firefront: str) -> dict[str, Any]:
    """Trains (or resumes) one run and evaluates it on the test seeds; writes and returns its
    result row (``status`` ``"done"`` or ``"failed: …"``)."""
    folder = Path(out) / run["name"]
    folder.mkdir(parents=True, exist_ok=True)
    cfg = run["config"]
    row = {k: run[k] for k in ("name", *AXES)}
    (folder / "run.toml").write_text(to_toml(cfg))
    env = {s: cfg["env"][s] for s in ENV_SECTIONS if s in cfg.get("env", {})}
    (folder / "env.toml").write_text(to_toml(env))
    resume = (folder / "checkpoint" / "state.json").is_file() or (folder / "checkpoint.old" / "state.json").is_file()
    cmd = [firefront, "train", "--config", str(folder / "run.toml"), "--out", str(folder), "--quiet"]
    code = _run_logged(cmd + (["--resume"] if resume else []), folder / "train.log")
    row["episodes"], row["val_all"] = _validation(folder / "train.csv")
    if code != 0:
        return {**row, "status": f"failed: firefront train exited with {code} (see {folder / 'train.log'})"}
    model = folder / ("best-model" if (folder / "best-model").is_dir() else "model")
    threads = settings["threads"] or threads_of(run)
    cmd = [
        firefront,
        "eval",
        "--policy",
        str(model),
        "--agents",
        str(run["agents"]),
        "--env-config",
        str(folder / "env.toml"),
    ]
    cmd += [
        "--episodes",
        str(settings["episodes"]),
        "--first-seed",
        str(settings["first_seed"]),
        "--threads",
        str(threads),
        "--json",
    ]
    code = _run_logged(cmd, folder / "eval.log", stdout=folder / "test.json")
    if code != 0:
        return {**row, "status": f"failed: firefront eval exited with {code} (see {folder / 'eval.log'})"}
    summary = json.loads((folder / "test.json").read_text())["summary"]
    row.update(
        {f"test_{k}": summary[k] for k in ("all", "best", "intermediate", "worst")}, model=model.name, status="done"
    )
    tmp = folder / "result.json.tmp"
    tmp.write_text(json.dumps(row, indent=1))
    tmp.replace(folder / "result.json")  # atomic: a run with result.json is finished
    return row


# --- The summary ----------------------------------------------------------------------------

COLUMNS = ["name", *AXES, "episodes", "val_all", "test_all", "test_best", "test_intermediate", "test_worst", "status"]


def write_summary(out: Path, rows: list[dict[str, Any]]) -> None:
    """``summary.csv`` and ``summary.md`` of the result rows, in plan order."""
    with open(out / "summary.csv", "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)

    def cell(v: Any) -> str:
        if isinstance(v, float):
            return "–" if math.isnan(v) else f"{v:.3f}"
        return "–" if v is None else str(v)

    head = [
        "run",
        "method",
        "UAV",
        "UAVs",
        "seed",
        "episodes",
        "validation All",
        "test All",
        "Best",
        "Interm.",
        "Worst",
        "status",
    ]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(cell(r.get(c)) for c in COLUMNS) + " |" for r in rows]
    (out / "summary.md").write_text("\n".join(lines) + "\n")


# --- The driver -----------------------------------------------------------------------------


def _find_firefront(given: str | None) -> str:
    for candidate in (given, os.environ.get("FIREFRONT"), shutil.which("firefront"), "target/release/firefront"):
        if candidate and Path(candidate).is_file() and os.access(candidate, os.X_OK):
            return str(Path(candidate).resolve())
    if given:
        raise SweepError(f"--firefront {given}: no such executable")
    raise SweepError(
        "cannot find the firefront binary: build it (scripts/firefront --version) and pass "
        "--firefront target/release/firefront, or set $FIREFRONT"
    )


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m firefront.sweep", description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    p.add_argument(
        "--config", required=True, type=Path, help="the sweep config (TOML): base training config, grid, override, eval"
    )
    p.add_argument("--out", required=True, type=Path, help="output folder: one folder per run, summary.md, summary.csv")
    p.add_argument(
        "--resume", action="store_true", help="continue the sweep in OUT: skip finished runs, resume the others"
    )
    p.add_argument(
        "--address",
        help="Ray cluster to run on (e.g. 10.0.0.1:6379, or 'auto'); default: a local Ray started for the sweep",
    )
    p.add_argument("--num-cpus", type=int, help="CPUs of the local Ray [default: all cores]; ignored with --address")
    p.add_argument(
        "--firefront",
        help="the firefront binary [default: $FIREFRONT, then firefront on PATH, then target/release/firefront]",
    )
    p.add_argument(
        "--dry-run",
        action="store_true",
        help="print the runs and their CPUs, run nothing (the binary is still needed: `firefront info`)",
    )
    args = p.parse_args(argv)
    try:
        if args.num_cpus is not None and args.num_cpus < 1:
            raise SweepError(f"--num-cpus must be at least 1, got {args.num_cpus}")
        firefront = _find_firefront(args.firefront)
        runs, settings = plan(args.config, cli_info(firefront))
        out = args.out.resolve()
        taken = [r["name"] for r in runs if (out / r["name"]).exists()]
        if taken and not args.resume:
            raise SweepError(
                f"{out} already holds runs of a sweep ({', '.join(taken[:3])}…): "
                "pass --resume to continue it, or choose another --out"
            )
        for r in runs:  # a run already started must keep its config
            old = out / r["name"] / "run.toml"
            if old.is_file() and old.read_text() != to_toml(r["config"]):
                raise SweepError(
                    f"the config of run {r['name']} differs from the one it was started with ({old}): "
                    "use the same sweep config, or another --out"
                )
        if args.dry_run:
            for r in runs:
                print(f"{r['name']}: {threads_of(r)} CPU(s)")
            return 0
    except SweepError as e:
        print(f"sweep: error: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(args.config, out / "sweep.toml")
    results: dict[str, dict[str, Any]] = {}
    for r in runs:
        done = out / r["name"] / "result.json"
        if done.is_file():
            results[r["name"]] = json.loads(done.read_text())
    todo = [r for r in runs if r["name"] not in results]
    print(f"sweep: {len(runs)} runs, {len(runs) - len(todo)} finished, {len(todo)} to run", file=sys.stderr)
    if todo:
        import ray  # only when there is work: a finished sweep needs no Ray

        if args.address:
            ray.init(address=args.address)
        else:
            ray.init(num_cpus=args.num_cpus, include_dashboard=False)
        task = ray.remote(run_one)
        pending = {
            task.options(num_cpus=threads_of(r), max_retries=1).remote(r, settings, str(out), firefront): r
            for r in todo
        }
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1)
            r = pending.pop(ready[0])
            try:
                results[r["name"]] = ray.get(ready[0])
            except Exception as e:  # a task that Ray could not run: the row says why
                results[r["name"]] = {k: r[k] for k in ("name", *AXES)} | {
                    "status": f"failed: {type(e).__name__}: {e}".splitlines()[0]
                }
            print(
                f"sweep: {r['name']}: {results[r['name']]['status']} ({len(runs) - len(pending)}/{len(runs)})",
                file=sys.stderr,
            )
            write_summary(out, [results[x["name"]] for x in runs if x["name"] in results])
    rows = [results[r["name"]] for r in runs]
    write_summary(out, rows)
    print((out / "summary.md").read_text(), end="")
    return 0 if all(row["status"] == "done" for row in rows) else 1


if __name__ == "__main__":
    # Through the importable module, so that Ray ships `run_one` by reference, not as __main__'s.
    from firefront.sweep import main as _main

    sys.exit(_main())
