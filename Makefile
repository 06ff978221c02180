# Two commands on a fresh machine: `make demo` and `make test`.
# Each creates .venv when it is missing or older than pyproject.toml.
PYTHON ?= python3
VENV   := .venv
STAMP  := $(VENV)/.installed
PY     := $(VENV)/bin/python
# the learners' config (alex_agent.presets): make demo LEARNER=spec (or memory); see README
LEARNER ?= consistent
# the distance sensor: make demo BEAM=20:5 (5 rays over +-20 degrees); 0:1 is one thin ray
BEAM ?= 0:1
# the obstacles' colour: yellow, which the camera reports; make demo OBSTACLES=grey hides them
OBSTACLES ?= yellow
# make validate's teaching replicates: validation (8, ~7 min) or validation-16 (~14 min)
SET ?= validation

.PHONY: demo validate test test-unit test-integration bench bench-lockstep lint schemas clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install -q -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/alex experiment paper --learner $(LEARNER) --beam $(BEAM) --obstacles $(OBSTACLES) \
		--out results/paper

validate: $(STAMP)
	$(PY) benchmarks/paper_replicates.py --set $(SET) -- --learner $(LEARNER) --beam $(BEAM) \
		--obstacles $(OBSTACLES)

test: $(STAMP)
	$(PY) -m pytest -q

test-unit: $(STAMP)
	$(PY) -m pytest -q tests/unit

test-integration: $(STAMP)
	$(PY) -m pytest -q tests/integration

bench: $(STAMP)
	$(PY) benchmarks/bench_alex.py
	$(PY) benchmarks/bench_lockstep.py

lint: $(STAMP)
	$(VENV)/bin/ruff check .

schemas: $(STAMP)
	$(PY) -m schemas.export

clean:
	rm -rf $(VENV) .alex .pytest_cache .hypothesis
