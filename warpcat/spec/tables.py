"""Data tables that a case file names (CSV): a measured height profile, a PSD, a wear profile.

A table is read once, when the case is read, into tuples of the case's dataclasses, so that a case
never goes back to the file system later (a sweep's workers get the numbers, not a path). A path is
relative to the directory of the case file that names it (a shipped case: the package's ``cases``
directory; a case made in Python: the working directory).

Format: a header line with the column names, then one row of numbers per line, comma separated;
lines starting with ``#`` are comments. Every problem raises :class:`~warpcat.errors.InputError`
naming the CSV file, the line and column, the value and what is allowed.
"""
from __future__ import annotations

import csv
import importlib.resources
import math
from pathlib import Path

from warpcat.errors import InputError

__all__ = ["data_file_path", "read_table"]


def data_file_path(name: str, case_src: str) -> Path:
    """The path of the data file ``name`` given in the case file ``case_src``."""
    path = Path(name).expanduser()
    if path.is_absolute():
        return path
    if case_src.startswith("<shipped:"):
        return Path(str(importlib.resources.files("warpcat").joinpath("cases"))) / path
    if case_src.startswith("<"):
        return Path.cwd() / path
    return Path(case_src).resolve().parent / path


def read_table(name: str, columns: tuple[str, ...], field: str, case_src: str, increasing: str = "",
               min_rows: int = 2) -> dict[str, tuple[float, ...]]:
    """Columns ``columns`` of the CSV file ``name`` named by the case key ``field`` of ``case_src``.

    ``increasing``: a column whose values must increase strictly (a position or a frequency).
    Returns column -> tuple of floats. Other columns of the file are refused (a misspelt name).
    """
    path = data_file_path(name, case_src)
    src = str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError(case_src, field, name, f"the file {src} does not exist (paths are relative to the case "
                                                "file's directory)") from None
    except (OSError, UnicodeDecodeError) as error:
        raise InputError(case_src, field, name, f"cannot read {src}: {error}") from None
    numbered = [(n, line) for n, line in enumerate(text.splitlines(), start=1)
                 if line.strip() and not line.lstrip().startswith("#")]
    rows = [(n, next(csv.reader([line]))) for n, line in numbered]
    if not rows:
        raise InputError(src, "header", "<empty file>", f"needs a header line with the columns {', '.join(columns)}")
    header = [h.strip() for h in rows[0][1]]
    if sorted(header) != sorted(columns):
        raise InputError(src, "header", ",".join(header), f"the columns must be exactly {', '.join(columns)} "
                                                          f"(named by {case_src}: {field})")
    out: dict[str, list[float]] = {c: [] for c in columns}
    for line_no, row in rows[1:]:
        if len(row) != len(header):
            raise InputError(src, f"line {line_no}", ",".join(row),
                             f"must hold {len(header)} values ({', '.join(header)})")
        for column, cell in zip(header, row):
            try:
                value = float(cell)
            except ValueError:
                value = math.nan
            if not math.isfinite(value):
                raise InputError(src, f"line {line_no}, column {column}", cell.strip(), "must be a finite number")
            out[column].append(value)
    n = len(out[columns[0]])
    if n < min_rows:
        raise InputError(src, "rows", n, f"needs at least {min_rows} rows of data")
    if increasing:
        values = out[increasing]
        for i in range(1, n):
            if values[i] <= values[i - 1]:
                raise InputError(src, f"line {rows[i + 1][0]}, column {increasing}", values[i],
                                 f"must increase strictly (the previous row has {values[i - 1]:g})")
    return {c: tuple(v) for c, v in out.items()}
