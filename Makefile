# Two commands do everything on a fresh machine:
#   make run    set up, then open the explorer on the built-in bunny (no display: render it to out/bunny.png,
#               making out/, and print that path)
#   make test   set up, then run the test suite
PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed-$(shell cat pyproject.toml scripts/install-system-deps.sh | cksum | cut -d' ' -f1)

.PHONY: setup run render bench test lint clean

setup: $(STAMP)

$(STAMP): pyproject.toml scripts/install-system-deps.sh
	bash scripts/install-system-deps.sh
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[app,diffusion,reference,sweep,gpu,notebook,test]'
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

lint: setup
	$(VENV)/bin/ruff check sss_core plugins app tests examples
	$(VENV)/bin/lint-imports pyproject.toml

clean:
	rm -rf $(VENV) out .sss_cache
