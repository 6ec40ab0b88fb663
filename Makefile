# Two entry points (see README):  make run   -> build FMUs + SSP, simulate the paper's closed loop
#                                 make test  -> the test suite
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: setup run build test clean

$(STAMP): pyproject.toml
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
	$(PY) -m pytest -q

clean:
	rm -rf build
