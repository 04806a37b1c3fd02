#!/usr/bin/env bash
# Regenerates the README's Table 5 rows (paper Table 5 format: All / Best / Intermediate / Worst
# of the score over the 100 test seeds, 3 UAVs) for the built-in policies and every shipped
# model under models/, as a Markdown table on stdout.
#   scripts/table5.sh [--episodes K] [--agents N]
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
episodes=100
agents=3
while [ $# -gt 0 ]; do
  case "$1" in
    --episodes) episodes="$2"; shift 2 ;;
    --agents) agents="$2"; shift 2 ;;
    -h|--help) sed -n '2,5p' "$0"; exit 0 ;;
    *) echo "table5: unknown argument $1" >&2; exit 2 ;;
  esac
done
"$here/firefront" --version >/dev/null
source "$here/env.sh"
ff="$root/target/release/firefront"
row() { # policy uav
  "$ff" eval --policy "$1" --uav "$2" --agents "$agents" --episodes "$episodes" --json |
    python3 -c 'import json,sys; s=json.load(sys.stdin)["summary"]; print(" / ".join(f"{s[k]:.3f}" for k in ("all","best","intermediate","worst")))'
}
echo "| policy | UAV | All / Best / Interm. / Worst ($agents UAVs, $episodes test seeds) |"
echo "|---|---|---|"
for p in heuristic random still; do
  for u in fixed-wing multi-copter; do
    echo "| \`$p\` | $u | $(row "$p" "$u") |"
  done
done
for m in "$root"/models/*/; do
  [ -f "$m/model.safetensors" ] || continue
  u=$(grep -m1 -E '^kind *=' "$m/config.toml" | sed -E 's/.*"(.*)".*/\1/')
  echo "| \`models/$(basename "$m")\` | $u | $(row "$m" "$u") |"
done
