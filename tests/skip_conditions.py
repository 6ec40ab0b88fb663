"""The conditions under which tests/expected_skips.toml allows a skip: each a function of the
machine, true where the skip is allowed. ``make test`` fails on a skip whose condition is false
here (a test that could have run and did not)."""
from __future__ import annotations

import importlib.util
import os
import shutil
import sys
import sysconfig
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: the prebuilt OMSimulator beside the project (scripts/install_omsimulator.sh unpacks it)
OMSIMULATOR_ARCHIVE = ROOT.parent / "shared" / "tools" / "omsimulator" / "omsimulator-linux-x86_64.tar.xz"


def _missing(module: str) -> bool:
    try:
        return importlib.util.find_spec(module) is None
    except (ImportError, ValueError):
        return True


def always() -> bool:
    """A strict xfail of a known, stated defect: it fails wherever the defect is."""
    return True


def no_c_compiler() -> bool:
    """No C compiler: nothing native is built, the archives carry pythonfmu FMUs."""
    return shutil.which("cc") is None


def no_cxx_compiler() -> bool:
    """No C++ compiler: the pythonfmu FMUs carry pythonfmu's own wrapper, not the patched one."""
    return shutil.which("c++") is None and shutil.which("g++") is None


def no_ziglang() -> bool:
    """ziglang (the cross-compiler of the test extra) is not installed."""
    return _missing("ziglang")


def mypy_missing() -> bool:
    """mypy (the test extra) is not installed."""
    return _missing("mypy")


def dask_missing() -> bool:
    """dask.distributed (the test extra) is not installed."""
    return _missing("dask.distributed")


def can_install_system_packages() -> bool:
    """Root with apt-get: scripts/install_system_deps.sh installs wine64, qemu-user, libtbb12,
    chromium and chromium-driver."""
    return hasattr(os, "geteuid") and os.geteuid() == 0 and shutil.which("apt-get") is not None


def emulator_not_installable() -> bool:
    """Wine or qemu missing may only be so where the set-up could not install them."""
    return not can_install_system_packages()


def browser_not_installable() -> bool:
    """Chromium and its driver missing may only be so where the set-up could not install them."""
    return not can_install_system_packages()


def foreign_tools_missing() -> bool:
    """libcosimpy, ecospy or fmu-manipulation-toolbox (the test extra) not installed, or ecos's
    libtbb12 missing where the set-up could not install it."""
    if any(_missing(m) for m in ("libcosimpy", "ecospy", "fmu_manipulation_toolbox")):
        return True
    return not can_install_system_packages()


def omsimulator_unavailable() -> bool:
    """No OMSimulator to unpack or use: no archive beside the project, no OMSIMULATOR_HOME."""
    return not OMSIMULATOR_ARCHIVE.is_file() and not os.environ.get("OMSIMULATOR_HOME") \
        and not (ROOT / ".tools" / "omsimulator").is_dir()


def no_shared_libpython() -> bool:
    """This Python was built without a shared libpython (a non-Python host cannot load the
    pythonfmu flavour)."""
    return not sysconfig.get_config_var("Py_ENABLE_SHARED")


def not_linux() -> bool:
    """Not Linux (no /proc, no parent-death signal)."""
    return not sys.platform.startswith("linux")


def not_linux64() -> bool:
    """Not x86-64 Linux (the patched wrapper is built for linux64 only)."""
    import platform
    return not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64"))


def cannot_mount_tmpfs() -> bool:
    """A size-limited tmpfs cannot be mounted here (not root, or no mount(8), or the kernel
    refuses it in this container)."""
    import shutil
    import subprocess
    import tempfile
    if os.geteuid() != 0 or shutil.which("mount") is None:
        return True
    folder = tempfile.mkdtemp(prefix="snake_tmpfs_probe_")
    try:
        mounted = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=64k", "tmpfs", folder],
                                 capture_output=True).returncode == 0
        if mounted:
            subprocess.run(["umount", folder], capture_output=True)
        return not mounted
    finally:
        os.rmdir(folder)
