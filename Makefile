# Two entry points (see README):  make run   -> build FMUs + SSP, simulate the paper's closed loop
#                                 make test  -> the test suite
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup run build test test-fast cross-tool bench report design docs clean

$(STAMP): pyproject.toml
	bash scripts/install_system_deps.sh
	bash scripts/install_omsimulator.sh
	$(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[test]'
	touch $(STAMP)

setup: $(STAMP)

run: $(STAMP)
	$(PY) -m ssp paper --out-dir build

build: $(STAMP)
	$(PY) -m ssp build --out-dir build

test: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(PY) -m pytest -q

# the unit tier: no test marked slow or cross_tool (under a minute)
test-fast: $(STAMP)
	$(VENV)/bin/ruff check .
	$(VENV)/bin/mypy
	$(PY) -m pytest -q -m "not slow and not cross_tool"

cross-tool: $(STAMP)
	$(PY) -m ssp build --out-dir build
	$(PY) -m ssp cross-tool build/system.ssp

bench: $(STAMP)
	$(PY) -m ssp build --out-dir build
	$(PY) -m ssp bench --ssp build/system.ssp --json build/bench.json

report: $(STAMP)
	$(PY) -m ssp build --out-dir build
	$(PY) -m ssp report --ssp build/system.ssp --out build/report

design: $(STAMP)
	$(PY) -m ssp build --out-dir build
	$(PY) -m ssp design --ssp build/system.ssp --out build/design

docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir build/site

clean:
	rm -rf build
