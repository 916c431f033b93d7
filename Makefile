# drystone: `make demo` and `make test` set up .venv from nothing and run.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.drystone-installed

VENV_RAY ?= .venv-ray
STAMP_RAY := $(VENV_RAY)/.drystone-installed

.PHONY: demo test test-ray test-all bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test,graph,learn,workshop]'
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/drystone check examples/*.json
	mkdir -p out
	$(VENV)/bin/drystone plan --gap 10 --setup exp5.3 --budget 60 -o out/bridge-gap10.json \
		--gif out/bridge-gap10.gif --html out/bridge-gap10.html
	@echo "demo: the planned bridge is in out/bridge-gap10.json; its animation in out/bridge-gap10.gif and out/bridge-gap10.html (opens offline in a browser)"

# the playground's browser test (tests/test_playground.py) drives Debian's chromium with Playwright (whose
# own browser download cannot work here): chromium comes from apt-get where there is one (as root, or
# with sudo), Playwright from pip; where either cannot be had the test is skipped and says why
STAMP_BROWSER := $(VENV)/.drystone-browser
$(STAMP_BROWSER): $(STAMP)
	@if command -v chromium >/dev/null 2>&1; then :; \
	elif command -v apt-get >/dev/null 2>&1 && [ "$$(id -u)" = 0 ]; then \
		(apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
		|| echo "make: apt-get could not install chromium: the playground's browser test will be skipped"; \
	elif command -v apt-get >/dev/null 2>&1 && sudo -n true 2>/dev/null; then \
		(sudo -n apt-get update -qq && sudo -n env DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) \
		|| echo "make: apt-get could not install chromium: the playground's browser test will be skipped"; \
	else echo "make: no chromium and no apt-get to install it: the playground's browser test will be skipped"; fi
	@$(PY) -m pip install --quiet playwright \
		|| echo "make: pip could not install playwright: the playground's browser test will be skipped"
	touch $(STAMP_BROWSER)

test: $(STAMP) $(STAMP_BROWSER)
	$(PY) -m pytest -q

# the whole suite again in a separate venv with Ray (its RLlib pins its own gymnasium): the core must
# pass with it, and tests/test_scale.py's Ray tests run only here
$(STAMP_RAY): pyproject.toml
	$(PYTHON) -m venv $(VENV_RAY)
	$(VENV_RAY)/bin/python -m pip install --quiet --upgrade pip
	$(VENV_RAY)/bin/python -m pip install --quiet -e '.[ray,test,graph,learn,workshop]'
	touch $(STAMP_RAY)

test-ray: $(STAMP_RAY)
	$(VENV_RAY)/bin/python -m pytest -q

bench: $(STAMP)
	$(PY) -m pip install --quiet -e '.[test,bench]'
	$(PY) benchmarks/bench_sim.py --linprog
	$(PY) benchmarks/bench_render.py

clean:
	rm -rf $(VENV) $(VENV_RAY) build src/*.egg-info .pytest_cache .hypothesis
