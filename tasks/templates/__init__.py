"""Task-file templates: commented TOML files that ``new_task.py`` and the example generator fill in through
the project's TOML writer (:func:`pipeline.core.toml_io.edit_toml`), so a written task file keeps the
template's comments. Each template is a valid task file's layout, with example values."""
from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from pipeline.core.toml_io import edit_toml

__all__ = ["fill", "template_text"]

_HERE = Path(__file__).resolve().parent


def template_text(template: str) -> str:
    """The text of the template ``<template>.toml``."""
    return (_HERE / f"{template}.toml").read_text(encoding="utf-8")


def fill(template: str, edits: Mapping[str, object], comments: Mapping[str, str] | None = None) -> str:
    """The template ``<template>.toml`` with the values of ``edits`` (dotted keys, see
    :func:`~pipeline.core.toml_io.edit_toml`) set, its comments kept."""
    return edit_toml(template_text(template), edits, comments)
