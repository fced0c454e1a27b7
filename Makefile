# `make demo` and `make test` work on a fresh machine: they create .venv and install the
# pinned dependencies first.
PY      ?= python3
VENV    := .venv
BIN     := $(VENV)/bin
STAMP   := $(VENV)/.installed
export JAX_ENABLE_X64 := 1
export MPLBACKEND := Agg

.PHONY: setup demo test test-fast lint bench floors clean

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

bench: setup
	for f in benchmarks/bench_*.py; do $(BIN)/python $$f || exit 1; done

# the lowest versions pyproject.toml admits, installed into a scratch venv and smoke-tested
# (needs PyPI; not part of `make test`)
floors:
	bash tools/check_floors.sh

clean:
	rm -rf $(VENV) out .pytest_cache .ruff_cache
