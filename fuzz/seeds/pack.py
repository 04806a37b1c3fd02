#!/usr/bin/env python3
"""Writes the starting corpora of the cargo fuzz targets (docs/fuzzing.md) into fuzz/corpus/:
the project's configs, scenarios and a shipped model, the seed corpus of
crates/learn/tests/fuzz-corpus/, and the files of tiny training runs (RUN directories of
`firefront train --config fuzz/seeds/tiny-*.toml --out RUN --episodes 2`), each packed into the
target's input layout (fuzz/src/lib.rs: `split_model`, `checkpoint_files`).

usage: fuzz/seeds/pack.py MSTA_RUN QMIX_RUN   (from the repository root)
"""
import hashlib
import json
import struct
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
CORPUS = ROOT / "fuzz" / "corpus"
CHECKPOINT_FILES = ["state.json", "online.safetensors", "target.safetensors", "adam.safetensors", "replay.bin"]


def put(target, data):
    d = CORPUS / target
    d.mkdir(parents=True, exist_ok=True)
    (d / hashlib.sha1(data).hexdigest()).write_bytes(data)


def model(config, weights):
    return struct.pack("<I", len(config)) + config + weights


def checkpoint(flags, files):
    out = bytes([flags])
    for name, data in files.items():
        out += bytes([CHECKPOINT_FILES.index(name)]) + struct.pack("<I", len(data)) + data
    return out


def main(msta_run, qmix_run):
    msta_run, qmix_run = Path(msta_run), Path(qmix_run)
    legacy = ROOT / "crates" / "learn" / "tests" / "fuzz-corpus"
    for p in sorted((ROOT / "configs").glob("*.toml")) + sorted((ROOT / "fuzz" / "seeds").glob("*.toml")):
        put("config", p.read_bytes())
    for p in sorted((legacy / "config").glob("*/config.toml")):
        put("config", p.read_bytes())
    for run in (msta_run, qmix_run):
        put("config", (run / "config.toml").read_bytes())
    for p in sorted((ROOT / "scenarios").glob("*.toml")) + sorted((legacy / "scenario").glob("*/*")):
        put("scenario", p.read_bytes())
    models = [msta_run / "model", qmix_run / "model", ROOT / "models" / "msta-fixed-wing-cpu"]
    models += sorted(p for p in (legacy / "model").glob("*") if p.is_dir())
    tiny_weights = (msta_run / "model" / "model.safetensors").read_bytes()
    for m in models:
        cfg = (m / "config.toml").read_bytes() if (m / "config.toml").exists() else b""
        w = (m / "model.safetensors").read_bytes() if (m / "model.safetensors").exists() else tiny_weights
        for target in ("model", "onnx"):
            put(target, model(cfg, w))
    for which, run in enumerate((msta_run, qmix_run)):
        put("replay", bytes([which]) + (run / "checkpoint" / "replay.bin").read_bytes())
    full = {f: (msta_run / "checkpoint" / f).read_bytes() for f in CHECKPOINT_FILES}
    light = {f: (msta_run / "checkpoint-light" / f).read_bytes() for f in CHECKPOINT_FILES[:4]}
    put("checkpoint", checkpoint(0, full))
    put("checkpoint", checkpoint(1, full))
    put("checkpoint", checkpoint(2, light))
    put("checkpoint", checkpoint(3, light))
    for p in sorted((legacy / "checkpoint").glob("*/state.json")):
        put("checkpoint", checkpoint(1, {**full, "state.json": p.read_bytes()}))
        state = json.loads(p.read_bytes())
        state.pop("replay_lens", None)
        put("checkpoint", checkpoint(3, {**light, "state.json": json.dumps(state).encode()}))


if __name__ == "__main__":
    main(*sys.argv[1:])
