# bact-symbolic: `make` sets up, derives, generates and runs the main job;
# `make test` runs the tests. Both create the virtual environment if needed.

PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: all setup derive check-generated test test-fast lint bench clean

all: derive
	$(PY) -m bact_symbolic.example

$(STAMP): pyproject.toml requirements-lock.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c requirements-lock.txt -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

## Regenerate generated/ from the derivation (byte-identical on a re-run).
derive: setup
	$(PY) -m bact_symbolic.derivation

## Fail with a diff if generated/ is not what the derivation produces.
check-generated: setup
	$(PY) -m bact_symbolic.derivation --check

test: setup
	$(PY) -m pytest

test-fast: setup
	$(PY) -m pytest -m "not slow"

lint: setup
	$(PY) -m ruff check src derivation tests benchmarks
	$(PY) -m ruff format --check src derivation tests benchmarks

bench: setup
	$(PY) benchmarks/bench_model.py

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .ruff_cache
