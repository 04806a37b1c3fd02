#!/usr/bin/env bash
# The learner's gradient step beside PyTorch eager's, in one run on one core (issue 9):
#   scripts/bench-step.sh [--core C] [--episodes E] [CONFIG] [section.key=value ...]
# 1. `torch_cpu_step.py 1 64` (../shared/bench, the PyTorch eager double-DQN step of the CPU
#    preset network on random data), pinned to core C (default 1);
# 2. `firefront train` on CONFIG (default configs/msta-fixed-wing-cpu-nstep5.toml) for E episodes
#    (default 48) on one libtorch thread, pinned to the same core, with validation off and every
#    `section.key=value` set (e.g. dqn.backend='"native"'); its time per gradient step comes from
#    train.csv: wall-clock over the gradient steps after learning starts, so it includes the
#    environment frames, acting and replay sampling that come with each step;
# 3. the PyTorch step again; prints both figures and their ratio.
# The machine is shared: compare only the figures of one run.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
core=1; episodes=48; config="$root/configs/msta-fixed-wing-cpu-nstep5.toml"; sets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --core) core="$2"; shift 2 ;;
    --episodes) episodes="$2"; shift 2 ;;
    -h|--help) sed -n '2,13p' "$0"; exit 0 ;;
    *=*) sets+=("$1"); shift ;;
    *) config="$1"; shift ;;
  esac
done
torch_script="$root/../shared/bench/torch_cpu_step.py"
[ -f "$torch_script" ] || { echo "bench-step: no PyTorch reference at $torch_script" >&2; exit 1; }
[ -f "$config" ] || { echo "bench-step: no config $config" >&2; exit 1; }
command -v taskset >/dev/null || { echo "bench-step: needs taskset (util-linux)" >&2; exit 1; }
"$here/setup.sh" >/dev/null
if [ -n "${FIREFRONT_BIN:-}" ]; then ff=("$FIREFRONT_BIN"); else ff=("$here/firefront"); fi
work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT
cfg="$work/config.toml"
cp "$config" "$cfg"
. "$here/toml-set.sh"
toml_set "$cfg" train eval_every 0
toml_set "$cfg" train threads 1
toml_set_all "$cfg" bench-step "${sets[@]}"
torch() { taskset -c "$core" "$root/.venv/bin/python" "$torch_script" 1 64 | awk '/pytorch eager/ { print $(NF-4) }'; }
echo "bench-step: core $core, $(basename "$config") ${sets[*]:-}" >&2
t1=$(torch)
taskset -c "$core" "${ff[@]}" train --config "$cfg" --out "$work/run" --episodes "$episodes" --threads 1 --quiet 2>/dev/null
t2=$(torch)
ours=$(awk -F, 'NR > 1 && $4 > 0 { if (!n++) { w0 = $5; g0 = $4 } w = $5; g = $4 }
  END { if (g <= g0) { print "nan"; exit } printf "%.2f", 1000 * (w - w0) / (g - g0) }' "$work/run/train.csv")
steps=$(awk -F, 'END { print $4 }' "$work/run/train.csv")
printf '%-58s %8s ms\n' "PyTorch eager step, torch_cpu_step.py 1 64 (before)" "$t1"
printf '%-58s %8s ms\n' "firefront train, per gradient step (all included, $steps steps)" "$ours"
printf '%-58s %8s ms\n' "PyTorch eager step (after)" "$t2"
awk -v a="$t1" -v b="$t2" -v o="$ours" 'BEGIN { t = (a + b) / 2; printf "ratio PyTorch / firefront: %.2fx (firefront at %.0f %% of the PyTorch step)\n", t / o, 100 * o / t }'
