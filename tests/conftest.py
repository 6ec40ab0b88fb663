"""Shared fixtures: the FMUs and system.ssp are built once per test run into a temp dir (shared
by pytest-xdist's workers)
(this machine's binaries: the cross-compiles are checked in one test of their own,
tests/fmu_framework/test_native.py; every C artefact comes from the compile cache where it
holds it)."""
from __future__ import annotations

import os
import tempfile

import pytest
import pythonfmu.builder  # noqa: F401  (the installed one, before any FMU puts its bundled copy on sys.path)
from hypothesis import settings

from ssp.build import build_all
from tests.helpers import FLAVOURS, flavour_build

#: Hypothesis's profile in CI (CI set): the same examples every run (derandomized, no example
#: database, no deadline: the machines are shared); each test sizes its own max_examples
settings.register_profile("ci", derandomize=True, database=None, deadline=None, print_blob=True)
settings.register_profile("dev", deadline=None)
settings.load_profile("ci" if os.environ.get("CI") else "dev")


def shared_build(tmp_path_factory, name: str, **options) -> dict:
    """``build_all(**options)`` made once per test run: under pytest-xdist the first worker
    builds into the run's shared temporary folder (a file lock), the others read what it built
    (``built.json``); without xdist, a build of this session's."""
    import fcntl
    import json
    from pathlib import Path
    root = tmp_path_factory.getbasetemp()
    if os.environ.get("PYTEST_XDIST_WORKER"):
        root = root.parent                      # the workers' common folder of this run
    folder, record = root / name, root / f"{name}.json"
    with open(root / f"{name}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not record.exists():
            built = build_all(folder, **options)
            record.write_text(json.dumps({k: str(v) for k, v in built.items()}))
        saved = json.loads(record.read_text())
    return {k: v if k == "flavour" else Path(v) for k, v in saved.items()}


#: the cross-compile test, whose builds start in the background once the run is collected
CROSS_TEST = "test_the_cross_compiled_binaries_of_every_platform_have_its_format_and_export_the_fmi_functions"
_CROSS: dict = {}


def _start_cross_builds(folder) -> dict:
    """Every FMU for every platform of FMI 2.0 and 3.0, as ``make build`` makes them, built in a
    thread: {(version, component): Future}."""
    from concurrent.futures import ThreadPoolExecutor

    from fmu_framework.native_build import VERSIONS, build_native_fmu
    from ssp import wiring
    specs = {comp: wiring.SPECS[ident] for comp, ident in
             (("plant", "SnakePlant"), ("controller", "SnakeController"), ("guidance", "SnakeGuidance"))}
    _CROSS["pool"] = pool = ThreadPoolExecutor(max_workers=1)
    return {(version, comp): pool.submit(build_native_fmu, spec, folder / f"fmi{version}" / f"{spec.identifier}.fmu",
                                         6, wiring.DEFAULT_EXPERIMENT, fmi_version=version)
            for version in VERSIONS for comp, spec in specs.items()}


def pytest_collection_finish(session):
    """Where a serial run holds the cross-compile test, its builds start now, in a thread: the
    suite runs on one core, the zig compilers take the other. Under pytest-xdist (make test:
    both cores run tests) the test builds when it runs, in its worker."""
    if not os.environ.get("PYTEST_XDIST_WORKER") and any(item.name == CROSS_TEST for item in session.items):
        folder = session.config._tmp_path_factory.mktemp("cross")
        _CROSS["futures"] = _start_cross_builds(folder)


def pytest_sessionfinish(session, exitstatus):
    if "pool" in _CROSS:
        _CROSS["pool"].shutdown(wait=True, cancel_futures=True)


@pytest.fixture(scope="session")
def cross_builds(tmp_path_factory):
    """The cross builds of this run ({(version, component): Future}), started at collection."""
    if "futures" not in _CROSS:
        _CROSS["futures"] = _start_cross_builds(tmp_path_factory.mktemp("cross"))
    return _CROSS["futures"]


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """{'plant', 'controller', 'ssp'} -> paths of a fresh 6-link build (both flavours, FMI 2.0
    and 3.0, this machine's binaries), one per test run."""
    return shared_build(tmp_path_factory, "build", n_links=6, cross=False)


@pytest.fixture(params=FLAVOURS)
def flavoured(request, built):
    """(flavour, its build: plant, controller, guidance, ssp, ...), for each flavour."""
    if request.param == "native" and built["flavour"] != "native":
        pytest.skip("no native build here (no C compiler): the archives carry pythonfmu FMUs")
    return request.param, flavour_build(built, request.param)


@pytest.fixture(scope="session")
def ssp_path(built):
    return built["ssp"]


@pytest.fixture(scope="session")
def path_ssp(built):
    """path_following.ssp: plant, guidance, controller."""
    return built["path_following_ssp"]


@pytest.fixture(scope="session")
def obstacle_ssp(built):
    """obstacle_aided.ssp: plant and controller, the contact forces connected."""
    return built["obstacle_aided_ssp"]


@pytest.fixture(scope="session")
def numpy_built(tmp_path_factory):
    """The same build with the numpy plant and controller forced (``kernel="numpy"``)."""
    return shared_build(tmp_path_factory, "build_numpy", n_links=6, kernel="numpy")


@pytest.fixture(scope="session", autouse=True)
def session_temp_folder(tmp_path_factory):
    """Every temporary file of the tests and of the processes they start (unpacked FMUs, tool
    folders) goes below pytest's own base folder, which pytest keeps for the last three runs
    only; a test that checks for leftovers looks here (tempfile.gettempdir())."""
    folder = str(tmp_path_factory.mktemp("tmp"))
    saved_env, saved = os.environ.get("TMPDIR"), tempfile.tempdir
    os.environ["TMPDIR"], tempfile.tempdir = folder, folder
    yield folder
    tempfile.tempdir = saved
    if saved_env is None:
        os.environ.pop("TMPDIR", None)
    else:
        os.environ["TMPDIR"] = saved_env


def pytest_configure(config):
    """No silent skip: the skips of the run are judged against tests/expected_skips.toml."""
    from tests.skip_declarations import register
    register(config)
