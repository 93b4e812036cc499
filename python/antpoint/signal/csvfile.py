"""Vibration records in CSV: a vectorised reader, standard input, and exact error messages.

The format (see :mod:`antpoint.signal.readers`): one header row (optional), comma, semicolon,
tab or white-space separated; ``#`` lines are comments; a column named
``time``/``t``/``time_s``/``t_s`` gives the sample rate.

Two paths give the same numbers:

* the fast path parses the whole table at once with :func:`numpy.loadtxt` (its C parser, about
  70 ms for 100,000 rows of four columns) and keeps it, so that a record whose channels are
  read one by one is parsed once;
* the slow path splits the rows in Python. It runs only when the fast path cannot take the file
  (a ragged row, a quoted or empty cell, text where a number should be, a NaN) and says which
  line and column is wrong, as the reader always did.

A record read from standard input (the path ``-``) is read once per process and kept, so that
its channels can be read one after the other like a file's.
"""

from __future__ import annotations

import csv
import io
import math
import re
import sys
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from antpoint.errors import InputFileError

TIME_COLUMN_NAMES = ("time", "t", "time_s", "t_s")
#: The name a record read from standard input goes by in messages.
STDIN_NAME = "<stdin>"
# A time column may jitter by this fraction of its mean step (rounded timestamps) and still
# count as uniformly sampled.
TIME_JITTER = 0.01

_COMMENT_LINE = re.compile(rb"^[ \t]*#[^\n]*(\n|$)", re.MULTILINE)
_STDIN: bytes | None = None
# The last tables the fast path parsed, with the bytes they came from: the channels of a record.
_TABLES: list[tuple[bytes, _Table | None]] = []
_KEEP_TABLES = 2


def is_stdin(path: str | Path) -> bool:
    return str(path) == "-"


def display_name(path: str | Path) -> str:
    return STDIN_NAME if is_stdin(path) else str(path)


def read_bytes(path: str | Path) -> bytes:
    """The file's bytes; ``-`` is standard input, read once and kept for the process."""
    global _STDIN
    if is_stdin(path):
        if _STDIN is None:
            _STDIN = sys.stdin.buffer.read()
        return _STDIN
    return Path(path).read_bytes()


def _decode(raw: bytes, where: str) -> str:
    try:
        return raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputFileError(f"{where}: not a text file (CSV expected)") from None


@dataclass
class _Table:
    """What the fast path parsed: the column names, whether row 1 was a header, the data."""

    names: list[str]
    data: np.ndarray  # (rows, columns) float64


def read_csv(
    path: str | Path, fs_arg: float | None, column: str | int | None
) -> tuple[np.ndarray, float, str, str]:
    """One signal column of a CSV record: (values, sample rate, source, column name).

    Raises InputFileError with the file, line and column of any problem.
    """
    where = display_name(path)
    table = _fast_table(path, where)
    if table is None:
        return _read_slow(path, where, fs_arg, column)
    names = table.names
    time_idx, j = _pick_columns(where, names, column)
    x = table.data[:, j]
    t = table.data[:, time_idx] if time_idx is not None else None
    if not (np.isfinite(x).all() and (t is None or np.isfinite(t).all())):
        return _read_slow(path, where, fs_arg, column)  # for the line of the first NaN
    what = f"{names[time_idx]!r} column" if time_idx is not None else ""
    fs_file = fs_from_time(where, t, what) if t is not None else None
    fs = check_fs(where, fs_file, fs_arg, what)
    return np.array(x, dtype=float), fs, f"{where}:{names[j]}", names[j]


# ------------------------------------------------------------------------------- fast path


def _fast_table(path: str | Path, where: str) -> _Table | None:
    """The whole table via numpy.loadtxt, or None where the slow path must look. The last
    few tables are kept by their bytes (reading them again is cheap, parsing is not)."""
    raw = read_bytes(path)
    for seen, table in _TABLES:
        if seen == raw:
            return table
    table = _parse_fast(raw, where)
    _TABLES.insert(0, (raw, table))
    del _TABLES[_KEEP_TABLES:]
    return table


def forget() -> None:
    """Drop the kept tables (after a record's channels were read)."""
    _TABLES.clear()


def _parse_fast(raw: bytes, where: str) -> _Table | None:
    if raw.startswith(b"\xef\xbb\xbf"):
        raw = raw[3:]
    if b"#" in raw:
        raw = _COMMENT_LINE.sub(b"", raw)
        if b"#" in raw:
            return None  # a '#' inside a row: the slow path reads it as text
    if b'"' in raw or b"\r" in raw:
        return None  # quoted cells, old Mac line ends: the csv module's business
    start = 0
    while True:  # the first line with something on it: the header or the first row
        end = raw.find(b"\n", start)
        line = raw[start : len(raw) if end < 0 else end]
        if line.strip():
            break
        if end < 0:
            return None  # no rows: the slow path says so
        start = end + 1
    try:
        first = line.decode("utf-8")
    except UnicodeDecodeError:
        return None
    delim = next((d for d in (",", ";", "\t") if d in first), None)
    cells = first.split() if delim is None else [c.strip() for c in first.split(delim)]
    header = not all(_is_number(c) for c in cells)
    body = raw[start:] if not header else (b"" if end < 0 else raw[end + 1 :])
    if not body.strip():
        return None
    try:
        # A warning means loadtxt read the body otherwise than the line scan above: it breaks
        # lines where Python's str.splitlines does (a lone \x1c is a line break to it, and a
        # file of one is "no data"), so the slow path, which reports the file, decides.
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            data = np.loadtxt(
                io.BytesIO(body),
                delimiter=delim,
                comments=None,
                ndmin=2,
                dtype=float,
                encoding=None,
            )
    except (ValueError, IndexError, UnicodeDecodeError, Warning):
        return None
    if data.shape[1] != len(cells):
        return None  # rows wider or narrower than the header: the slow path decides
    names = _names(cells) if header else [f"column_{i}" for i in range(len(cells))]
    return _Table(names, data)


# ------------------------------------------------------------------------------- slow path


def _split_rows(path: str | Path, where: str) -> tuple[list[list[str]], list[int]]:
    """Non-comment rows split into cells, and their 1-based line numbers in the file."""
    text = _decode(read_bytes(path), where)
    lines = [
        (i + 1, ln)
        for i, ln in enumerate(text.splitlines())
        if ln.strip() and not ln.lstrip().startswith("#")
    ]
    if not lines:
        raise InputFileError(f"{where}: the file holds no data rows")
    first = lines[0][1]
    delim = next((d for d in (",", ";", "\t") if d in first), None)
    if delim is None:
        rows = [ln.split() for _, ln in lines]
    else:
        rows = [
            [c.strip() for c in r] for r in csv.reader((ln for _, ln in lines), delimiter=delim)
        ]
    return rows, [n for n, _ in lines]


def _is_number(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _names(header: list[str]) -> list[str]:
    return [c if c else f"column_{i}" for i, c in enumerate(header)]


def _pick_columns(where: str, names: list[str], column: str | int | None) -> tuple[int | None, int]:
    """(index of the time column or None, index of the signal column)."""
    lowered = [n.lower() for n in names]
    time_idx = next((lowered.index(t) for t in TIME_COLUMN_NAMES if t in lowered), None)
    signal_idx = [i for i in range(len(names)) if i != time_idx]
    if not signal_idx:
        raise InputFileError(f"{where}: only a time column, no signal column")
    if column is None:
        return time_idx, signal_idx[0]
    if isinstance(column, int) or (
        isinstance(column, str) and column.isdigit() and column not in names
    ):
        k = int(column)
        if not 0 <= k < len(signal_idx):
            raise InputFileError(
                f"{where}: no signal column {k}; there are {len(signal_idx)} "
                f"({', '.join(names[i] for i in signal_idx)})"
            )
        return time_idx, signal_idx[k]
    if column in names and names.index(column) != time_idx:
        return time_idx, names.index(column)
    raise InputFileError(
        f"{where}: no column {column!r}; available: {', '.join(names[i] for i in signal_idx)}"
    )


def _read_slow(
    path: str | Path, where: str, fs_arg: float | None, column: str | int | None
) -> tuple[np.ndarray, float, str, str]:
    rows, line_no = _split_rows(path, where)
    header = rows[0]
    if all(_is_number(c) for c in header):
        names = [f"column_{i}" for i in range(len(header))]
        data_rows, data_lines = rows, line_no
    else:
        names = _names(header)
        data_rows, data_lines = rows[1:], line_no[1:]
    if not data_rows:
        raise InputFileError(f"{where}: a header but no data rows")
    time_idx, j = _pick_columns(where, names, column)

    def numeric(col: int) -> np.ndarray:
        cells = []
        for r, ln in zip(data_rows, data_lines):
            if col >= len(r):
                raise InputFileError(
                    f"{where}: line {ln} has {len(r)} field(s); column {names[col]!r} is missing"
                )
            cells.append(r[col])
        try:
            values = np.array(cells, dtype=float)
        except ValueError:
            for c, ln in zip(cells, data_lines):
                if not _is_number(c):
                    shown = repr(c) if c else "an empty field"
                    raise InputFileError(
                        f"{where}: line {ln}, column {names[col]!r}: {shown} is not a number"
                    ) from None
            raise
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            raise InputFileError(
                f"{where}: line {data_lines[bad[0]]}, column {names[col]!r}: NaN/Inf value "
                f"({bad.size} in the column); clean the record before analysing it"
            )
        return values

    x = numeric(j)
    what = f"{names[time_idx]!r} column" if time_idx is not None else ""
    fs_file = fs_from_time(where, numeric(time_idx), what) if time_idx is not None else None
    fs = check_fs(where, fs_file, fs_arg, what)
    return x, fs, f"{where}:{names[j]}", names[j]


# ----------------------------------------------------------------------- shared with readers


def check_fs(where: str | Path, fs_file: float | None, fs_arg: float | None, what: str) -> float:
    if fs_file is None:
        if fs_arg is None:
            raise InputFileError(f"{where}: the file does not give its sample rate; pass --fs (Hz)")
        return float(fs_arg)
    if not (math.isfinite(fs_file) and fs_file > 0):
        raise InputFileError(f"{where}: {what} gives an invalid sample rate {fs_file}")
    if fs_arg is not None and abs(fs_arg - fs_file) > 0.01 * fs_file:
        raise InputFileError(
            f"{where}: --fs {fs_arg:g} Hz disagrees with the {what} ({fs_file:g} Hz)"
        )
    return float(fs_file)


def fs_from_time(where: str | Path, t: np.ndarray, what: str) -> float:
    t = np.asarray(t, dtype=float).ravel()
    if t.size < 2:
        raise InputFileError(f"{where}: the {what} has fewer than 2 samples")
    if not np.isfinite(t).all():
        raise InputFileError(f"{where}: the {what} holds a value that is not finite (NaN or Inf)")
    with np.errstate(over="ignore", invalid="ignore"):  # a step past the float range is inf
        dt = np.diff(t)
        step = float(np.mean(dt))
        deviation = np.abs(dt - step)
    if not math.isfinite(step):
        raise InputFileError(f"{where}: the {what} has a step too large to be a sample time")
    if not step > 0:
        raise InputFileError(f"{where}: the {what} does not increase")
    worst = int(np.argmax(deviation))
    if deviation[worst] > TIME_JITTER * step:
        raise InputFileError(
            f"{where}: the {what} is not uniformly sampled (step {dt[worst]:g} s after sample "
            f"{worst}, mean {step:g} s); resample it first"
        )
    return 1.0 / step
