"""Where the project keeps its user caches: ``$XDG_CACHE_HOME/lfd_pr2`` (``~/.cache/lfd_pr2`` by default).

Imports nothing from the project, so every layer can use it."""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["user_cache_dir"]


def user_cache_dir(*parts: str) -> Path:
    """``$XDG_CACHE_HOME/lfd_pr2/<parts...>`` (read at each call, so a test can point it elsewhere)."""
    return Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache", "lfd_pr2", *parts)
