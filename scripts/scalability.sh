#!/usr/bin/env bash
# Regenerates the README's scalability table (paper Fig. 7): All / Best / Intermediate / Worst
# over the 100 test seeds for team sizes 1 … 9, for a trained model and the heuristic.
#   scripts/scalability.sh [MODEL_DIR] [--episodes K]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
model="$here/../models/msta-fixed-wing-cpu-nstep5"
episodes=100
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    -h|--help) sed -n '2,4p' "$0"; exit 0 ;;
    -*) echo "scalability: unknown option $1" >&2; exit 2 ;;
    *) model="$1"; shift ;;
  esac
done
"$here/firefront" --version >/dev/null
source "$here/env.sh"
ff="$root/target/release/firefront"
uav=$(grep -m1 -E '^kind *=' "$model/config.toml" | sed -E 's/.*"(.*)".*/\1/')
summary() { python3 -c 'import json,sys; s=json.load(sys.stdin)["summary"]; print(" / ".join(f"{s[k]:.3f}" for k in ("all","best","intermediate","worst")))'; }
echo "| UAVs | \`$(basename "$model")\` All / Best / Interm. / Worst | \`heuristic\` ($uav) |"
echo "|---|---|---|"
for n in 1 2 3 5 7 9; do
  m=$("$ff" eval --policy "$model" --agents "$n" --episodes "$episodes" --json | summary)
  h=$("$ff" eval --policy heuristic --uav "$uav" --agents "$n" --episodes "$episodes" --json | summary)
  echo "| $n | $m | $h |"
done
