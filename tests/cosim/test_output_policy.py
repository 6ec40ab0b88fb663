"""#31 classes 1 and 2: the output policy (fmu_framework/atomic.py, cosim/outputs.py), every
writer x every kind of path, and every output option x every extension.

Kinds of path: nothing there, a regular file, a symlink, a chain of symlinks, a dangling
symlink, a symlink loop, a FIFO, a character device (/dev/null), standard output ("-"), a
folder, a socket, a path under a regular file. Writers: CSV and npz results, JSON, bytes, a
figure. The rule: files (and links' targets) replaced atomically, the link kept; streams
written; the rest refused naming the path as given."""
from __future__ import annotations

import io
import json
import os
import socket
import stat
import threading
from pathlib import Path

import numpy as np
import pytest

from cosim.outputs import RESULT_FORMATS, check_output_path, plot_formats
from cosim.results import read_result, write_csv, write_npz
from fmu_framework.atomic import output_target, write_bytes, write_text

RESULT = np.array([(0.0, 1.0), (0.5, 2.0)], dtype=[("time", float), ("plant.v", float)])


def _figure():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots()
    ax.plot([0, 1], [0, 1])
    return fig


def _save_png(path):
    from cosim.plots import save_figure
    save_figure(_figure(), path)


#: writer name -> (write(path), the bytes a written file starts with)
WRITERS = {
    "csv": (lambda p: write_csv(RESULT, p), b"time,plant.v"),
    "npz": (lambda p: write_npz(RESULT, p), b"PK"),
    "json": (lambda p: write_text(p, lambda f: json.dump({"a": 1}, f)), b'{"a": 1}'),
    "bytes": (lambda p: write_bytes(p, b"\x00data"), b"\x00data"),
    "png": (_save_png, b"\x89PNG"),
}


def _name(writer):
    return {"csv": "r.csv", "npz": "r.npz", "json": "r.json", "bytes": "r.bin", "png": "p.png"}[writer]


class Fifo:
    """A FIFO with a reader thread collecting what is written to it."""

    def __init__(self, path):
        os.mkfifo(path)
        self.path, self.data = path, None
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        with open(self.path, "rb") as f:
            self.data = f.read()


@pytest.mark.parametrize("writer", WRITERS)
@pytest.mark.parametrize("kind", ["missing", "regular", "symlink", "chain", "dangling"])
def test_files_are_replaced_atomically_and_links_kept(tmp_path, writer, kind):
    write, magic = WRITERS[writer]
    name = _name(writer)
    target = tmp_path / "data" / name
    target.parent.mkdir()
    given = {"missing": tmp_path / name, "regular": tmp_path / name}.get(kind, tmp_path / f"link_{name}")
    if kind == "regular":
        given.write_bytes(b"old content")
    if kind in ("symlink", "chain"):
        target.write_bytes(b"old content")
        os.symlink(target, tmp_path / f"one_{name}")
        os.symlink(tmp_path / f"one_{name}" if kind == "chain" else target, given)
    if kind == "dangling":
        os.symlink(target, given)
    write(given)
    final = target if kind in ("symlink", "chain", "dangling") else given
    assert final.read_bytes().startswith(magic)
    if kind in ("symlink", "chain", "dangling"):
        assert given.is_symlink(), "the link was replaced"
    leftovers = [p.name for p in (tmp_path, tmp_path / "data") for p in p.iterdir() if p.name.startswith(".")]
    assert leftovers == [], "a temporary file was left"


@pytest.mark.parametrize("writer", WRITERS)
def test_a_fifo_is_written_as_a_stream_and_stays_a_fifo(tmp_path, writer):
    write, magic = WRITERS[writer]
    fifo = Fifo(tmp_path / _name(writer))
    write(fifo.path)
    fifo.thread.join(10)
    assert stat.S_ISFIFO(os.lstat(fifo.path).st_mode)
    assert fifo.data.startswith(magic)
    assert not (tmp_path / "r.meta.json").exists(), "a stream gets the result only"


@pytest.mark.parametrize("writer", WRITERS)
def test_standard_output_and_a_device_are_streams(tmp_path, writer, monkeypatch):
    write, magic = WRITERS[writer]
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    monkeypatch.setattr("sys.stdout", out)
    if writer in ("csv", "npz", "png"):
        return   # "-" has no extension: a result or plot to "-" is checked below
    write("-")
    out.flush()
    assert out.buffer.getvalue().startswith(magic)
    write("/dev/null")
    assert stat.S_ISCHR(os.stat("/dev/null").st_mode)


def test_a_result_to_standard_output_is_csv_and_a_plot_png(monkeypatch):
    for path, formats in (("-", RESULT_FORMATS), ("/dev/null", RESULT_FORMATS), ("-", plot_formats())):
        check_output_path(path, "out", formats)
    out = io.TextIOWrapper(io.BytesIO(), encoding="utf-8")
    monkeypatch.setattr("sys.stdout", out)
    write_csv(RESULT, "-", meta={"x": 1})
    out.flush()
    assert out.buffer.getvalue().startswith(b"time,plant.v")
    assert not Path("-.meta.json").exists() and not Path("meta.json").exists()


def _socket(path):
    s = socket.socket(socket.AF_UNIX)
    s.bind(str(path))
    return s


@pytest.mark.parametrize("writer", WRITERS)
@pytest.mark.parametrize("kind,said", [("folder", "is a directory"), ("socket", "is a socket"),
                                       ("loop", "leads to itself"), ("under a file", "is not a")])
def test_anything_else_is_refused_naming_the_path_as_given(tmp_path, writer, kind, said):
    write, _ = WRITERS[writer]
    name = _name(writer)
    given = tmp_path / name
    if kind == "folder":
        given.mkdir()
    elif kind == "socket":
        sock = _socket(given)
    elif kind == "loop":
        os.symlink(tmp_path / "b", given)
        os.symlink(given, tmp_path / "b")
    else:
        (tmp_path / "file").write_text("x")
        given = tmp_path / "file" / name
    with pytest.raises((ValueError, OSError)) as info:
        write(given)
    assert str(given) in str(info.value) and said in str(info.value)
    assert ".part" not in str(info.value) and f".{Path(name).stem}." not in str(info.value)
    if kind == "socket":
        sock.close()
    with pytest.raises(ValueError, match="cannot be written|is a|leads to itself"):
        check_output_path(given, "--out")


@pytest.mark.parametrize("suffix", [".csv", ".CSV", ".npz", ".txt", ".json", "", ".png"])
def test_a_result_takes_the_format_its_extension_names(tmp_path, suffix):
    path = tmp_path / f"r{suffix}"
    if suffix.lower() not in RESULT_FORMATS:
        with pytest.raises(ValueError, match="the extension picks the format"):
            check_output_path(path, "--out", RESULT_FORMATS)
        return
    from cosim.results import write_result
    write_result(RESULT, path)
    assert path.read_bytes()[:2] == (b"PK" if suffix == ".npz" else b"ti")
    assert np.array_equal(read_result(path)["plant.v"], RESULT["plant.v"])


MAGIC = {".png": b"\x89PNG", ".svg": b"<?xml", ".pdf": b"%PDF", ".eps": b"%!PS", ".jpg": b"\xff\xd8",
         ".tif": b"II*\x00", ".webp": b"RIFF"}


@pytest.mark.parametrize("suffix", [*MAGIC, ".bmpx", ".csv", ""])
def test_a_plot_takes_the_format_its_extension_names(tmp_path, suffix):
    from cosim.plots import save_figure
    path = tmp_path / f"p{suffix}"
    if suffix not in plot_formats():
        with pytest.raises(ValueError, match="the extension picks the format"):
            save_figure(_figure(), path)
        assert not path.exists()
        return
    save_figure(_figure(), path)
    assert path.read_bytes().startswith(MAGIC[suffix])


def test_the_target_of_a_descriptor_name_is_a_stream_even_where_it_is_a_file(tmp_path):
    """/dev/stdout redirected to a file by the shell is a stream (the shell's redirection),
    not a file to replace."""
    with open(tmp_path / "redirected.csv", "w") as f:
        target = output_target(f"/proc/self/fd/{f.fileno()}")
        assert target.stream
