# `make demo` and `make test` work on a fresh machine: they create .venv and install the
# pinned dependencies first.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export JAX_ENABLE_X64 := 1
export MPLBACKEND := Agg

.PHONY: setup demo test test-fast lint bench peers floors clean

setup: $(STAMP)

$(STAMP): pyproject.toml requirements.lock
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -r requirements.lock
	$(BIN)/python -m pip install -q --no-deps --no-build-isolation -e . || $(BIN)/python -m pip install -q --no-deps -e .
	# gr1py generates its parser tables on first import; do it once here, not inside a test.
	$(BIN)/python -W ignore -c "import gr1py.form.gr1c" >/dev/null 2>&1 || true
	touch $(STAMP)

demo: setup
	$(BIN)/barrierplan run --out out/demo

test: setup lint
	$(BIN)/python -m pytest -q

test-fast: setup
	$(BIN)/python -m pytest -q -m "not slow"

lint: setup
	$(BIN)/ruff check src tests benchmarks examples

# The crazyflow peer lives in a venv of its own, so that its jax never replaces ours.
CRAZYFLOW_VENV ?= .peers/crazyflow
CRAZYFLOW_PY   := $(CRAZYFLOW_VENV)/bin/python
export CRAZYFLOW_PYTHON := $(CRAZYFLOW_PY)

# bench_loop.py compares against crazyflow run from its own venv (`make peers` creates it;
# without it that row is skipped with the reason printed).
bench: setup
	test -x $(CRAZYFLOW_PY) || echo "crazyflow peer absent: run 'make peers' to compare against it"
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

peers:
	test -x $(CRAZYFLOW_PY) || $(PY) -m venv $(CRAZYFLOW_VENV)
	$(CRAZYFLOW_PY) -m pip install -q crazyflow==0.4.0

# the lowest versions pyproject.toml admits, installed into a scratch venv and smoke-tested
# (needs PyPI; not part of `make test`)
floors:
	bash tools/check_floors.sh

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
