#!/usr/bin/env bash
# Ships a training run's best-validation network as a model directory under models/:
#   scripts/ship-model.sh RUN_DIR NAME "PLOT TITLE" [REFERENCE=VALUE ...]
# copies RUN_DIR/best-model/{model.safetensors,config.toml} and RUN_DIR/train.csv into
# models/NAME, draws models/NAME/curve.svg (firefront plot, with the given reference lines), and
# prints the test-seed Table 5 rows (100 test seeds; the trained team size, and 1 UAV for methods
# that serve any team size) and the best-validation episode with its wall-clock, for the model's
# README. Choosing the network is done on validation seeds (best-model/); the test seeds only
# report it.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ $# -lt 3 ]; then
  echo "usage: scripts/ship-model.sh RUN_DIR NAME \"PLOT TITLE\" [REFERENCE=VALUE ...]" >&2
  exit 2
fi
run="$1"; name="$2"; title="$3"; shift 3
[ -f "$run/best-model/model.safetensors" ] || { echo "ship-model: $run/best-model/ has no model.safetensors" >&2; exit 1; }
# FIREFRONT_BIN: a built binary to use instead of building through scripts/firefront.
if [ -n "${FIREFRONT_BIN:-}" ]; then ff=("$FIREFRONT_BIN"); else ff=("$here/firefront"); fi
dest="$(cd "$here/.." && pwd)/models/$name"
mkdir -p "$dest"
cp "$run/best-model/model.safetensors" "$run/best-model/config.toml" "$run/train.csv" "$dest/"
refs=()
for r in "$@"; do refs+=(--reference "$r"); done
"${ff[@]}" plot --log "$dest/train.csv" --out "$dest/curve.svg" --title "$title" "${refs[@]}"
# The best-validation episode (lowest val_all) and its wall-clock.
awk -F, 'NR > 1 && $13 != "" && (best == "" || $13 < best) { best = $13; ep = $1; wall = $5; frames = $3; gs = $4 }
  END { printf "best validation All %.4f at episode %d (%d frames, %d gradient steps, %.0f s = %.0f min of training)\n", best, ep, frames, gs, wall, wall / 60 }' "$dest/train.csv"
agents=$(awk -F' = ' '/^\[env.uav\]/ { u = 1 } u && /^agents/ { print $2; exit }' "$dest/config.toml")
method=$(awk -F'"' '/^method/ { print $2; exit }' "$dest/config.toml")
sizes="$agents"
case "$method" in msta|vdn|qmix) [ "$agents" != 1 ] && sizes="$agents 1" ;; esac
for n in $sizes; do
  "${ff[@]}" eval --policy "$dest" --agents "$n" --json |
    python3 -c 'import json, sys
d = json.load(sys.stdin); s = d["summary"]
print("| this model | %d | %.3f | %.3f | %.3f | %.3f |" % (d["agents"], s["all"], s["best"], s["intermediate"], s["worst"]))'
done
