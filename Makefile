# The project's commands. `make demo` and `make test` set up everything they need first.
SHELL := /bin/bash
.DEFAULT_GOAL := help
ENV := source ./env.sh
PYTEST_ARGS ?=

.PHONY: help setup demo test lint bench lock clean

help:  ## list the targets
	@grep -E '^[a-z]+:.*## ' $(MAKEFILE_LIST) | sed 's/:.*## /\t/' | expand -t 10

setup:  ## venv + pinned deps + colcon workspace (idempotent, seconds when nothing changed)
	@tools/setup.sh

demo: setup  ## main job: end-worn deceleration runs, passive and active, lockstep, recorded to MCAP
	@$(ENV) && python launch_scripts/demo.py $(DEMO_ARGS)

test: setup  ## the whole test suite (unit, integration over real DDS, end-to-end)
	@$(ENV) && tools/run_tests.sh $(PYTEST_ARGS)

lint: setup  ## ruff
	@$(ENV) && ruff check .

bench: setup  ## benchmarks: print figures, save JSON under bench/results/
	@$(ENV) && for b in bench/bench_*.py; do echo "== $$b"; python "$$b" || exit 1; done

lock:  ## re-pin requirements/requirements.lock from requirements/requirements.in
	@.venv/bin/uv pip compile --python-version 3.11 requirements/requirements.in -o requirements/requirements.lock

clean:  ## remove the workspace build (keeps the venv)
	rm -rf ros2_ws/build ros2_ws/install ros2_ws/log .venv/.stamps/ws
