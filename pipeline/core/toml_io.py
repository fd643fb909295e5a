"""TOML files in and out: the one reader of the project's data files (task files, robot files), and the one
writer, which edits a document with `tomlkit <https://github.com/python-poetry/tomlkit>`_ so that its
comments and layout stay where they were (``new_task.py`` filling its template, ``place_robot.py`` writing
a robot's placement into a task file, the scaling benchmark deriving its variants of a task file).

Imports only :mod:`mocap_io` and :mod:`pipeline.core.errors`, so every layer can use it."""
from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import tomlkit
from tomlkit.items import Item

from mocap_io.transforms import matrix_to_rpy
from pipeline.core.errors import InputError

__all__ = ["read_toml", "edit_toml", "toml_item", "pose_text", "number_text", "DELETE", "Append"]

#: an :func:`edit_toml` value that removes the key
DELETE = object()


class Append(tuple):
    """An :func:`edit_toml` value: these tables (dicts) appended to the array of tables at the key (made when
    missing), after the ones it has."""


def read_toml(file: Path, error: type[InputError] = InputError, what: str = "file") -> tuple[dict, bytes]:
    """The TOML document of ``file`` and its bytes; ``error`` (one line naming the file) when it is missing,
    not UTF-8 or not valid TOML. ``what`` names the kind of file in the message ("task file")."""
    file = Path(file)
    if not file.is_file():
        raise error(f"{file}: no such {what}")
    data = file.read_bytes()
    try:
        return tomllib.loads(data.decode("utf-8")), data
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise error(f"{file}: not valid TOML: {exc}") from None


def number_text(x: float, digits: int = 6) -> str:
    """A number as TOML text: rounded to ``digits`` decimals, then at most ``digits`` significant digits (no
    negative zero)."""
    return f"{round(float(x), digits) + 0.0:.{digits}g}"


def _numbers(v, digits: int) -> str:
    return "[" + ", ".join(number_text(x, digits) for x in np.ravel(v)) + "]"


def pose_text(T: np.ndarray, rotation: str = "rpy_deg", digits: int = 6) -> str:
    """A pose table's TOML text, ``{ xyz_m = [...], rpy_deg = [...] }`` (``rotation="rpy_deg"``) or with
    ``rotation = [[...], [...], [...]]`` (``rotation="rotation"``), as :func:`pipeline.core.tables.pose_table`
    reads it."""
    T = np.asarray(T, dtype=float)
    xyz = _numbers(T[:3, 3], digits)
    if rotation == "rpy_deg":
        rot = _numbers(np.degrees(matrix_to_rpy(T[:3, :3])), digits)
    elif rotation == "rotation":
        rot = "[" + ", ".join(_numbers(r, digits) for r in T[:3, :3]) + "]"
    else:
        raise ValueError(f"rotation must be 'rpy_deg' or 'rotation', not {rotation!r}")
    return f"{{ xyz_m = {xyz}, {rotation} = {rot} }}"


def toml_item(text: str) -> Item:
    """The TOML value written as ``text`` (an inline table, an array, a number), as a tomlkit item that keeps
    that layout when written."""
    return tomlkit.parse(f"v = {text}\n")["v"]


def _container(doc, path: list, create: bool):
    node = doc
    for k in path:
        if isinstance(k, int):
            node = node[k]
        elif k in node:
            node = node[k]
        elif create:
            node[k] = tomlkit.table()
            node = node[k]
        else:
            return None
    return node


def _table(d: Mapping):
    table = tomlkit.table()
    for k, v in d.items():
        table.add(k, v)
    return table


def _path(key: str) -> list:
    return [int(p) if p.isdigit() else p for p in key.split(".")]


def edit_toml(text: str, edits: Mapping[str, object], comments: Mapping[str, str] | None = None) -> str:
    """``text`` (a TOML document) with the values of ``edits`` set, every comment and line it had kept.

    A key is dotted (``"grasp.T_tool_object"``; an integer picks an element of an array of tables:
    ``"obstacles.0.pose"``); missing tables are made. A value is a Python value (str, float, bool, list,
    dict), a tomlkit item (:func:`toml_item` keeps a layout), :data:`DELETE`, or :class:`Append`. A dict
    value replaces the table at that key, one key per line. ``comments`` puts a comment at the end of an edited key's line.
    The result is checked: it parses as TOML."""
    doc = tomlkit.parse(text)
    for key, value in edits.items():
        *up, last = _path(key)
        node = _container(doc, up, create=value is not DELETE)
        if value is DELETE:
            if node is not None and last in node:
                del node[last]
            continue
        if isinstance(value, Append):
            if last not in node:
                node[last] = tomlkit.aot()
            for d in value:
                node[last].append(_table(d))
            continue
        node[last] = _table(value) if isinstance(value, Mapping) and not isinstance(value, Item) else value
        if comments and key in comments:
            node[last].comment(comments[key])
    out = tomlkit.dumps(doc)
    tomllib.loads(out)
    return out
