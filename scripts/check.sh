#!/usr/bin/env bash
# `make check`, the fast tier: the lints, then the unit and property tests only (cargo's library
# and integration tests; the pytest tests without the slow, stack, root or browser marks: no stack
# processes, no emulator episodes, no training). It assumes `make setup` ran: it never installs,
# and refuses a Rust core in the venv older than its sources (the tests would test the old one).
#   bash scripts/check.sh          lints + tests
#   bash scripts/check.sh lint     the lints alone (scripts/test.sh runs them too)
set -euo pipefail
cd "$(dirname "$0")/.."

FAST_TIER="not slow and not stack and not root and not browser"

lint() {
  echo "== lints (rustfmt, clippy, ruff: line length 100 in Rust, 110 in Python)"
  cargo fmt --all --check
  cargo clippy --workspace --all-targets -- -D warnings
  cargo clippy --workspace --all-targets --features gadp_core/python -- -D warnings  # the bindings too
  .venv/bin/ruff check python tests
  .venv/bin/ruff format --check python tests
}

need_setup() {
  [ -x .venv/bin/python ] || { echo "check: no .venv: run \`make setup\` first" >&2; exit 1; }
  local core
  core=$(ls python/gadp_stack/core.*.so 2>/dev/null | head -n 1)
  [ -n "$core" ] || { echo "check: the Rust core is not built: run \`make setup\`" >&2; exit 1; }
  local newer
  newer=$(find crates Cargo.toml Cargo.lock -newer "$core" \( -name '*.rs' -o -name 'Cargo.*' \) -print -quit)
  if [ -n "$newer" ]; then
    echo "check: $newer is newer than $core: run \`make setup\` to rebuild the core" >&2
    exit 1
  fi
}

case "${1:-all}" in
  lint)
    need_setup
    lint
    ;;
  all)
    need_setup
    lint
    echo "== cargo test (library and integration tests)"
    cargo test --workspace --lib --tests
    echo "== pytest -m \"$FAST_TIER\""
    .venv/bin/python -m pytest -q -m "$FAST_TIER"
    ;;
  *)
    echo "usage: bash scripts/check.sh [lint|all]" >&2
    exit 2
    ;;
esac
