# projscore: every target sets itself up on a fresh machine (venv, pip, apt).
SHELL := /bin/bash
.SHELLFLAGS := -eu -o pipefail -c
.DEFAULT_GOAL := help

PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
SYNTH := datasets/synthetic
RUN ?= runs/synthetic
OUT ?= results/synthetic
WORKERS ?= 2
# Real datasets: make reproduce DATASETS="scannet=/data/scannet hypersim=/data/hypersim"
DATASETS ?=

help: ## list the targets
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | awk -F':.*## ' '{printf "  make %-11s %s\n", $$1, $$2}'

$(STAMP): pyproject.toml
	@bash scripts/setup_env.sh "$(PYTHON)" "$(VENV)"
	@touch $(STAMP)

setup: $(STAMP) ## create .venv and install projscore with its test extras (and libusb if needed)

test: $(STAMP) ## run the test suite
	$(BIN)/python -m pytest tests

check: $(STAMP) ## what CI runs: ruff lint + format check, the import contracts (lint-imports), then make test
	$(BIN)/ruff check projscore tests benchmarks
	$(BIN)/ruff format --check projscore tests benchmarks
	$(BIN)/lint-imports
	$(MAKE) test

synth: $(STAMP) ## generate the default synthetic suite into datasets/synthetic (if missing)
	$(BIN)/projscore synth --suite default --out $(SYNTH) --workers $(WORKERS)

reproduce: $(STAMP) ## the whole study on the bundled synthetic suite (or DATASETS=...)
	$(BIN)/python -m projscore.reproduce --run $(RUN) --out $(OUT) --synth $(SYNTH) --workers $(WORKERS) $(if $(DATASETS),--datasets "$(DATASETS)",)

bench: $(STAMP) ## speed benchmarks (see benchmarks/)
	$(BIN)/projscore bench --out benchmarks/results

clean: ## remove the venv, runs and generated data
	rm -rf $(VENV) runs $(SYNTH)

.PHONY: help setup test check synth reproduce bench clean
