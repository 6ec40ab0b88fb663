"""One reader for the CSV files a user gives: a fit's record and a sweep's variants file; and
one check of every file a command reads (:func:`check_input_file`: an archive, a record, a
sweep file, a record's metadata).

A path a command reads is a regular file, or a symbolic link to one: a missing file, a
dangling link, a folder, a FIFO, a device or a socket is refused before anything is read (a
FIFO would block the command), naming the path and what it is.

The rules, the same for every such file: UTF-8 text (a byte-order mark allowed, as spreadsheets
save it; UTF-16 and UTF-32 refused); a header of names, none empty and none given twice; at least
one row after it; a cell for every column in every row (empty lines are skipped). A refusal
names the file, the 1-based line of the file, the column by name and what is wrong with the cell:
not a number (by the one grammar of fmu_framework.numbers), empty, or not finite.
"""
from __future__ import annotations

import csv
import io
import os
import stat
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fmu_framework.numbers import read_number


@dataclass
class CsvTable:
    """A CSV file's header and rows, each row with the 1-based line of the file it starts on."""
    path: Path
    header: list[str]
    rows: list[tuple[int, list[str]]]

    def where(self, line: int, column: int) -> str:
        """``path, line N, column K (NAME)``: where a message points (``column``: 0-based)."""
        return f"{self.path}, line {line}, column {column + 1} ({self.header[column]})"

    def numbers(self, finite: bool = True) -> np.ndarray:
        """The cells as an array of floats (rows x columns); ValueError at the first cell that is
        empty or not a number (``finite``: or inf or nan), naming its line and column."""
        out = np.empty((len(self.rows), len(self.header)))
        for i, (line, cells) in enumerate(self.rows):
            for j, text in enumerate(cells):
                out[i, j] = cell_number(self, line, j, text, finite)
        return out


def cell_number(table: CsvTable, line: int, column: int, text: str, finite: bool = True) -> float:
    """One cell as a number (blanks around it are the file's); ValueError naming where it is."""
    if text.strip() == "":
        raise ValueError(f"{table.where(line, column)}: the cell is empty")
    try:
        return read_number(text.strip(), finite=finite)
    except ValueError as exc:
        raise ValueError(f"{table.where(line, column)}: {exc}") from None


#: what a path that is no regular file is, by its stat mode
KINDS = ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO"), (stat.S_ISCHR, "a character device"),
         (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


def check_input_file(path: Any, what: str = "file") -> Path:
    """``path`` as a Path, where it is a regular file (or a link to one) that can be read;
    FileNotFoundError or ValueError naming ``what``, the path as given and what it is."""
    path = Path(path)
    try:
        mode = os.stat(path).st_mode
    except FileNotFoundError:
        if path.is_symlink():
            raise FileNotFoundError(f"{what} {str(path)!r} is a symbolic link to {os.readlink(path)!r}, "
                                    "which does not exist") from None
        raise FileNotFoundError(f"{what} {str(path)!r} does not exist") from None
    except OSError as exc:
        raise ValueError(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None
    kind = next((text for test, text in KINDS if test(mode)), None)
    if kind is not None:
        raise ValueError(f"{what} {str(path)!r} is {kind}, not a file")
    if not os.access(path, os.R_OK):
        raise ValueError(f"{what} {str(path)!r} cannot be read (permission denied)")
    return path


def read_text_file(path: Any, what: str = "file") -> str:
    """A file's text: UTF-8, with or without a byte-order mark (as spreadsheets save it);
    ValueError naming the file for UTF-16/32 or other bytes (and :func:`check_input_file`'s
    refusals)."""
    data = check_input_file(path, what).read_bytes()
    for bom, name in ((b"\xff\xfe\x00\x00", "UTF-32"), (b"\x00\x00\xfe\xff", "UTF-32"),
                      (b"\xff\xfe", "UTF-16"), (b"\xfe\xff", "UTF-16")):
        if data.startswith(bom):
            raise ValueError(f"{path}: the file is {name} text; save it as UTF-8")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise ValueError(f"{path}: the file is not UTF-8 text (byte {data[exc.start]:#04x} at "
                         f"offset {exc.start}); save it as UTF-8") from None


def read_csv_table(path: Any, names: str = "names", what: str = "file") -> CsvTable:
    """The file at ``path`` by the rules above; ValueError naming the file and line.
    ``names``: what the header holds, for the messages ("parameter names", "time and outputs");
    ``what``: what the file is, for a refusal of the path ("record", "variants file")."""
    path = Path(path)
    text = read_text_file(path, what)
    reader = csv.reader(io.StringIO(text, newline=""))
    rows: list[tuple[int, list[str]]] = []
    line = 1
    for row in reader:
        if row:
            rows.append((line, row))
        line = reader.line_num + 1
    if not rows:
        raise ValueError(f"{path}: empty file (expected a header of {names})")
    first, header = rows[0][0], [h.strip() for h in rows[0][1]]
    if "" in header:
        raise ValueError(f"{path}, line {first}: column {header.index('') + 1} has no name")
    twice = next((h for h in header if header.count(h) > 1), None)
    if twice is not None:
        columns = [str(k + 1) for k, h in enumerate(header) if h == twice]
        raise ValueError(f"{path}, line {first}: column {twice!r} is given twice (columns "
                         f"{', '.join(columns)}): give each name once")
    if len(rows) < 2:
        raise ValueError(f"{path}: no rows after the header (line {first})")
    for line, cells in rows[1:]:
        if len(cells) != len(header):
            raise ValueError(f"{path}, line {line}: {len(cells)} values for {len(header)} columns "
                             f"({', '.join(header)}): give every column a cell")
    return CsvTable(path, header, rows[1:])
