#!/usr/bin/env bash
# Short training runs of every shipped CPU config on each backend, reduced to a manifest of
# checksums, to prove that a refactor leaves behaviour unchanged (issue 17):
#   scripts/behaviour-runs.sh OUT [CONFIG ...]   (default: every configs/*-cpu*.toml but the sweeps)
# For each config and each backend (tch, native) it trains BEHAVIOUR_EPISODES (default 8)
# episodes with learning from frame 640, a target update every 50 gradient steps, validation on
# 2 seeds every 4 episodes and a checkpoint every 4, into OUT/<config>.<backend>/, and writes
# OUT/manifest.txt: the SHA-256 of train.csv without its wall-clock columns, of every
# safetensors file of model/, best-model/ and checkpoint/, and of the checkpoint's replay
# memories. A backend that refuses a config is recorded as "refused" with its first error
# line. Compare two manifests with `diff`. FIREFRONT_BIN: the binary (default
# target/release/firefront, built by scripts/firefront).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
[ $# -ge 1 ] || { echo "usage: scripts/behaviour-runs.sh OUT [CONFIG ...]" >&2; exit 2; }
out="$1"; shift
configs=("$@")
if [ ${#configs[@]} -eq 0 ]; then
  for c in "$root"/configs/*-cpu*.toml; do
    case "$(basename "$c")" in sweep-*) ;; *) configs+=("$c") ;; esac   # a sweep grid is not a run
  done
fi
ff="${FIREFRONT_BIN:-$root/target/release/firefront}"
[ -x "$ff" ] || { echo "behaviour-runs: no binary $ff (build with scripts/firefront --help)" >&2; exit 1; }
. "$here/toml-set.sh"
mkdir -p "$out"
manifest="$out/manifest.txt"
: > "$manifest"
for config in "${configs[@]}"; do
  name="$(basename "$config" .toml)"
  for backend in tch native; do
    run="$out/$name.$backend"
    rm -rf "$run"
    tmp="$(mktemp --suffix=.toml)"
    cp "$config" "$tmp"
    toml_set_all "$tmp" behaviour-runs dqn.backend="\"$backend\"" dqn.learning_starts=640 \
      dqn.target_update_every=50 train.eval_every=4 train.eval_episodes=2 train.checkpoint_every=4 \
      replay.capacity=4000
    echo "behaviour-runs: $name on $backend" >&2
    if ! (cd "$root" && "$ff" train --config "$tmp" --out "$run" --episodes "${BEHAVIOUR_EPISODES:-8}" --quiet) \
        > "$out/$name.$backend.log" 2>&1; then
      echo "$name.$backend refused: $(grep -m1 -i error "$out/$name.$backend.log" || tail -1 "$out/$name.$backend.log")" >> "$manifest"
      rm -f "$tmp"
      continue
    fi
    rm -f "$tmp"
    # train.csv without the columns that measure time.
    awk -F, 'NR == 1 { for (i = 1; i <= NF; i++) keep[i] = ($i !~ /wall|per_s|seconds|_s$/) }
      { line = ""; for (i = 1; i <= NF; i++) if (keep[i]) line = line (line == "" ? "" : ",") $i; print line }' \
      "$run/train.csv" > "$run/train.nowall.csv"
    (cd "$run" && sha256sum train.nowall.csv model/*.safetensors best-model/*.safetensors \
      checkpoint/*.safetensors checkpoint/replay*.bin) | sed "s|  |  $name.$backend/|" >> "$manifest"
  done
done
echo "behaviour-runs: $(grep -c . "$manifest") lines in $manifest" >&2
