#!/usr/bin/env bash
# Lints python/ with ruff (`ruff check`, `ruff format --check`; settings in python/pyproject.toml),
# builds the `firefront` Python package (crates/py + python/) as a release abi3 wheel with
# maturin, installs it into the project's virtual environment `.venv` (prepared by
# scripts/setup.sh), and runs the Python test suite python/tests with pytest.
# Extra arguments go to pytest, e.g. `scripts/test-python.sh -k vector -x`.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
if [ ! -x "$venv/bin/maturin" ] || [ ! -x "$venv/bin/pytest" ] || [ ! -x "$venv/bin/ruff" ]; then
  echo "test-python: $venv lacks maturin, pytest or ruff; run scripts/setup.sh first" >&2
  exit 1
fi
# Before the build, which takes minutes: a lint finding fails at once.
(cd "$root/python" && "$venv/bin/ruff" check --quiet . && "$venv/bin/ruff" format --check --quiet .)
wheels="$root/target/wheels"
rm -f "$wheels"/firefront-*.whl
(cd "$root/python" && "$venv/bin/maturin" build --release --quiet --interpreter "$venv/bin/python" --out "$wheels")
"$venv/bin/pip" install --quiet --no-deps --force-reinstall "$wheels"/firefront-*.whl
cd "$root"
# --durations: the slowest tests, to keep CI under its 25 minutes.
exec "$venv/bin/python" -m pytest python/tests -q --durations=8 "$@"
