#!/usr/bin/env bash
# Trains one config with several training seeds (issue 11: the spread across training runs, which
# the paper does not report), one run after another on one libtorch thread:
#   scripts/train-seeds.sh CONFIG EPISODES SEED [SEED ...] [section.key=value ...]
# writes runs/seeds/<config name>-seed<S>/ (train.csv, best-model/, checkpoint/) with the config's
# `seed = ...` line replaced, train.episodes = EPISODES and every `section.key=value` set (e.g.
# dqn.backend='"native"', which changes the speed and the fp32 rounding, not the algorithm). A run that already has a checkpoint is
# resumed, one that has finished is skipped, so the script can be rerun after an interruption.
# `firefront report` groups the shipped models in models/ that differ only in their seed (ship a run there). FIREFRONT_BIN: a built binary
# to use instead of building through scripts/firefront.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ $# -lt 3 ]; then
  echo "usage: scripts/train-seeds.sh CONFIG EPISODES SEED [SEED ...] [section.key=value ...]" >&2
  exit 2
fi
config="$1"; episodes="$2"; shift 2
[ -f "$config" ] || { echo "train-seeds: no config $config" >&2; exit 1; }
grep -q '^seed = ' "$config" || { echo "train-seeds: $config has no top-level 'seed = ' line" >&2; exit 1; }
if [ -n "${FIREFRONT_BIN:-}" ]; then ff=("$FIREFRONT_BIN"); else ff=("$here/firefront"); fi
name="$(basename "$config" .toml)"
. "$here/toml-set.sh"
seeds=(); sets=()
for a in "$@"; do case "$a" in *=*) sets+=("$a") ;; *) seeds+=("$a") ;; esac; done
for seed in "${seeds[@]}"; do
  case "$seed" in ''|*[!0-9]*) echo "train-seeds: seed '$seed' is not a non-negative integer" >&2; exit 2 ;; esac
  out="$(cd "$here/.." && pwd)/runs/seeds/$name-seed$seed"
  mkdir -p "$(dirname "$out")"
  if [ -f "$out/checkpoint/state.json" ]; then
    done_eps=$(awk -F, 'END { print $1 }' "$out/train.csv")
    if [ "$done_eps" = "$episodes" ]; then echo "train-seeds: $out has finished ($episodes episodes)"; continue; fi
    echo "train-seeds: resuming $out"
    "${ff[@]}" train --config "$out/config.toml" --out "$out" --resume --episodes "$episodes" --quiet
  else
    tmp="$(mktemp --suffix=.toml)"
    sed "s/^seed = .*/seed = $seed/" "$config" > "$tmp"
    toml_set_all "$tmp" train-seeds "${sets[@]}"
    echo "train-seeds: training $out (seed $seed, $episodes episodes)"
    "${ff[@]}" train --config "$tmp" --out "$out" --episodes "$episodes" --quiet
    rm -f "$tmp"
  fi
done
