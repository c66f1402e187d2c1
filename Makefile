# Two commands do everything on a fresh machine:
#   make run    set up, then open the explorer on the built-in bunny (no display: render it to out/bunny.png,
#               making out/, and print that path)
#   make test   set up, then run the test suite
# Both install from requirements/lock.txt, the one environment that was tested (Python 3.11, Linux x86_64).
# make lock refreshes that file from pyproject.toml on purpose; make test-latest tries the newest allowed versions.
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
LOCK := requirements/lock.txt
STAMP := $(VENV)/.installed-$(shell cat $(LOCK) pyproject.toml scripts/install-system-deps.sh | cksum | cut -d' ' -f1)
UV_PIN = $(shell grep '^uv==' $(LOCK))

.PHONY: setup run render bench test test-latest docs lock lint clean

setup: $(STAMP)

$(STAMP): $(LOCK) pyproject.toml scripts/install-system-deps.sh
	bash scripts/install-system-deps.sh
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet '$(UV_PIN)'
	$(VENV)/bin/uv pip sync --quiet --python $(PY) $(LOCK)
	$(VENV)/bin/uv pip install --quiet --python $(PY) --no-deps -e .
	rm -f $(VENV)/.installed-*
	touch $@

run: setup
	$(VENV)/bin/sss-explorer --output out/bunny.png

render: setup
	mkdir -p out
	$(VENV)/bin/sss render --model bunny --out out/bunny.png --fields out/bunny.vti --surface out/bunny.vtp --json out/bunny.json

bench: setup
	mkdir -p out
	$(VENV)/bin/sss bench --models bunny --resolutions 64,128 --repeats 5 --json out/bench.json

test: setup
	$(PY) -m pytest

# The docs site into docs/_build/html, offline, warnings as errors (the gallery's examples run as it builds).
docs: setup
	$(PY) -m sphinx -W --keep-going -b html -q docs docs/_build/html

# Refresh the lock from pyproject.toml (all extras) for the tested platform: run it when a dependency is added
# or a range changes, or to take newer releases on purpose; then make test and commit the lock with the change.
lock:
	$(if $(wildcard $(VENV)/bin/uv),$(VENV)/bin/uv,uv) pip compile pyproject.toml --all-extras --python-version 3.11 \
	  --python-platform x86_64-manylinux_2_36 --no-header --quiet -o $(LOCK)

# The newest versions pyproject.toml allows, in their own environment: finds breakage early; CI uses the lock.
test-latest:
	bash scripts/install-system-deps.sh
	test -x .venv-latest/bin/python || $(PYTHON) -m venv .venv-latest
	.venv-latest/bin/python -m pip install --quiet --upgrade pip
	.venv-latest/bin/python -m pip install --quiet --upgrade -e '.[app,diffusion,reference,sweep,gpu,notebook,test,docs]'
	.venv-latest/bin/python -m pytest

lint: setup
	$(VENV)/bin/ruff check sss_core plugins app tests examples
	$(VENV)/bin/lint-imports pyproject.toml

clean:
	rm -rf $(VENV) .venv-latest out .sss_cache docs/_build
