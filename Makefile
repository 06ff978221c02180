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
# confirmation (16 others, on trial seeds of their own: to check a choice made on these)
SET ?= validation

.NOTPARALLEL:  # one install at a time into .venv, even under make -j

.PHONY: demo validate test test-unit test-integration bench bench-lockstep lint schemas clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP) $(RUN_STAMP)

$(RUN_STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e .
	@touch $(RUN_STAMP)

demo: $(RUN_STAMP)
	$(VENV)/bin/alex experiment paper $(EXPERIMENT_ARGS) --out results/paper

validate: $(STAMP)
	$(PY) -m benchmarks.paper_replicates --set $(SET) -- $(EXPERIMENT_ARGS)

test: $(STAMP)
	$(PY) -m pytest -q

test-unit: $(STAMP)
	$(PY) -m pytest -q tests/unit

test-integration: $(STAMP)
	$(PY) -m pytest -q tests/integration

bench: $(STAMP)
	$(PY) -m benchmarks.bench_alex
	$(PY) -m benchmarks.bench_lockstep

lint: $(STAMP)
	$(VENV)/bin/ruff check .

schemas: $(STAMP)
	$(PY) -m schemas.export

clean:
	rm -rf $(VENV) .alex .pytest_cache .hypothesis
