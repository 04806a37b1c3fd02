#!/usr/bin/env bash
# `firefront eval --json` of every shipped model (and the built-in policies) on the first 20 test
# seeds, one thread, reduced to one checksum per model and UAV type, to prove that a refactor
# leaves deployment unchanged (issue 35):
#   scripts/behaviour-eval.sh OUT        writes OUT/eval.txt: `name.uav  sha256-prefix`
# The timing fields (env_steps_per_sec, seconds, threads) are left out of each JSON object, its
# keys sorted. Compare two files with `diff`. FIREFRONT_BIN: the binary (default
# target/release/firefront, built by scripts/firefront).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
[ $# -eq 1 ] || { echo "usage: scripts/behaviour-eval.sh OUT" >&2; exit 2; }
out="$1"
ff="${FIREFRONT_BIN:-$root/target/release/firefront}"
[ -x "$ff" ] || { echo "behaviour-eval: no binary $ff (build with scripts/firefront --help)" >&2; exit 1; }
py="$root/.venv/bin/python"
[ -x "$py" ] || py=python3
mkdir -p "$out"
list="$out/eval.txt"
: > "$list"
digest() {
  "$py" -c 'import hashlib, json, sys
d = json.load(sys.stdin)
def strip(v):
    if isinstance(v, dict):
        return {k: strip(x) for k, x in v.items() if k not in ("env_steps_per_sec", "seconds", "threads")}
    if isinstance(v, list):
        return [strip(x) for x in v]
    return v
print(hashlib.sha256(json.dumps(strip(d), sort_keys=True).encode()).hexdigest()[:16])'
}
run() { # name uav args...
  local name="$1" uav="$2"; shift 2
  echo "behaviour-eval: $name on $uav" >&2
  local sum
  sum="$("$ff" eval "$@" --uav "$uav" --episodes 20 --threads 1 --json | digest)"
  printf '%-70s %s\n' "$name.$uav" "$sum" >> "$list"
}
for p in heuristic oracle random still; do
  for uav in fixed-wing multi-copter; do run "$p" "$uav" --policy "$p"; done
done
for m in "$root"/models/*/; do
  m="${m%/}"
  [ -f "$m/config.toml" ] || continue
  uav="$(grep -m1 -E '^kind *=' "$m/config.toml" | sed -E 's/.*"(.*)".*/\1/')"
  run "$(basename "$m")" "$uav" --policy "$m"
done
echo "behaviour-eval: $(grep -c . "$list") lines in $list" >&2
