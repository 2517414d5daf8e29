# bact-symbolic: `make` sets up, derives, generates, builds the report and
# runs the main job (the paper's validation, the discrepancy workflow on the
# paper's static data);
# `make test` runs the tests. Both create the virtual environment if needed.

PYTHON ?= python3
VENV ?= .venv
# OpenBLAS picks its kernels by processor at run time (AVX-512 ones on some, AVX2 on others), and
# their roundings differ in the last bits: enough to move a root-locus branch through a double
# root and change the committed figures' bytes. The report and the tests pin the AVX2 kernels,
# which every x86-64 processor of the last decade runs (found: a figure derived on another
# processor differed from the committed one).
ifeq ($(shell uname -m),x86_64)
export OPENBLAS_CORETYPE ?= Haswell
endif
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: all setup derive check-generated report tex-tools test test-fast lint bench clean

all: report
	$(PY) -m bact_symbolic validate
	$(PY) -m bact_symbolic discrepancy src/bact_symbolic/data/examples/paper-table6

$(STAMP): pyproject.toml requirements-lock.txt
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -c requirements-lock.txt -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

## Regenerate generated/ from the derivation (byte-identical on a re-run):
## the Python modules, the MATLAB/Octave functions (generated/matlab), the
## report's LaTeX and figures, and its PDF where TeX is installed.
derive: setup
	$(PY) -m bact_symbolic.derivation
	$(PY) -m bact_symbolic.report --pdf-if-available
	$(PY) -m bact_symbolic.discrepancy.effects README.md

## Fail with a diff if generated/ is not what the derivation produces.
check-generated: setup
	$(PY) -m bact_symbolic.derivation --check
	$(PY) -m bact_symbolic.report --check

## Install (as root) or name the Debian TeX packages the report needs (.ci/tex-packages.txt).
tex-tools:
	@bash .ci/install-tex

## Build generated/report/bact-derivation.pdf (latexmk, fixed SOURCE_DATE_EPOCH: reproducible).
report: setup tex-tools
	$(PY) -m bact_symbolic.derivation
	$(PY) -m bact_symbolic.report --pdf --build-dir build/report

test: setup tex-tools
	$(PY) -m pytest

test-fast: setup
	$(PY) -m pytest -m "not slow"

lint: setup
	$(PY) -m ruff check src derivation tests benchmarks
	$(PY) -m ruff format --check src derivation tests benchmarks

## The side-by-side table of issue 14 (ours / peer, same run) and the growth
## curves, into build/bench/; BENCH_FLAGS=--discrepancy adds the (slow)
## discrepancy rows and series. Then the per-topic benchmark scripts.
BENCH_FLAGS ?=
bench: setup
	$(PY) benchmarks/ratios.py $(BENCH_FLAGS)
	$(PY) benchmarks/growth.py $(BENCH_FLAGS)
	$(PY) benchmarks/bench_model.py
	$(PY) benchmarks/bench_analyses.py
	$(PY) benchmarks/bench_kernels.py
	$(PY) benchmarks/bench_montecarlo.py
	$(PY) benchmarks/bench_discrepancy.py
	$(PY) benchmarks/bench_sensitivity.py
	$(PY) benchmarks/bench_closed_loop.py
	$(PY) benchmarks/bench_export.py

clean:
	rm -rf $(VENV) build dist src/*.egg-info .pytest_cache .ruff_cache
