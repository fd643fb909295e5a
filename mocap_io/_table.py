"""The numeric body of a text export, parsed by whole columns.

Every reader splits its file into a small header, which it parses itself by label, and a block of
numeric rows, which :func:`read_numeric` parses here with pandas' C engine: the rows are scanned once
with numpy for their starts, their cell counts and whether they are blank, so that every error names
the file's own row number, and the cells become one float array without a Python step per cell or per
row. Bad cells (text, a number out of range) fall back to a slower pass that finds the first one and
names its row and column.
"""
from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import MocapFormatError

__all__ = ["Source", "NumericBlock", "read_numeric", "MAX_ABS_VALUE", "NA_CELLS"]

#: Cells read as "no value" (an occlusion), besides the blank cell.
NA_CELLS = ("", "NaN", "nan", "NAN", "-nan", "-NaN", "+nan")
#: The largest magnitude any cell may hold (after parsing, before units): larger is an error, not data.
MAX_ABS_VALUE = 1e12

_NL, _CR = ord("\n"), ord("\r")
_BLANK = np.zeros(256, dtype=bool)
for _c in b" \t\r\n,":
    _BLANK[_c] = True


@dataclass(frozen=True)
class Source:
    """A file's bytes, read once. ``text_lines(k)`` decodes the first ``k`` lines for the header."""

    path: Path
    raw: bytes
    on_disk: bool = True  # False: ``raw`` was rewritten in memory (parsed from memory, not the file)

    @classmethod
    def open(cls, path) -> "Source":
        path = Path(path)
        try:
            raw = path.read_bytes()
        except OSError as e:
            raise MocapFormatError(path, f"cannot read file: {e.strerror or e}") from None
        if b"\x00" in raw[:65536]:
            raise MocapFormatError(path, "binary file, not a text mocap export")
        return cls(path, raw)

    def decode(self, data: bytes) -> str:
        try:
            return data.decode("utf-8-sig")
        except UnicodeDecodeError:
            return data.decode("latin-1")

    def head_lines(self, max_lines: int, start: int = 0) -> list[tuple[int, str]]:
        """The first ``max_lines`` lines from byte ``start`` as ``(byte offset of the line, text without
        its newline)``."""
        out: list[tuple[int, str]] = []
        pos = start
        raw = self.raw
        while pos < len(raw) and len(out) < max_lines:
            nl = raw.find(b"\n", pos)
            end = len(raw) if nl < 0 else nl + 1
            out.append((pos, self.decode(raw[pos:end]).rstrip("\r\n")))
            pos = end
        return out

    def csv_rows(self, max_lines: int, sep: str = ",", start: int = 0) -> list[tuple[int, list[str]]]:
        """The first lines from byte ``start`` split as CSV (quotes honoured within a line), with their
        byte offsets."""
        out = []
        for off, line in self.head_lines(max_lines, start):
            if len(line) >= csv.field_size_limit():  # one cell may be as long as its line, no longer
                csv.field_size_limit(len(line) + 1)
            out.append((off, next(csv.reader([line], delimiter=sep), [])))
        return out


@dataclass(frozen=True)
class NumericBlock:
    """Parsed numeric rows: ``values`` (n, k) float64 for the requested columns (NaN where blank),
    ``rows`` (n,) their 1-based row numbers in the file, ``text`` column -> (n,) stripped strings for
    the columns asked for as text. Blank rows are left out."""

    values: np.ndarray
    rows: np.ndarray
    text: dict = field(default_factory=dict)


def _line_starts(arr: np.ndarray) -> np.ndarray:
    """Start offsets of the lines in ``arr``: after ``\\n``, and after a ``\\r`` not followed by ``\\n``
    (pandas' C engine ends a line at either)."""
    nl = np.flatnonzero(arr == _NL)
    cr = np.flatnonzero(arr == _CR)
    if len(cr):
        nxt = cr + 1
        lone = cr[(nxt >= len(arr)) | (arr[np.minimum(nxt, len(arr) - 1)] != _NL)]
        ends = np.union1d(nl, lone) if len(lone) else nl
    else:
        ends = nl
    starts = np.concatenate([[0], ends + 1])
    return starts[starts < len(arr)] if len(arr) else starts[:0]


def _scan(raw: bytes, start: int, end: int, sep: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per line of ``raw[start:end]``: its start offset, its number of cells, and whether it holds
    anything other than separators and white space."""
    arr = np.frombuffer(raw, dtype=np.uint8, count=end - start, offset=start)
    starts = _line_starts(arr)
    if not len(starts):
        return starts, starts, starts.astype(bool)
    cells = np.add.reduceat(arr == ord(sep), starts, dtype=np.int64) + 1
    filled = np.add.reduceat(~_BLANK[arr], starts, dtype=np.int64) > 0
    return starts, cells, filled


def _frame(source: Source, start: int, nrows: int, sep: str, width: int, cols: list[int], dtype) -> pd.DataFrame:
    with (open(source.path, "rb") if source.on_disk else io.BytesIO(source.raw)) as fh:
        fh.seek(start)
        return pd.read_csv(fh, sep=sep, header=None, names=range(width), usecols=cols, dtype=dtype, nrows=nrows,
                           quoting=csv.QUOTE_NONE, skip_blank_lines=False, keep_default_na=False,
                           na_values=list(NA_CELLS) if dtype is not str else [], engine="c",
                           encoding="latin-1", index_col=False)


def _text_columns(df: pd.DataFrame, cols: list[int], keep: np.ndarray) -> list[np.ndarray]:
    return [df[c].fillna("").astype(str).str.strip().to_numpy(dtype=object)[keep] for c in cols]


def _slow_numeric(source: Source, start: int, sep: str, width: int, cols: list[int], keep: np.ndarray,
                  rows: np.ndarray, labels: list[str]) -> np.ndarray:
    """The slow pass: every cell as text; blank (also white-space-only) cells are NaN, anything else that
    is not a number raises, naming its row and column."""
    texts = _text_columns(_frame(source, start, len(keep), sep, width, cols, str), cols, keep)
    out = np.empty((int(keep.sum()), len(cols)))
    for k, (c, text) in enumerate(zip(cols, texts)):  # one vectorised conversion per column
        s = pd.Series(text, dtype=object)
        blank = s.isin(NA_CELLS).to_numpy()
        num = pd.to_numeric(s.where(~blank, "nan"), errors="coerce").to_numpy(dtype=float)
        bad = np.flatnonzero(np.isnan(num) & ~blank)
        if len(bad):
            i = int(bad[0])
            raise MocapFormatError(source.path, f"non-numeric cell {str(text[i])[:40]!r} in column {c + 1} "
                                                f"({labels[k]})", row=int(rows[i]))
        out[:, k] = num
    return out


def read_numeric(source: Source, start: int, first_row: int, cols: list[int], labels: list[str],
                 sep: str = ",", min_cells: int | None = None, text_cols: tuple[int, ...] = (),
                 end: int | None = None, max_cells: int | None = None) -> NumericBlock:
    """Parse the rows from byte ``start`` (file row ``first_row``, 1-based) to byte ``end`` (default:
    the end of the file).

    ``cols``: 0-based columns to read as numbers, named ``labels`` in messages; ``text_cols``: columns
    to return as stripped text (``NumericBlock.text``). A non-blank row with fewer than ``min_cells``
    cells (default: the last requested column + 1) is an error naming the row, as is a non-numeric cell
    or a magnitude above :data:`MAX_ABS_VALUE` (infinities included).
    """
    cols = list(cols)
    every = cols + [c for c in text_cols if c not in cols]
    need = (max(every) + 1 if every else 1) if min_cells is None else min_cells
    end = len(source.raw) if end is None else end
    starts, cells, keep = _scan(source.raw, start, end, sep)
    rows = np.arange(len(starts)) + first_row
    short = np.flatnonzero(keep & (cells < need))
    if len(short):
        i = int(short[0])
        raise MocapFormatError(source.path, f"row has {int(cells[i])} cells but the header promises {need}",
                               row=int(rows[i]))
    if max_cells is not None and np.any(keep & (cells > max_cells)):
        i = int(np.flatnonzero(keep & (cells > max_cells))[0])
        raise MocapFormatError(source.path, f"row has {int(cells[i])} cells, at most {max_cells} expected",
                               row=int(rows[i]))
    kept = rows[keep]
    width = int(cells.max()) if len(cells) else 1
    values = np.empty((len(kept), len(cols)))
    if cols and len(kept):
        try:
            df = _frame(source, start, len(starts), sep, width, cols, np.float64)
            if len(df) != len(starts):  # a line layout the scan does not follow
                raise MocapFormatError(source.path, f"{len(df)} rows parsed where the scan found {len(starts)}")
            values = df[cols].to_numpy(dtype=np.float64)[keep]
        except (ValueError, OverflowError) as e:
            if isinstance(e, MocapFormatError):
                raise
            values = _slow_numeric(source, start, sep, width, cols, keep, rows, labels)
    big = ~(np.abs(values) <= MAX_ABS_VALUE) & ~np.isnan(values)
    if big.any():
        i, k = (int(v[0]) for v in np.nonzero(big))
        raise MocapFormatError(source.path, f"value {float(values[i, k]):g} in column {cols[k] + 1} ({labels[k]}) "
                                            f"is out of range (at most {MAX_ABS_VALUE:g} in magnitude)",
                               row=int(kept[i]))
    text = {}
    if text_cols and len(kept):
        df = _frame(source, start, len(starts), sep, width, list(text_cols), str)
        text = dict(zip(text_cols, _text_columns(df, list(text_cols), keep)))
    elif text_cols:
        text = {c: np.empty(0, dtype=object) for c in text_cols}
    return NumericBlock(values, kept, text)
