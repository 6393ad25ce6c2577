# The two commands of the README: `make run` (main job) and `make test` (every test).
.PHONY: setup run test bench

setup:
	bash scripts/setup.sh

run: setup
	.venv/bin/gadp profiles check configs/grippers
	.venv/bin/gadp demo
	.venv/bin/gadp sim check G0 G1 G2 G3 G4 G5

test:
	bash scripts/test.sh

bench: setup
	.venv/bin/gadp bench projection
	cargo bench --bench projection
