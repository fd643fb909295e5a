"""Atomic file output: write to a temporary file beside the target, then rename over it."""
from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import BinaryIO, Callable

import numpy as np

__all__ = ["atomic_write_text", "atomic_write_bytes", "atomic_write_with", "atomic_write_json", "atomic_write_npz",
           "jsonable", "umask_mode"]


def umask_mode() -> int:
    """The mode a newly created file gets under the process's umask (temporary files are 0600)."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` so that readers see the old file or the whole new one, never a part."""
    return atomic_write_with(path, lambda fh: fh.write(data))


def atomic_write_with(path, write: Callable[[BinaryIO], object]) -> Path:
    """Call ``write(fh)`` on a binary temporary file beside ``path``, then rename it over ``path``; on
    any exception the temporary file is removed and ``path`` is left as it was."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            write(fh)
        os.chmod(tmp, umask_mode())
        os.replace(tmp, path)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    return path


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def jsonable(o):
    """``json.dumps``' ``default``: numpy arrays as lists, numpy scalars as Python numbers, anything else
    by its ``str``."""
    if hasattr(o, "tolist"):
        return o.tolist()
    return str(o)


def atomic_write_json(path, obj, indent: int | None = 1) -> Path:
    """``obj`` as JSON (numpy values converted by :func:`jsonable`), written atomically."""
    return atomic_write_text(path, json.dumps(obj, indent=indent, default=jsonable))


def atomic_write_npz(file, /, **arrays) -> Path:
    """``numpy.savez`` of ``arrays`` (any names, ``path`` included) into ``file``, atomically."""
    return atomic_write_with(file, lambda fh: np.savez(fh, **arrays))
