#!/usr/bin/env bash
# `make test`, every test (what .ci/run calls): set-up, the lints, the cargo suite (unit,
# integration, property tests, and the criterion bench once in test mode) and the whole pytest
# suite, every tier (slow, stack, root, browser included), against the freshly built extension.
# `make check` (scripts/check.sh) is the fast tier of the same.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
bash scripts/check.sh lint
echo "== cargo test"
cargo test --workspace --all-targets
cargo test --workspace --doc
echo "== pytest (every tier)"
.venv/bin/python -m pytest --durations=15  # the slowest named: the suite sits near its 25-minute budget
