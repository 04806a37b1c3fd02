#!/usr/bin/env bash
# Installs what Firefront needs beyond Rust into a project-local virtual environment `.venv`:
# PyTorch 2.13.0 (whose libtorch the learner links through tch 0.26; newer wheels break tch 0.26)
# and the Python test tools. Idempotent: a second run only checks. Called by scripts/run.sh and
# scripts/test.sh; run it by hand to prepare a machine.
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
if ! "$venv/bin/python" -c 'import maturin, pytest, pettingzoo, gymnasium, numpy' 2>/dev/null; then
  echo "setup: installing the Python build and test tools into $venv" >&2
  "$venv/bin/pip" install --quiet "maturin>=1.9,<2" "pytest>=8" "numpy>=1.26" "pettingzoo==1.27.*" "gymnasium==1.4.*"
fi
