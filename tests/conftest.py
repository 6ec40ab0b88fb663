"""Shared fixtures: the FMUs and system.ssp are built once per test session into a temp dir."""
from __future__ import annotations

import pytest

from ssp.build import build_all


@pytest.fixture(scope="session")
def built(tmp_path_factory):
    """{'plant', 'controller', 'ssp'} -> paths of a fresh 6-link build."""
    return build_all(tmp_path_factory.mktemp("build"), n_links=6)


@pytest.fixture(scope="session")
def ssp_path(built):
    return built["ssp"]


@pytest.fixture(scope="session")
def path_ssp(built):
    """path_following.ssp: plant, guidance, controller."""
    return built["path_following_ssp"]


@pytest.fixture(scope="session")
def numpy_built(tmp_path_factory):
    """The same build with the numpy plant and controller forced (``kernel="numpy"``)."""
    return build_all(tmp_path_factory.mktemp("build_numpy"), n_links=6, kernel="numpy")
