#!/usr/bin/env bash
# The learner's speed-up with threads (issue 33), in one run:
#   scripts/bench-threads.sh [--episodes E] [--threads "1 2"] CONFIG ... [section.key=value ...]
# For each CONFIG, trains it for E episodes (default 12) at each thread count in turn (default
# 1 then 2), with validation off, learning from frame 640 and every `section.key=value` set
# (e.g. dqn.backend='"native"'); prints the gradient steps per second of each (from train.csv:
# the gradient steps after the first episode that took one over the wall-clock they took, so
# environment frames, acting and replay sampling are included), their ratio to the first
# thread count's, and whether the runs' models are the same bytes (they are on the native
# backend). The machine is shared: compare only the figures of one run.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
episodes=12; threads="1 2"; configs=(); sets=(); want=""
for arg in "$@"; do
  if [ -n "$want" ]; then printf -v "$want" '%s' "$arg"; want=""; continue; fi
  case "$arg" in
    --episodes|--threads) want="${arg#--}" ;;
    -h|--help) sed -n '2,10p' "$0"; exit 0 ;;
    *=*) sets+=("$arg") ;;
    *) configs+=("$arg") ;;
  esac
done
[ ${#configs[@]} -gt 0 ] || { echo "usage: scripts/bench-threads.sh [--episodes E] [--threads \"1 2\"] CONFIG ... [section.key=value ...]" >&2; exit 2; }
if [ -n "${FIREFRONT_BIN:-}" ]; then ff=("$FIREFRONT_BIN"); else ff=("$here/firefront"); fi
. "$here/toml-set.sh"
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
for config in "${configs[@]}"; do
  name="$(basename "$config" .toml)"
  cfg="$work/$name.toml"
  cp "$config" "$cfg"
  toml_set_all "$cfg" bench-threads train.eval_every=0 dqn.learning_starts=640 "${sets[@]}"
  first=""; model=""; i=0
  for t in $threads; do
    i=$((i + 1)); run="$work/$name.$i"
    (cd "$root" && "${ff[@]}" train --config "$cfg" --out "$run" --episodes "$episodes" --threads "$t" --quiet 2>/dev/null)
    gps=$(awk -F, 'NR > 1 && $4 > 0 { if (!n++) { w0 = $5; g0 = $4 } w = $5; g = $4 }
      END { if (g <= g0) { print "nan"; exit } printf "%.2f", (g - g0) / (w - w0) }' "$run/train.csv")
    sum=$(sha256sum "$run/model/model.safetensors" | cut -c1-16)
    [ -n "$first" ] || { first="$gps"; model="$sum"; }
    same=$([ "$sum" = "$model" ] && echo "same model" || echo "model differs")
    awk -v n="$name" -v t="$t" -v g="$gps" -v f="$first" -v s="$same" \
      'BEGIN { printf "%-34s %2s threads %8.2f grad steps/s  %5.2fx  %s\n", n, t, g, g / f, s }'
  done
done
