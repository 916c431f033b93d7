# drystone: `make demo` and `make test` set up .venv from nothing and run.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.drystone-installed

.PHONY: demo test test-all bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,graph]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/drystone check examples/*.json

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) benchmarks/bench_sim.py --linprog

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .hypothesis
