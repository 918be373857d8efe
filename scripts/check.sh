#!/usr/bin/env bash
# The lint gate: formatting, clippy with warnings as errors, and docs without warnings.
# Run from anywhere; CI runs it before the README's test command.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
RUSTDOCFLAGS="-D warnings" cargo doc --workspace --no-deps
