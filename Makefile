# Set-up and the two commands of the README. `make demo` and `make test` create .venv
# with the pinned versions of requirements.lock on first use.
PYTHON ?= python3.11
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test test-all install bench-throughput clean

$(BIN)/acganirl: pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -c requirements.lock -e ".[test]"
	touch $@

install: $(BIN)/acganirl

demo: install
	$(BIN)/acganirl demo

# The quick tier: exact math, invariants, bad input, resume and short smoke runs, on 2 workers.
test: install
	$(BIN)/pytest -q -n 2 -m "not slow and not bench and not ray"

# Every tier: the quick one, then learning runs (slow), bench suites (bench) and Ray clusters (ray).
test-all: test
	$(BIN)/pytest -q -n 2 --dist loadfile -m "slow or bench or ray"

.venv-sb3/bin/python: benchmarks/requirements-sb3.txt
	$(PYTHON) -m venv .venv-sb3
	.venv-sb3/bin/pip install --quiet -r benchmarks/requirements-sb3.txt
	touch $@

bench-throughput: install .venv-sb3/bin/python
	$(BIN)/python benchmarks/throughput.py --peers-python .venv-sb3/bin/python --out benchmarks/results/throughput-peers-hopper.json

clean:
	rm -rf $(VENV) .pytest_cache
