"""Task-file templates (``string.Template``, ``${name}`` placeholders) that ``new_task.py`` and the example
generator fill in. They are TOML apart from the placeholders, so they read as the files they make."""
from __future__ import annotations

import json
import string
from pathlib import Path

__all__ = ["fill", "toml_string"]

_HERE = Path(__file__).resolve().parent


def toml_string(s: object) -> str:
    """``s`` escaped for the inside of a TOML basic string (quotes, backslashes, control characters)."""
    return json.dumps(str(s), ensure_ascii=False)[1:-1]


def fill(template: str, /, **values: object) -> str:
    """The template ``<template>.toml`` with every placeholder filled; a missing value raises ``KeyError``."""
    return string.Template((_HERE / f"{template}.toml").read_text(encoding="utf-8")).substitute(
        {k: str(v) for k, v in values.items()})
