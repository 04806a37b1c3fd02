#!/usr/bin/env bash
# Installs what Firefront needs beyond Rust into a project-local virtual environment `.venv`:
# PyTorch 2.13.0 (whose libtorch the learner links through tch 0.26; newer wheels break tch 0.26),
# the Python build and test tools (maturin, pytest, and ruff, pinned because its findings change
# between versions), and the training libraries whose recipes docs/python.md gives and
# python/tests runs (Stable-Baselines3, SuperSuit, Ray with RLlib; Ray also runs the sweeps of
# `python -m firefront.sweep`), and ONNX with ONNX Runtime, which check `firefront export --onnx`. Every install after torch's goes through scripts/constraints.txt,
# so pip never replaces torch, Gymnasium or PettingZoo. Idempotent: a second run only checks.
# Called by scripts/firefront and scripts/test.sh; run it by hand to prepare a machine.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
py="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
  echo "setup: creating $venv" >&2
  "$py" -m venv "$venv"
fi
have_torch=$("$venv/bin/python" -c 'import torch; print(torch.__version__)' 2>/dev/null || true)
if [ "${have_torch%%+*}" != "2.13.0" ]; then
  echo "setup: installing torch==2.13.0 into $venv (about 2.8 GB, once)" >&2
  "$venv/bin/pip" install --quiet "torch==2.13.0"
fi
ruff_version=0.17.5
if ! "$venv/bin/python" -c 'import maturin, pytest, pettingzoo, gymnasium, numpy' 2>/dev/null ||
  [ "$("$venv/bin/ruff" --version 2>/dev/null)" != "ruff $ruff_version" ]; then
  echo "setup: installing the Python build and test tools into $venv" >&2
  "$venv/bin/pip" install --quiet -c "$root/scripts/constraints.txt" "maturin>=1.9,<2" "pytest>=8" "ruff==$ruff_version" \
    "numpy>=1.26" "pettingzoo==1.27.*" "gymnasium==1.4.*"
fi
# ray[rllib] pins gymnasium==1.2.2, which the package's gymnasium 1.4 rules out: install Ray with
# its Tune extra and RLlib's other requirements (those of ray 2.61.0's `rllib` extra) by name.
# The check looks the modules up without importing them (importing RLlib takes seconds).
if ! "$venv/bin/python" -c 'import importlib.util as u, sys; sys.exit(any(u.find_spec(m) is None for m in ("stable_baselines3", "supersuit", "ray", "tree", "lz4", "ormsgpack", "scipy")))' 2>/dev/null; then
  echo "setup: installing Stable-Baselines3, SuperSuit and Ray (RLlib, Tune) into $venv" >&2
  "$venv/bin/pip" install --quiet -c "$root/scripts/constraints.txt" \
    "stable-baselines3==2.9.2" "supersuit==3.11.0" "ray[tune]==2.61.0" \
    "dm_tree" "lz4" "ormsgpack>=1.7.0" "pyyaml" "scipy"
  have_torch=$("$venv/bin/python" -c 'import torch; print(torch.__version__)')
  if [ "${have_torch%%+*}" != "2.13.0" ]; then
    echo "setup: torch $have_torch in $venv after installing, expected 2.13.0 (tch 0.26 links it)" >&2
    exit 1
  fi
fi
# The ONNX export's tests: onnx checks the file, onnxruntime runs it (python/tests/test_policy.py).
if ! "$venv/bin/python" -c 'import importlib.util as u, sys; sys.exit(any(u.find_spec(m) is None for m in ("onnx", "onnxruntime")))' 2>/dev/null; then
  echo "setup: installing onnx and onnxruntime into $venv" >&2
  "$venv/bin/pip" install --quiet -c "$root/scripts/constraints.txt" "onnx==1.23.2" "onnxruntime==1.32.0"
fi
