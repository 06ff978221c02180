# Two commands on a fresh machine: `make demo` and `make test`.
# Each creates .venv when it is missing or older than pyproject.toml: `make demo` with
# what runs only (a quarter less install time), everything else with the dev tools too.
PYTHON ?= python3
VENV   := .venv
STAMP  := $(VENV)/.installed
RUN_STAMP := $(VENV)/.installed-run
PY     := $(VENV)/bin/python
# Options left empty take the experiment's own defaults (alex experiment paper --help):
# make demo LEARNER=spec (or memory: alex_agent.presets; see README), BEAM=20:5 (5 rays
# over +-20 degrees; 0:1 is one thin ray), OBSTACLES=grey (hidden from the camera),
# NUDGES=0 (the demonstrations' nudges: a chance per tick, services/world/nudge.py),
# CORRECTION_NUDGES=0 (the corrected runs' nudges: one rate, or one per stage 1a,1b,2,3)
LEARNER ?=
BEAM ?=
OBSTACLES ?=
NUDGES ?=
CORRECTION_NUDGES ?=
EXPERIMENT_ARGS = $(if $(LEARNER),--learner $(LEARNER)) $(if $(BEAM),--beam $(BEAM)) \
	$(if $(OBSTACLES),--obstacles $(OBSTACLES)) $(if $(NUDGES),--nudges $(NUDGES)) \
	$(if $(CORRECTION_NUDGES),--correction-nudges $(CORRECTION_NUDGES))
# make validate's teaching replicates: validation (8, ~8 min), validation-16 (~16 min), or
# confirmation (16 others, on trial seeds of their own: to check a choice made on these), or
# held-out (16 more, declared for the learner that generalises: run once, at the end)
SET ?= validation

.NOTPARALLEL:  # one install at a time into .venv, even under make -j

.DEFAULT_GOAL := help
.PHONY: help demo validate test test-unit test-integration bench faults link-cut fuzz lint format schemas clean

help:  ## this list
	@grep -E '^[a-z-]+:.*## ' $(MAKEFILE_LIST) | sed -E 's/:.*## /\t/' | expand -t 18

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP) $(RUN_STAMP)

$(RUN_STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e .
	@touch $(RUN_STAMP)

demo: $(RUN_STAMP)  ## the paper's four-stage experiment over the bus; prints its table
	$(VENV)/bin/alex experiment paper $(EXPERIMENT_ARGS) --out results/paper

validate: $(STAMP)  ## the experiment over a replicate set in one process (SET=...)
	$(PY) -m benchmarks.paper_replicates --set $(SET) -- $(EXPERIMENT_ARGS)

test: $(STAMP)  ## every test: unit, integration, end to end
	$(PY) -m pytest -q

test-unit: $(STAMP)  ## unit tests only
	$(PY) -m pytest -q tests/unit

test-integration: $(STAMP)  ## integration tests only (a real router on loopback)
	$(PY) -m pytest -q tests/integration

bench: $(STAMP)  ## the learner's and the bus's benchmarks
	$(PY) -m benchmarks.bench_alex
	$(PY) -m benchmarks.fixed_tasks
	$(PY) -m benchmarks.bench_lockstep
	$(PY) -m benchmarks.bench_system

faults: $(STAMP)  ## kill, freeze, restart every service of a running system: the fault table
	$(PY) -m benchmarks.fault_matrix --out results/faults.json

link-cut: $(STAMP)  ## two hosts in network namespaces, their link cut for 10 s (root)
	$(PY) -m benchmarks.link_cut --runs 3 --out results/link_cut.json

fuzz: $(STAMP)  ## 10,000 bad payloads on every key and queryable, and the dashboard's API
	$(PY) -m benchmarks.fuzz_keys --per-key 10000 --out results/fuzz.json

lint: $(STAMP)  ## ruff check, ruff format --check, mypy on the contract, platform and learner
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/mypy

format: $(STAMP)  ## rewrite the sources in ruff's format
	$(VENV)/bin/ruff check --fix --select I .
	$(VENV)/bin/ruff format .

schemas: $(STAMP)  ## export the wire models' JSON Schemas to schemas/json
	$(PY) -m schemas.export

clean:  ## remove the venv and the local state
	rm -rf $(VENV) .alex .pytest_cache .hypothesis
