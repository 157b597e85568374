# projscore: every target sets itself up on a fresh machine (venv, pip, apt).
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SYNTH := datasets/synthetic
# Run and results folders: runs/synthetic and results/synthetic, or named after DATASETS when given.
RUN ?=
OUT ?=
WORKERS ?= 2
# Real datasets: make reproduce DATASETS="scannet=/data/scannet hypersim=/data/hypersim"
DATASETS ?=
# Real scans whose realism rows stand beside the study's (the ScanNet scans beside this repository, if any).
REALDATA := ../shared/realdata/scannet
REFERENCE ?= $(if $(wildcard $(REALDATA)/scene0000_00_vert_all.npy),scannet-export=$(REALDATA),)

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-11s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml requirements.lock requirements-bootstrap.lock scripts/setup_env.sh
	@bash scripts/setup_env.sh "$(PYTHON)" "$(VENV)"
	@touch $(STAMP)

setup: $(STAMP) ## create .venv and install projscore with its test extras at the locked versions (and libusb if needed)

# Python version the lock is resolved for (the machines' CPython); UPGRADE=1 takes the newest versions.
LOCK_PYTHON := 3.11
UPGRADE ?=
lock: $(STAMP) ## regenerate requirements.lock (+ the bootstrap lock of uv) from pyproject.toml, keeping its pins
	$(BIN)/uv pip compile pyproject.toml --extra test --generate-hashes --python-version $(LOCK_PYTHON) \
	  --custom-compile-command "make lock" $(if $(UPGRADE),--upgrade,) -q -o requirements.lock
	$(if $(UPGRADE),echo uv,$(BIN)/uv --version | awk '{print "uv==" $$2}') | $(BIN)/uv pip compile - \
	  --generate-hashes --python-version $(LOCK_PYTHON) --custom-compile-command "make lock" $(if $(UPGRADE),--upgrade,) -q \
	  -o requirements-bootstrap.lock

configs: $(STAMP) ## regenerate configs/default.yaml from the config dataclasses (every key, its doc as a comment)
	$(BIN)/projscore config --defaults --out configs/default.yaml

# Test processes (pytest-xdist; each test file stays in one process, so its fixtures are built once).
TEST_WORKERS ?= $(shell nproc 2>/dev/null || echo 2)
test: $(STAMP) ## run the test suite on every core (make test-fast: without the tests marked slow)
	$(BIN)/python -m pytest tests -n $(TEST_WORKERS) --dist loadfile --durations=15

test-fast: $(STAMP) ## the fast subset of the test suite (-m "not slow")
	$(BIN)/python -m pytest tests -n $(TEST_WORKERS) --dist loadfile -m "not slow"

check: $(STAMP) ## what CI runs: ruff lint + format check, the import contracts (lint-imports), then make test
	$(BIN)/ruff check projscore tests benchmarks
	$(BIN)/ruff format --check projscore tests benchmarks
	$(BIN)/lint-imports
	$(MAKE) test

synth: $(STAMP) ## generate the default synthetic suite into datasets/synthetic (if missing)
	$(BIN)/projscore synth --suite default --out $(SYNTH) --workers $(WORKERS)

reproduce: $(STAMP) ## the whole study on the bundled synthetic suite (or DATASETS=...)
	$(BIN)/python -m projscore.cli.reproduce --synth $(SYNTH) --workers $(WORKERS) $(if $(RUN),--run $(RUN),) \
	  $(if $(OUT),--out $(OUT),) $(if $(DATASETS),--datasets "$(DATASETS)",) $(if $(REFERENCE),--reference "$(REFERENCE)",)

bench: $(STAMP) ## speed benchmarks (see benchmarks/)
	$(BIN)/projscore bench --out benchmarks/results

clean: ## remove the venv, runs and generated data
	rm -rf $(VENV) runs $(SYNTH)

.PHONY: help setup lock configs test test-fast check synth reproduce bench clean
