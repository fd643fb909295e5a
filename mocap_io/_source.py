"""A text export's bytes as the readers see them: the file read once, its lines, the byte ranges of its
rows, and the header rows decoded as text.

Two rules hold for every reader, so that no format handles them on its own:

- a UTF-8 byte-order mark (as Excel's "CSV UTF-8" writes it) is not part of the file's first cell: a
  file that starts with one is read as the bytes after it;
- a line ends at ``\n``, at ``\r\n`` and at a lone ``\r`` (as pandas' C engine, the numeric reader, ends
  it), whatever mix of them a file has, line by line."""
from __future__ import annotations

import csv
import re
from pathlib import Path

from mocap_io.errors import MocapFormatError

__all__ = ["Source", "BOM"]

BOM = b"\xef\xbb\xbf"
#: a line end: CRLF, LF or a lone CR
_LINE_END = re.compile(rb"\r\n|\n|\r")


class Source:
    """A file to parse. Its head is read for the header; the body is streamed in blocks for the scan and
    read by pandas from the file itself, so the whole file is in memory only where a reader asks for
    :attr:`raw` (Vicon's section search) or gives the bytes (``Source.of_bytes``, for rewritten text)."""

    def __init__(self, path: Path, raw: bytes | None = None, size: int | None = None):
        self.path = Path(path)
        self._raw = raw
        self.size = len(raw) if raw is not None else int(size or 0)

    @classmethod
    def open(cls, path) -> "Source":
        path = Path(path)
        try:
            with open(path, "rb") as fh:
                head = fh.read(65536)
            size = path.stat().st_size
        except OSError as e:
            raise MocapFormatError(path, f"cannot read file: {e.strerror or e}") from None
        if b"\x00" in head:
            raise MocapFormatError(path, "binary file, not a text mocap export")
        if head.startswith(BOM):  # read as the text after the mark (offsets count from there)
            try:
                return cls.of_bytes(path, path.read_bytes()[len(BOM):])
            except OSError as e:
                raise MocapFormatError(path, f"cannot read file: {e.strerror or e}") from None
        return cls(path, size=size)

    @classmethod
    def of_bytes(cls, path, raw: bytes) -> "Source":
        return cls(path, raw=raw)

    @property
    def on_disk(self) -> bool:
        return self._raw is None

    @property
    def raw(self) -> bytes:
        """The whole file (read once, on first use)."""
        if self._raw is None:
            try:
                self._raw = self.path.read_bytes()
            except OSError as e:
                raise MocapFormatError(self.path, f"cannot read file: {e.strerror or e}") from None
        return self._raw

    def read(self, start: int, n: int) -> bytes:
        if self._raw is not None:
            return self._raw[start:start + n]
        with open(self.path, "rb") as fh:
            fh.seek(start)
            return fh.read(n)

    def blocks(self, start: int, end: int, size: int):
        """``(offset, bytes)`` of consecutive blocks of about ``size`` bytes from ``start`` to ``end``,
        each ending at a line end (or at ``end``)."""
        if self._raw is not None:
            pos = start
            while pos < end:
                stop = min(pos + size, end)
                if stop < end:
                    k = self._raw.rfind(b"\n", pos, stop)
                    if k < 0:
                        k = self._raw.find(b"\n", stop, end)
                    stop = k + 1 if k >= 0 else end
                yield pos, memoryview(self._raw)[pos:stop]
                pos = stop
            return
        with open(self.path, "rb") as fh:
            fh.seek(start)
            pos, carry = start, b""
            while pos < end:
                chunk = carry + fh.read(min(size, end - pos - len(carry)))
                if not chunk:
                    break
                last = pos + len(chunk) >= end
                k = len(chunk) if last else chunk.rfind(b"\n") + 1
                if k == 0:  # a line longer than the block: read on
                    carry = chunk
                    continue
                yield pos, chunk[:k]
                carry = chunk[k:]
                pos += k

    def decode(self, data: bytes) -> str:
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            return data.decode("latin-1")

    def head_lines(self, max_lines: int, start: int = 0) -> list[tuple[int, str]]:
        """The first ``max_lines`` lines from byte ``start`` as ``(byte offset of the line, text without
        its line end)``; a line ends at LF, CRLF or a lone CR."""
        out: list[tuple[int, str]] = []
        buf, base, pos = b"", start, 0  # buf holds the bytes from base; pos indexes into it
        while len(out) < max_lines and base + pos < self.size:
            m = _LINE_END.search(buf, pos)
            at_end = base + len(buf) >= self.size
            # a match that ends the buffer might be the CR of a CRLF split across two reads
            if (m is None or (m.end() == len(buf) and buf.endswith(b"\r"))) and not at_end:
                more = self.read(base + len(buf), max(65536, len(buf)))
                if more:
                    buf += more
                    continue
            stop = m.end() if m is not None else len(buf)
            text = buf[pos:m.start()] if m is not None else buf[pos:]
            out.append((base + pos, self.decode(text)))
            pos = stop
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
