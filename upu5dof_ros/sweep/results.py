"""DIR/designs.csv: one row per design, appended and flushed as each result arrives; read back by --resume.

Numbers are written with repr (they read back to the same double); a missing value is an empty cell; a reason is
one line. A row is complete when its line ends: on --resume a last line cut short by a kill is dropped (the file
is truncated to its last complete line, and that design is evaluated again), so nothing finished is lost and
nothing is repeated.
"""
from __future__ import annotations

import csv
import io
from pathlib import Path
from typing import Any, Dict, List, Optional, Sequence

from ..core.errors import Upu5dofError

TEXT_COLUMNS = ("id", "status", "reason")


class ResultsFileError(Upu5dofError):
    """designs.csv does not belong to this spec, or a complete line in it is not a row."""


def format_value(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return " ".join(str(value).split())


def parse_value(column: str, text: str) -> Any:
    if column in TEXT_COLUMNS:
        return text
    return None if text == "" else float(text)


def row_line(columns: Sequence[str], row: Dict[str, Any]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow([format_value(row.get(c)) for c in columns])
    return buf.getvalue()


def read_rows(path: Path, columns: Sequence[str], repair: bool = False) -> List[Dict[str, Any]]:
    """The complete rows of a results file (header checked). With `repair`, a cut last line is cut off the file."""
    path = Path(path)
    data = path.read_bytes()
    end = data.rfind(b"\n") + 1
    if repair and end < len(data):
        with open(path, "r+b") as fh:
            fh.truncate(end)
    lines = data[:end].decode("utf-8").splitlines()
    if not lines:
        raise ResultsFileError(f"{path}: no header line")
    header = next(csv.reader([lines[0]]))
    if tuple(header) != tuple(columns):
        raise ResultsFileError(f"{path}: columns {header} are not the spec's {list(columns)}")
    rows, seen = [], set()
    for k, cells in enumerate(csv.reader(lines[1:]), start=2):
        if len(cells) != len(columns):
            raise ResultsFileError(f"{path}: line {k} has {len(cells)} fields, expected {len(columns)}")
        try:
            row = {c: parse_value(c, t) for c, t in zip(columns, cells)}
        except ValueError:
            raise ResultsFileError(f"{path}: line {k} holds a value that is not a number") from None
        if row["id"] not in seen:
            seen.add(row["id"])
            rows.append(row)
    return rows


class ResultsFile:
    """A results file open for appending: `append(row)` writes one line and flushes it."""

    def __init__(self, path: Path, columns: Sequence[str], fresh: bool) -> None:
        self.path, self.columns = Path(path), tuple(columns)
        self._fh: Optional[io.TextIOBase] = open(self.path, "w" if fresh else "a", encoding="utf-8", newline="")
        if fresh:
            self._fh.write(",".join(self.columns) + "\n")
            self._fh.flush()

    def append(self, row: Dict[str, Any]) -> None:
        self._fh.write(row_line(self.columns, row))
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()
            self._fh = None

    def __enter__(self) -> "ResultsFile":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def write_rows(path: Path, columns: Sequence[str], rows: Sequence[Dict[str, Any]]) -> Path:
    """A whole results-format file (pareto.csv, prototype.csv)."""
    with ResultsFile(path, columns, fresh=True) as f:
        for row in rows:
            f.append(row)
    return Path(path)
