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

test: install
	$(BIN)/pytest -m "not slow" -q

test-all: install
	$(BIN)/pytest -q

.venv-sb3/bin/python: benchmarks/requirements-sb3.txt
	$(PYTHON) -m venv .venv-sb3
	.venv-sb3/bin/pip install --quiet -r benchmarks/requirements-sb3.txt
	touch $@

bench-throughput: install .venv-sb3/bin/python
	$(BIN)/python benchmarks/throughput.py --sb3-python .venv-sb3/bin/python --out benchmarks/results/throughput-hopper.json

clean:
	rm -rf $(VENV) .pytest_cache
