# The two commands of the README: `make run` (main job) and `make test` (every test).
.PHONY: setup run test bench

setup:
	bash scripts/setup.sh

run: setup
	.venv/bin/gadp profiles check configs/grippers
	.venv/bin/gadp demo
	.venv/bin/gadp run configs/profiles/sim.yaml --episodes 2

test:
	bash scripts/test.sh

bench: setup
	.venv/bin/gadp bench projection
	.venv/bin/gadp bench stack --episodes 2
	cargo bench --bench projection
