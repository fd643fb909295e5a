"""Where the project keeps its user caches: ``$XDG_CACHE_HOME/lfd_narrow_passages`` (by default
``~/.cache/lfd_narrow_passages``). A cache of an earlier version under ``~/.cache/lfd_pr2`` is not read: it
can be deleted.

Imports nothing from the project, so every layer can use it."""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["CACHE_NAME", "user_cache_dir"]

#: the folder of the project's caches, inside the user's cache folder
CACHE_NAME = "lfd_narrow_passages"


def user_cache_dir(*parts: str) -> Path:
    """``$XDG_CACHE_HOME/lfd_narrow_passages/<parts...>`` (read at each call, so a test can point it
    elsewhere)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", CACHE_NAME, *parts)
