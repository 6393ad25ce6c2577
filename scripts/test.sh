#!/usr/bin/env bash
# Runs every test: the lints, the cargo suite (unit, integration, property tests, and the
# criterion bench once in test mode) and the pytest suite against the freshly built extension.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== lints (rustfmt, clippy, ruff: line length 100 in Rust, 110 in Python)"
cargo fmt --all --check
cargo clippy --workspace --all-targets -- -D warnings
cargo clippy --workspace --all-targets --features gadp_core/python -- -D warnings  # the bindings too
.venv/bin/ruff check python tests
.venv/bin/ruff format --check python tests
echo "== cargo test"
cargo test --workspace --all-targets
cargo test --workspace --doc
echo "== pytest"
.venv/bin/python -m pytest
