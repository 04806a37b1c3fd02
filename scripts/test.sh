#!/usr/bin/env bash
# The project's test command: installs what is missing (scripts/setup.sh), checks the house style
# (rustfmt.toml's formatting, no ordinal history in docs/, models/ and configs/, no import
# circles, clippy with warnings as errors on every target of the workspace, rustdoc's links),
# runs every Rust test of the workspace (simulator, learner, CLI), then the Python package's lint
# (ruff) and tests, whose sweep test runs the `firefront` binary that `cargo test` has just built
# (target/debug, test profile).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$here/setup.sh"
source "$here/env.sh"
cd "$root"
# Each phase's header says how long the run has taken so far (CI must stay under 25 minutes).
phase() { echo "== $1 (at $((SECONDS / 60)) min $((SECONDS % 60)) s)" >&2; }
phase "cargo fmt --all --check"
cargo fmt --all --check
phase "docs speak of the project (scripts/check-doc-history.sh)"
"$here/check-doc-history.sh"
phase "no module imports one that imports it back (scripts/check-imports.py)"
python3 "$here/check-imports.py"
phase "cargo clippy --workspace --all-targets -- -D warnings"
cargo clippy --workspace --all-targets --quiet -- -D warnings
phase "cargo doc --workspace --no-deps (warnings as errors)"
# The module docs are the reference pages: a broken intra-doc link fails, as a lint does.
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps --quiet
phase "cargo test --workspace"
# Includes the loaders' fuzzers (crates/learn/tests/fuzz_loaders.rs, docs/fuzzing.md), briefly.
export FIREFRONT_FUZZ_SECS="${FIREFRONT_FUZZ_SECS:-8}"
cargo test --workspace --quiet
phase "python tests"
FIREFRONT="$root/target/debug/firefront" "$here/test-python.sh"
phase "done"
