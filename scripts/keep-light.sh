#!/usr/bin/env bash
# Keeps what a training run needs to go on after its output folder is lost (issue 33's light
# checkpoint): for each run directory given, its config.toml, train.csv, worlds/ (with
# train.scenarios), checkpoint-light/ and best-model/ are copied into checkpoints/<name>/, a few
# MB, small enough to commit. To go on, copy it back and resume (the replay memory is refilled
# by the resumed policy; docs/learning.md, "Training"):
#   mkdir -p runs && cp -r checkpoints/NAME runs/NAME
#   scripts/firefront train --config configs/NAME.toml --out runs/NAME --resume
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: scripts/keep-light.sh RUN_DIR..." >&2; exit 2; }
for run in "$@"; do
  [ -d "$run/checkpoint-light" ] || { echo "keep-light: $run has no checkpoint-light/" >&2; exit 1; }
  name="$(basename "$run")"
  dest="$root/checkpoints/$name"
  rm -rf "$dest.tmp"
  mkdir -p "$dest.tmp"
  for part in config.toml train.csv worlds scenario.toml checkpoint-light best-model; do
    [ -e "$run/$part" ] && cp -r "$run/$part" "$dest.tmp/"
  done
  rm -rf "$dest"
  mv "$dest.tmp" "$dest"
  echo "keep-light: $run -> checkpoints/$name ($(du -sh "$dest" | cut -f1))"
done
