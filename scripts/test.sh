#!/usr/bin/env bash
# Runs every test: the cargo suite (unit, integration, property tests, and the criterion bench
# once in test mode) and the pytest suite against the freshly built extension.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
echo "== cargo test"
cargo test --workspace --all-targets
cargo test --workspace --doc
echo "== pytest"
.venv/bin/python -m pytest
