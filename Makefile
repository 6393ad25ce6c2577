# The two commands of the README: `make run` (main job) and `make test` (every test).
.PHONY: setup run test bench

setup:
	bash scripts/setup.sh

run: setup
	.venv/bin/gadp profiles check configs/grippers
	.venv/bin/gadp demo

test:
	bash scripts/test.sh

bench: setup
	.venv/bin/gadp bench projection
	cargo bench --bench projection
