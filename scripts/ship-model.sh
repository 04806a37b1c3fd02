#!/usr/bin/env bash
# Ships a training run's best-validation network as a model directory under models/:
#   scripts/ship-model.sh RUN_DIR NAME "PLOT TITLE" [REFERENCE=VALUE ...]
# copies RUN_DIR/best-model/{model.safetensors,config.toml} and RUN_DIR/train.csv into
# models/NAME, draws models/NAME/curve.svg (firefront plot, with the given reference lines), and
# prints the test-seed Table 5 rows (100 test seeds; the trained team size, and 1 UAV for methods
# that serve any team size; 1, 2, 3, 5, 7 and 9 UAVs for a team-size curriculum; under the
# training restriction too, with the heuristic, for a run under restricted communication) and
# the best-validation episode with its wall-clock, for the model's README. Choosing the network is done on validation seeds (best-model/); the test seeds only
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
# Sizes and communication from the config: a team-size curriculum (train.team_sizes) is
# reported at 1, 2, 3, 5, 7 and 9 UAVs; a run under restricted communication ([env.comm]) also
# under that restriction, beside the heuristic under it (a model deploys under the scenario's
# communication, so the flags are explicit).
read -r agents method multi comm < <(python3 - "$dest/config.toml" <<'PY'
import sys, tomllib
c = tomllib.load(open(sys.argv[1], "rb"))
env = c.get("env", {})
agents = env.get("uav", {}).get("agents", 1)
comm = env.get("comm", {})
flags = "-"
if comm and (comm.get("range", float("inf")) != float("inf") or comm.get("loss", 0) != 0):
    flags = "--comm-range=%s,--comm-loss=%s" % (comm.get("range", "inf"), comm.get("loss", 0))
    if not comm.get("relay", True):
        flags += ",--no-relay"
print(agents, c.get("method", "msta"), int(bool(c.get("train", {}).get("team_sizes"))), flags)
PY
)
sizes="$agents"
case "$method" in msta|vdn|qmix) [ "$agents" != 1 ] && sizes="$agents 1" ;; esac
[ "$multi" = 1 ] && sizes="1 2 3 5 7 9"
row() {  # LABEL EVAL-ARGS...
  local label="$1"; shift
  "${ff[@]}" eval "$@" --json |
    python3 -c 'import json, sys
d = json.load(sys.stdin); s = d["summary"]; o = d["own_summary"]
print("| %s | %d | %.3f | %.3f | %.3f | %.3f | own-map %.3f |" % (sys.argv[1], d["agents"], s["all"], s["best"], s["intermediate"], s["worst"], o["all"]))' "$label"
}
for n in $sizes; do
  row "this model" --policy "$dest" --agents "$n"
done
if [ "$comm" != - ]; then
  IFS=, read -r -a flags <<< "$comm"
  echo "under the training restriction (${flags[*]}):"
  row "this model" --policy "$dest" --agents "$agents" "${flags[@]}"
  kind=$(python3 -c 'import sys, tomllib; print(tomllib.load(open(sys.argv[1], "rb"))["env"]["uav"]["kind"])' "$dest/config.toml")
  row "heuristic" --policy heuristic --uav "$kind" --agents "$agents" "${flags[@]}"
fi
