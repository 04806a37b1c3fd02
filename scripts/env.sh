# Sourced by the project's scripts: the build environment in which tch finds libtorch, that is
# the PyTorch 2.13.0 installed by scripts/setup.sh in the project's `.venv`.
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
export LIBTORCH_USE_PYTORCH=1
export PATH="$root/.venv/bin:$PATH"
export VIRTUAL_ENV="$root/.venv"
