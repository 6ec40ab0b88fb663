# Two entry points (see README):  make run   -> build the FMUs + SSPs for this machine, simulate the paper's closed loop
#                                 make test  -> ruff, lint-imports, mypy and the test suite (what CI runs: .ci/run)
# Each target sets up what it needs and nothing more (stamps in .venv/): run = the runtime
# packages; build/bench/report/design add the cross-compiler; test adds the test, docs and
# foreign-tool packages, Debian's libtbb12 (ecos), wine64, qemu-user and libc6-arm64-cross (the
# Windows and aarch64 FMU binaries run under emulation) and OMSimulator.
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(PY) -m pip install --quiet --disable-pip-version-check
CLI := $(PY) -m snake_cli

# pytest-xdist workers of make test (the session's build is made once and shared: conftest.py)
JOBS ?= 2
# frames of the report's snake.gif (the docs test makes the report with fewer)
REPORT_FRAMES ?= 100

.PHONY: setup run build dist test test-fast cross-tool bench report design docs clean \
	evidence evidence-accuracies evidence-timings evidence-studies mutation lock \
	hostile-trial sanitize wrapper-trial study-obstacles

# every package comes from a lock file with its hashes (make lock writes them from pyproject.toml)
$(VENV)/.run: pyproject.toml requirements.lock
	$(PYTHON) -m venv $(VENV)
	$(PIP) --require-hashes -r requirements.lock
	$(PIP) --no-deps -e .
	touch $@

$(VENV)/.dist: $(VENV)/.run requirements-dist.lock
	$(PIP) --require-hashes -r requirements-dist.lock
	touch $@

# the test lock holds every package of the other two: one install (the project itself after it)
$(VENV)/.test: pyproject.toml requirements-test.lock
	$(PYTHON) -m venv $(VENV)
	bash scripts/install_system_deps.sh
	bash scripts/install_omsimulator.sh
	$(PIP) --require-hashes -r requirements-test.lock
	$(PIP) --no-deps -e .
	touch $@ $(VENV)/.run $(VENV)/.dist

setup: $(VENV)/.run

run: $(VENV)/.run
	$(CLI) paper --out-dir build

build dist: $(VENV)/.dist
	$(CLI) build --out-dir build

# mypy runs once, as a test (tests/test_typing.py)
test: $(VENV)/.test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q -n $(JOBS) --dist loadgroup --durations=20

# the unit tier: no test marked slow or cross_tool (about a minute)
test-fast: $(VENV)/.test
	$(VENV)/bin/ruff check .
	$(VENV)/bin/lint-imports --no-cache
	$(PY) -m pytest -q -n $(JOBS) --dist loadgroup -m "not slow and not cross_tool"

cross-tool: $(VENV)/.test
	$(CLI) build --out-dir build
	$(CLI) cross-tool build/system.ssp

bench: $(VENV)/.dist
	$(CLI) build --out-dir build
	$(CLI) bench --ssp build/system.ssp --json build/bench.json

report: $(VENV)/.dist
	$(CLI) build --out-dir build
	$(CLI) report --ssp build/system.ssp --out build/report --frames $(REPORT_FRAMES)

design: $(VENV)/.dist
	$(CLI) build --out-dir build
	$(CLI) design --ssp build/system.ssp --out build/design

# the obstacle study on fields the gait never saw (docs/obstacles.md): about 820 runs of 60 s,
# a few minutes on 2 cores; the runs' metrics are kept under their inputs' hash
# (build/obstacle_study/runs.json), which make evidence-studies reads
study-obstacles: $(VENV)/.dist
	$(CLI) build --out-dir build
	$(CLI) study-obstacles --ssp build/obstacle_aided.ssp --out build/obstacle_study

# every figure the README and docs state, measured into docs/evidence.json (--write) and
# rendered into the pages; a tier at a time: make evidence-accuracies (minutes), -timings
# (routes, sweeps, make run / make test on a fresh clone), -studies (the obstacle study)
EVIDENCE_TIERS := accuracies timings studies
evidence: $(VENV)/.test
	$(CLI) build --out-dir build
	$(CLI) evidence --ssp build/system.ssp --write
	$(PY) scripts/update_docs.py --screenshot

$(addprefix evidence-,$(EVIDENCE_TIERS)): evidence-%: $(VENV)/.test
	$(CLI) build --out-dir build
	$(CLI) evidence --ssp build/system.ssp --tier $* --write
	$(PY) scripts/update_docs.py

# mutation testing of the pure-Python modules (its own target: not in make test or the
# evidence budget); the survivors are listed by `mutmut results`
# the harnesses: the hostile trial of the command line (docs/reliability.md; make test runs it
# too), the native FMUs under AddressSanitizer and UBSan, pythonfmu's own binary against the
# vendored wrapper (RUNS runs per host)
RUNS ?= 200
hostile-trial: $(VENV)/.test
	$(CLI) build --out-dir build
	$(PY) scripts/hostile_trial.py --build build

sanitize: $(VENV)/.test
	$(PY) scripts/sanitize_native.py

wrapper-trial: $(VENV)/.test
	$(PY) scripts/pythonfmu_own_binary_trial.py --runs $(RUNS)

mutation: $(VENV)/.test
	$(PIP) -e '.[mutation]'
	$(VENV)/bin/mutmut run
	$(VENV)/bin/mutmut results

# the lock files the set-up installs from (every package, with its hashes): runtime, + the
# cross-compiler, + the test, docs and foreign-tool packages
LOCK := CUSTOM_COMPILE_COMMAND="make lock" $(VENV)/bin/pip-compile --quiet --generate-hashes --allow-unsafe --strip-extras \
	--no-emit-index-url --no-emit-find-links
lock: $(VENV)/.run
	$(PIP) pip-tools==7.6.2
	$(LOCK) --output-file requirements.lock pyproject.toml
	$(LOCK) --extra dist --output-file requirements-dist.lock pyproject.toml
	$(LOCK) --extra test --output-file requirements-test.lock pyproject.toml
	# the test extra names the project's own extras: drop the project itself (installed -e)
	sed -i '/^# WARNING: pip install will require/,/^    # via snake-cosim (pyproject.toml)$$/d' requirements-test.lock

docs: $(VENV)/.test
	NO_MKDOCS_2_WARNING=1 $(VENV)/bin/mkdocs build --strict --site-dir build/site

clean:
	rm -rf build
