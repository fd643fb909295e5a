"""The numeric body of a text export, parsed by whole columns.

Every reader splits its file into a small header, which it parses itself by label, and a block of
numeric rows, which :func:`read_numeric` parses here: polars (pandas' C engine where polars refuses)
turns the cells into one float array without a Python step per cell or per row, and a numpy pass over
the rows finds their starts, their cell counts and whether they are blank, so that every error names
the file's own row number. Bad cells (text, a number out of range) fall back to a slower pass that
finds the first one and names its row and column.
"""
from __future__ import annotations

import contextlib
import csv
import io
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field

import numpy as np
import pandas as pd
import polars as pl

from mocap_io._source import Source
from mocap_io.errors import MocapFormatError

__all__ = ["Source", "NumericBlock", "RowsUnconfirmed", "read_numeric", "first_out_of_range", "line_starts",
           "MAX_ABS_VALUE",
           "NA_CELLS"]

#: Ranges longer than this are parsed as two halves in parallel.
_PARALLEL_BYTES = 16 << 20
#: Cells read as "no value" (an occlusion), besides the blank cell.
NA_CELLS = ("", "NaN", "nan", "NAN", "-nan", "-NaN", "+nan")
#: The largest magnitude any cell may hold (after parsing, before units): larger is an error, not data.
MAX_ABS_VALUE = 1e12

_NL, _CR = ord("\n"), ord("\r")

class RowsUnconfirmed(Exception):
    """The row check of an optimistic read found blank or short rows: read again, checked first."""


@dataclass(frozen=True)
class NumericBlock:
    """Parsed numeric rows: ``values`` (n, k) float64 for the requested columns (NaN where blank),
    ``rows`` (n,) their 1-based row numbers in the file, ``text`` column -> (n,) stripped strings for
    the columns asked for as text. Blank rows are left out.

    An optimistic block (``pending`` set) assumes every line is a full, non-blank row while its row
    check runs in another thread; the work done on it goes inside ``with block.confirmed():``, which
    waits for the check and raises :class:`RowsUnconfirmed` when the assumption was wrong (also in
    place of an error raised inside, whose row number would then be wrong)."""

    values: np.ndarray
    rows: np.ndarray
    text: dict = field(default_factory=dict)
    pending: object = None  # a Future of the row check's verdict (True: confirmed)

    @contextlib.contextmanager
    def confirmed(self, wait_at_end: bool = True):
        """Errors inside wait for the row check; so does the end of the block, unless ``wait_at_end``
        is False (the check is then still pending for a later ``confirmed()``)."""
        try:
            yield self
        except MocapFormatError:
            if self.pending is not None and not self.pending.result():
                raise RowsUnconfirmed() from None
            raise
        if wait_at_end and self.pending is not None and not self.pending.result():
            raise RowsUnconfirmed()


def line_starts(arr: np.ndarray) -> np.ndarray:
    """Start offsets of the lines in ``arr``: after ``\\n``, and after a ``\\r`` not followed by ``\\n``
    (pandas' C engine ends a line at either; lone ``\\r`` are looked for only when there are more
    ``\\r`` than ``\\r\\n``)."""
    ends = np.flatnonzero(arr == _NL)
    is_cr = arr == _CR
    if np.count_nonzero(is_cr) != np.count_nonzero(is_cr[ends[ends > 0] - 1]):
        cr = np.flatnonzero(is_cr)
        nxt = np.minimum(cr + 1, len(arr) - 1)
        lone = cr[(cr + 1 >= len(arr)) | (arr[nxt] != _NL)]
        ends = np.union1d(ends, lone)
    starts = np.concatenate([[0], ends + 1])
    return starts[starts < len(arr)] if len(arr) else starts[:0]


def _scan(source: Source, start: int, end: int, sep: str, block: int = 1 << 22) -> tuple[np.ndarray, ...]:
    """Per line of the file's bytes ``start:end``: its start offset (from ``start``), its number of
    cells, and whether it holds anything other than separators and white space. Scanned in blocks of
    about ``block`` bytes that end at a line end, so that the passes run in cache (one pass over 200 MB
    is 10x slower) and the file is never whole in memory."""
    parts = [(s + (pos - start), c, f) for pos, data in source.blocks(start, end, block)
             for s, c, f in [_scan_block(data, sep)]]
    if not parts:
        empty = np.empty(0, dtype=np.int64)
        return empty, empty, empty.astype(bool)
    return tuple(np.concatenate(x) for x in zip(*parts))


def _scan_block(data, sep: str) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Starts, cell counts and non-blank flags of the lines of one block. A line is blank when it holds
    only separators and white space: that takes a byte-by-byte look only for lines with fewer bytes than
    two per cell (a row of numbers has more), found from the line lengths."""
    arr = np.frombuffer(data, dtype=np.uint8)
    starts = line_starts(arr)
    if not len(starts):
        return starts, starts, starts.astype(bool)
    seps = np.add.reduceat((arr == ord(sep)).view(np.uint8), starts, dtype=np.uint32).astype(np.int64)
    lengths = np.diff(np.append(starts, len(arr)))
    filled = lengths > 2 * seps + 2  # more than a terminator and one byte per cell besides the separators
    maybe = np.flatnonzero(~filled)
    if len(maybe):
        ln = lengths[maybe]
        first = np.concatenate([[0], np.cumsum(ln)[:-1]])
        idx = np.repeat(starts[maybe] - first, ln) + np.arange(int(ln.sum()))
        blank_byte = np.isin(arr[idx], np.frombuffer(f" \t\r\n{sep}".encode(), dtype=np.uint8))
        filled[maybe] = np.add.reduceat((~blank_byte).view(np.uint8), first, dtype=np.uint32) > 0
    return starts, seps + 1, filled


def _options(sep: str, width: int, cols: list[int], dtype, nrows: int | None = None) -> dict:
    return dict(sep=sep, header=None, names=range(width), usecols=cols, dtype=dtype, nrows=nrows,
                quoting=csv.QUOTE_NONE, skip_blank_lines=False, keep_default_na=False,
                na_values=list(NA_CELLS) if dtype is not str else [], engine="c", encoding="latin-1",
                index_col=False, low_memory=False)  # one chunk: a wide row anywhere sets no chunk's width, no
    # column gets one type in one chunk and another in the next (pandas' DtypeWarning)


def _frame(source: Source, start: int, nrows: int | None, sep: str, width: int, cols: list[int],
           dtype) -> pd.DataFrame:
    with (open(source.path, "rb") if source.on_disk else io.BytesIO(source.raw)) as fh:  # noqa: SIM115
        fh.seek(start)
        return pd.read_csv(fh, **_options(sep, width, cols, dtype, nrows))


def _kept_frame(source: Source, start: int, end: int, starts: np.ndarray, keep: np.ndarray, sep: str, width: int,
                cols: list[int], dtype) -> pd.DataFrame:
    """The kept (non-blank) lines of ``start:end`` as a frame, one row each, in order. Blank lines are left
    out before pandas sees them: a line of separators alone may be as wide as it likes (100,000 cells)
    without setting the width of the others."""
    if keep.all():
        return _frame(source, start, len(starts), sep, width, cols, dtype)
    data = source.read(start, end - start)
    stops = np.append(starts[1:], len(data))
    kept = b"".join(data[a:b] if data[b - 1:b] in (b"\n", b"\r") else data[a:b] + b"\n"
                    for a, b in zip(starts[keep].tolist(), stops[keep].tolist()))
    return pd.read_csv(io.BytesIO(kept), **_options(sep, width, cols, dtype, int(keep.sum())))


def _text_columns(df: pd.DataFrame, cols: list[int]) -> list[np.ndarray]:
    return [df[c].fillna("").astype(str).str.strip().to_numpy(dtype=object) for c in cols]


def _slow_numeric(source: Source, start: int, end: int, sep: str, width: int, cols: list[int], starts: np.ndarray,
                  keep: np.ndarray, rows: np.ndarray, labels: list[str]) -> np.ndarray:
    """The slow pass: every cell as text; blank (also white-space-only) cells are NaN, anything else that
    is not a number raises, naming its row and column."""
    rows = rows[keep]
    texts = _text_columns(_kept_frame(source, start, end, starts, keep, sep, width, cols, str), cols)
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


def _parse_range(source: Source, start: int, end: int, nrows: int | None, sep: str, cols: list[int]):
    """Lines ``start:end`` (``nrows`` of them, when known) parsed by pandas; types inferred (a float
    dtype costs 40 %)."""
    width = max(cols) + 1
    if source.on_disk and (nrows is not None or end == source.size):
        return _frame(source, start, nrows, sep, width, cols, None)
    return pd.read_csv(io.BytesIO(source.read(start, end - start)), **_options(sep, width, cols, None))


def _split(source: Source, start: int, end: int) -> tuple[int, int] | None:
    """A line end near the middle of ``start:end`` and the number of lines before it (counted as pandas
    counts them), or None for a short range."""
    if end - start < _PARALLEL_BYTES:
        return None
    head = source.read(start + (end - start) // 2, 1 << 20)
    nl = head.find(b"\n")
    if nl < 0:
        return None
    mid = start + (end - start) // 2 + nl + 1
    lines = sum(len(line_starts(np.frombuffer(data, dtype=np.uint8)))
                for _, data in source.blocks(start, mid, 1 << 22))
    return mid, lines


def _parse_polars(source: Source, first_row: int, sep: str, cols: list[int]) -> np.ndarray:
    """The requested columns of every line from file row ``first_row`` to the end, parsed by polars
    (multi-threaded, outside the GIL: 0.45 s for a 130 MB take where pandas takes 0.7-1.0 s beside the
    scan). Raises on anything polars does not read as numbers (the caller falls back to pandas)."""
    width = max(cols) + 1
    df = pl.read_csv(source.path, separator=sep, skip_rows=first_row - 1, has_header=False, quote_char=None,
                     schema={f"column_{j + 1}": pl.Float64 for j in range(width)}, columns=cols,
                     null_values=list(NA_CELLS), truncate_ragged_lines=True, encoding="utf8-lossy",
                     extra_columns="ignore")
    return np.asfortranarray(df.to_numpy(), dtype=np.float64)


def _parse(source: Source, start: int, end: int, sep: str, cols: list[int], first_row: int) -> np.ndarray | None:
    """The fast pass: the requested columns of every line from ``start`` to ``end`` as float64 (NaN where
    blank), or None when a cell is not a number. Polars reads a whole file on disk; pandas reads the
    rest (a section of a file, rewritten text) and what polars refuses, a long range as two halves in
    two threads (1.4x on 2 cores)."""
    if source.on_disk and end == source.size and sep != " ":
        try:
            return _parse_polars(source, first_row, sep, cols)
        except Exception:  # noqa: BLE001 - any refusal (a non-number, a lone \r, bad UTF-8): pandas decides
            pass
    try:
        split = _split(source, start, end)
        if split is None:
            return _columns([_parse_range(source, start, end, None, sep, cols)], cols)
        mid, n1 = split
        with ThreadPoolExecutor(1) as pool:
            second = pool.submit(_parse_range, source, mid, end, None, sep, cols)
            first = _parse_range(source, start, mid, n1, sep, cols)
            return _columns([first, second.result()], cols)
    except (ValueError, OverflowError, pd.errors.ParserError):
        return None


def _columns(dfs: list[pd.DataFrame], cols: list[int]) -> np.ndarray:
    """The frames' columns, one frame after the other, as one (n, k) float64 array (column-major) in
    ``cols`` order. A column that pandas did not parse as numbers raises ValueError (the caller's slow
    pass names the cell)."""
    values = np.empty((sum(len(df) for df in dfs), len(cols)), order="F")
    row = 0
    for df in dfs:
        for k, c in enumerate(cols):
            col = df[c].to_numpy()
            if col.dtype.kind not in "fiu":
                raise ValueError(f"column {c} parsed as {col.dtype}")
            values[row:row + len(df), k] = col
        row += len(df)
    return values


def first_out_of_range(values: np.ndarray, bound: float) -> tuple[int, ...] | None:
    """The index of the first value whose magnitude is over ``bound`` (inf included, NaN not), or None:
    one max/min pass, and a search only when it fails."""
    if not values.size:
        return None
    hi = np.fmax.reduce(values, axis=None)  # NaN only if every value is
    if np.isnan(hi) or (hi <= bound and np.fmin.reduce(values, axis=None) >= -bound):
        return None
    return tuple(int(v[0]) for v in np.nonzero(~(np.abs(values) <= bound) & ~np.isnan(values)))


def _check_range(source: Source, values: np.ndarray, rows: np.ndarray, cols: list[int], labels: list[str]) -> None:
    at = first_out_of_range(values, MAX_ABS_VALUE)
    if at is not None:
        i, k = at
        raise MocapFormatError(source.path, f"value {float(values[i, k]):g} in column {cols[k] + 1} ({labels[k]}) "
                                            f"is out of range (at most {MAX_ABS_VALUE:g} in magnitude)",
                               row=int(rows[i]))


def _optimistic(source: Source, start: int, end: int, sep: str, need: int, first_row: int, parsed: np.ndarray,
                cols: list[int], labels: list[str]) -> NumericBlock:
    """The parse as a block of rows ``first_row, first_row + 1, ...``, with the row check (every line a
    full, non-blank row, as many lines as parsed rows) running in a thread beside the caller's work."""

    def check() -> bool:
        starts, cells, keep = _scan(source, start, end, sep)
        return len(starts) == len(parsed) and bool(keep.all()) and not np.any(cells < need)

    pool = ThreadPoolExecutor(1)
    pending = pool.submit(check)
    pool.shutdown(wait=False)
    block = NumericBlock(parsed, np.arange(len(parsed)) + first_row, {}, pending)
    with block.confirmed(wait_at_end=False):
        _check_range(source, parsed, block.rows, cols, labels)
    return block


def read_numeric(source: Source, start: int, first_row: int, cols: list[int], labels: list[str],
                 sep: str = ",", min_cells: int | None = None, text_cols: tuple[int, ...] = (),
                 end: int | None = None, max_cells: int | None = None, optimistic: bool = False) -> NumericBlock:
    """Parse the rows from byte ``start`` (file row ``first_row``, 1-based) to byte ``end`` (default:
    the end of the file).

    ``cols``: 0-based columns to read as numbers, named ``labels`` in messages; ``text_cols``: columns
    to return as stripped text (``NumericBlock.text``). A non-blank row with fewer than ``min_cells``
    cells (default: the last requested column + 1) is an error naming the row, as is a non-numeric cell
    or a magnitude above :data:`MAX_ABS_VALUE` (infinities included). ``optimistic``: return the parse
    at once, with its row check running beside the caller's work (see :class:`NumericBlock`).
    """
    cols = list(cols)
    every = cols + [c for c in text_cols if c not in cols]
    need = (max(every) + 1 if every else 1) if min_cells is None else min_cells
    end = source.size if end is None else end
    parsed = _parse(source, start, end, sep, cols, first_row) if cols else None  # uses both cores
    if optimistic and isinstance(parsed, np.ndarray) and not text_cols and max_cells is None:
        return _optimistic(source, start, end, sep, need, first_row, parsed, cols, labels)
    starts, cells, keep = _scan(source, start, end, sep)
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
    width = int(cells[keep].max()) if keep.any() else 1  # blank lines do not set the width
    values = np.empty((len(kept), len(cols)))
    if cols and len(kept):
        if isinstance(parsed, np.ndarray) and len(parsed) == len(starts):
            values = parsed if keep.all() else parsed[keep]
        else:  # a bad cell, or a line layout the first pass did not follow: the slow pass names the cell
            values = _slow_numeric(source, start, end, sep, width, cols, starts, keep, rows, labels)
    _check_range(source, values, kept, cols, labels)
    text = {}
    if text_cols and len(kept):
        df = _kept_frame(source, start, end, starts, keep, sep, width, list(text_cols), str)
        text = dict(zip(text_cols, _text_columns(df, list(text_cols))))
    elif text_cols:
        text = {c: np.empty(0, dtype=object) for c in text_cols}
    return NumericBlock(values, kept, text)
