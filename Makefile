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

DEMO_EPISODE := examples/episodes/arch-gap3.json

demo: $(STAMP)
	$(VENV)/bin/drystone check examples/*.json
	mkdir -p out
	$(VENV)/bin/drystone render $(DEMO_EPISODE) -o out/demo.gif --forces --crop
	$(VENV)/bin/drystone render $(DEMO_EPISODE) -o out/demo.html --forces --crop --colorbar
	@echo "demo: the animation of $(DEMO_EPISODE) is in out/demo.gif and out/demo.html (open it in a browser; it works offline)"

test: $(STAMP)
	$(PY) -m pytest -q

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) benchmarks/bench_sim.py --linprog
	$(PY) benchmarks/bench_render.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache .hypothesis
