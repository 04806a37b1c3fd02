#!/usr/bin/env bash
# The project's test command: installs what is missing (scripts/setup.sh), checks the house style
# (rustfmt.toml's formatting, clippy with warnings as errors on every target of the workspace),
# runs every Rust test of the workspace (simulator, learner, CLI), then the Python package's lint
# (ruff) and tests, whose sweep test runs the `firefront` binary that `cargo test` has just built
# (target/debug, test profile).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
source "$here/env.sh"
cd "$root"
echo "== cargo fmt --all --check" >&2
cargo fmt --all --check
echo "== cargo clippy --workspace --all-targets -- -D warnings" >&2
cargo clippy --workspace --all-targets --quiet -- -D warnings
echo "== cargo test --workspace" >&2
# Includes the loaders' fuzzers (crates/learn/tests/fuzz_loaders.rs, docs/fuzzing.md), briefly.
export FIREFRONT_FUZZ_SECS="${FIREFRONT_FUZZ_SECS:-8}"
cargo test --workspace --quiet
echo "== python tests" >&2
FIREFRONT="$root/target/debug/firefront" "$here/test-python.sh"
