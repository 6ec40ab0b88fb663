"""Every file a command reads is a regular file (or a link to one): a missing path, a dangling
link, a folder (or a link to one), a FIFO, a device is refused before anything is read, and an
empty file or one of another format when it is read, each with one line naming the path as
given and what it is, exit 2 and nothing written. A FIFO would
block the command: an alarm fails the test instead of hanging it."""
from __future__ import annotations

import contextlib
import io
import os
import signal

import pytest

from snake_cli.main import main

KINDS = {
    "missing": (lambda d: d / "missing", "does not exist"),
    "a dangling link": (lambda d: _link(d / "dangling", d / "nowhere"), "is a symbolic link to"),
    "a folder": (lambda d: _folder(d / "folder"), "is a folder, not a file"),
    "a link to a folder": (lambda d: _link(d / "linkdir", _folder(d / "target")), "is a folder, not a file"),
    "a FIFO": (lambda d: _fifo(d / "fifo"), "is a FIFO, not a file"),
    "a device": (lambda d: "/dev/null", "is a character device, not a file"),
    "an empty file": (lambda d: _file(d / "empty", b""), ("is not an SSP archive", "empty file")),
    "another format": (lambda d: _file(d / "other", b"\x89PNG\r\n\x1a\n"), ("is not an SSP archive", "not UTF-8 text")),
}


def _file(path, data):
    path.write_bytes(data)
    return path


def _link(path, target):
    os.symlink(target, path)
    return path


def _folder(path):
    path.mkdir()
    return path


def _fifo(path):
    os.mkfifo(path)
    return path


def commands(ssp, path, out):
    """The command lines that read ``path``: as the archive, as a sweep's file, as a record."""
    return {
        "run SSP": ["run", path, "--stop", "0.05", "--out", out / "r.csv"],
        "sweep SSP": ["sweep", path, "--grid", "v_ref=0.5", "--out", out / "sw", "--no-progress"],
        "sweep --file": ["sweep", ssp, "--file", path, "--out", out / "sw", "--no-progress"],
        "fit SSP": ["fit", path, "--record", path, "--param", "plant.c_t=0.01:1", "--out", out / "fit"],
        "fit --record": ["fit", ssp, "--record", path, "--param", "plant.c_t=0.01:1", "--out", out / "fit"],
        "cross-tool SSP": ["cross-tool", path, "--tool", "master"],
    }


def _alarm(_signum, _frame):
    raise TimeoutError("the command blocked on its input")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("command", list(commands("s", "p", __import__("pathlib").Path("o"))))
def test_a_path_that_is_no_file_is_refused_naming_it(ssp_path, tmp_path, kind, command):
    make, said = KINDS[kind]
    if isinstance(said, tuple):              # what an archive and what a CSV file are told
        said = said[0] if command.endswith("SSP") else said[1]
    path = make(tmp_path)
    out = tmp_path / "out"
    err = io.StringIO()
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(20)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main([str(a) for a in commands(ssp_path, path, out)[command]])
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    lines = err.getvalue().strip().splitlines()
    assert code == 2 and len(lines) == 1 and said in lines[0] and str(path) in lines[0], lines
    assert not out.exists()
