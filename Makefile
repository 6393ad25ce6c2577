# The two commands of the README: `make run` (main job) and `make test` (every test); `make check`
# is the fast tier (lints, unit and property tests; no stack, no emulator episodes) after `make setup`.
.PHONY: setup run check test bench

setup:
	bash scripts/setup.sh

run: setup
	.venv/bin/gadp profiles check configs/grippers
	.venv/bin/gadp demo
	.venv/bin/gadp run configs/profiles/sim.yaml --episodes 2

check:
	bash scripts/check.sh

test:
	bash scripts/test.sh

bench: setup
	.venv/bin/gadp bench projection
	.venv/bin/gadp bench stack --episodes 2
	cargo bench --bench projection
