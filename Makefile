# drystone: `make demo` and `make test` set up .venv from nothing and run.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.drystone-installed

.PHONY: demo test test-all bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,graph,learn]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/drystone check examples/*.json
	mkdir -p out
	$(VENV)/bin/drystone plan --gap 10 --setup exp5.3 --budget 60 -o out/bridge-gap10.json \
		--gif out/bridge-gap10.gif --html out/bridge-gap10.html
	@echo "demo: the planned bridge is in out/bridge-gap10.json; its animation in out/bridge-gap10.gif and out/bridge-gap10.html (opens offline in a browser)"

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) benchmarks/bench_sim.py --linprog
	$(PY) benchmarks/bench_render.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .hypothesis
