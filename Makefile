# f2bp-sym: every target sets up (or reuses) the virtual environment it needs.
PYTHON ?= python3
VENV   := .venv
PY     := $(VENV)/bin/python
STAMP  := $(VENV)/.installed-test
PLOT_STAMP  := $(VENV)/.installed-plot
BENCH_STAMP := $(VENV)/.installed-bench
# slow symbolic and long-integration checks run in CI (CI=true) or with F2BP_SLOW=1
PYTEST_SLOW := $(if $(or $(CI),$(F2BP_SLOW)),--slow,)

.PHONY: all venv derive check-generated lint test test-fast demo bench clean

all: test

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[derive,test,plot,ensemble]'
	touch $@

$(PLOT_STAMP): $(STAMP)
	$(PY) -m pip install --quiet -e '.[derive,test,plot,ensemble]'
	touch $@

$(BENCH_STAMP): $(PLOT_STAMP)
	$(PY) -m pip install --quiet -e '.[derive,test,plot,ensemble,bench]' || \
	  (echo "heyoka unavailable: benchmarks run without it"; $(PY) -m pip install --quiet -e '.[derive,test,plot,ensemble]')
	touch $@

venv: $(STAMP)

## derive: run the symbolic derivation and regenerate everything in generated/ (staged: generated/
## is replaced only when every verification row has its expected status)
derive: $(STAMP)
	$(PY) derive/derive_all.py --out generated

## check-generated: fail, with a unified diff, if `make derive` would change generated/; locally
## it ends in well under a second when the input fingerprint in generated/manifest.json matches
## (CI=true, or `derive/check_generated.py --full`, always regenerates and diffs)
check-generated: $(STAMP)
	$(PY) derive/check_generated.py

## lint: ruff, and the layer rules (import-linter contracts in pyproject.toml, and the AST
## checks of tests/test_layers.py: lazy imports, module cycles, generated code, C includes)
lint: $(STAMP)
	$(PY) -m ruff check $(wildcard src tests derive benchmarks tools)
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q -p no:cacheprovider tests/test_layers.py

## test: drift check, lint, and the test suite (slow checks too under CI=true or F2BP_SLOW=1)
test: $(STAMP)
	$(MAKE) --no-print-directory check-generated
	$(MAKE) --no-print-directory lint
	$(PY) -m pytest $(PYTEST_SLOW)

test-fast: $(STAMP)
	$(PY) -m pytest -x -q

## demo: the shipped Didymos scenario, with plots in out/didymos/
demo: $(PLOT_STAMP)
	$(VENV)/bin/f2bp simulate didymos -o out/didymos/run.npz --plot out/didymos

## bench: benchmarks side by side with lambdify, SciPy and heyoka -> benchmarks/results.md
bench: $(BENCH_STAMP)
	$(PY) benchmarks/run_all.py --out benchmarks/results.md

clean:
	rm -rf $(VENV) build dist src/*.egg-info out

## mutation-check: plant the mutations of tools/mutations.toml in a temporary copy, one at a
## time, and check that the tests named for each fail (a few minutes; also run by the slow
## test tests/test_mutations.py under CI)
.PHONY: mutation-check
mutation-check: $(STAMP)
	$(PY) tools/mutation_check.py
