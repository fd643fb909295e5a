"""Which of this project's files a result depends on, by content: the stage cache's key.

:func:`import_closure` follows the import statements (also those inside functions) of the project's
packages from a few entry modules (and the ``_EXPORTS`` maps of the packages that import their names
on first use), so a change to any file that learning can run, the mocap readers
included, gives a new key, and a change to the planner or the video does not."""
from __future__ import annotations

import ast
import hashlib
import subprocess
from pathlib import Path

__all__ = ["PACKAGES", "import_graph", "import_closure", "content_hash", "git_commit"]

#: The project's own packages; imports of anything else are not followed.
PACKAGES = ("mocap_io", "robots", "tasks", "pipeline")


def _module_file(root: Path, name: str) -> Path | None:
    base = root.joinpath(*name.split("."))
    for f in (base.with_suffix(".py"), base / "__init__.py"):
        if f.is_file():
            return f
    return None


def _imports(root: Path, name: str, f: Path) -> set[str]:
    """Dotted names of the project modules that file ``f`` (module ``name``) imports."""
    package = name if f.name == "__init__.py" else name.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(f.read_text(encoding="utf-8"), filename=str(f))):
        if (isinstance(node, ast.Assign) and isinstance(node.value, ast.Dict)
                and any(isinstance(t, ast.Name) and t.id == "_EXPORTS" for t in node.targets)):
            # a package that imports its names on first use: {name: submodule} counts as importing them
            out.update(f"{package}.{v.value}" for v in node.value.values
                       if isinstance(v, ast.Constant) and isinstance(v.value, str))
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                parts = package.split(".")
                base = ".".join(parts[:len(parts) - node.level + 1] + ([node.module] if node.module else []))
            else:
                base = node.module or ""
            out.add(base)
            out.update(f"{base}.{a.name}" for a in node.names)  # ``from pkg import module``
    mods = set()
    for m in out:
        parts = m.split(".")
        if parts[0] not in PACKAGES:
            continue
        for k in range(1, len(parts) + 1):  # the packages on the way are imported too
            prefix = ".".join(parts[:k])
            if _module_file(root, prefix) is not None:
                mods.add(prefix)
    return mods


def module_names(root: Path) -> list[str]:
    """Every module of the project's packages under ``root``, as dotted names."""
    out = []
    for pkg in PACKAGES:
        for f in sorted((Path(root) / pkg).rglob("*.py")):
            parts = f.relative_to(root).with_suffix("").parts
            out.append(".".join(parts[:-1] if parts[-1] == "__init__" else parts))
    return out


def import_graph(root: Path) -> dict[str, set[str]]:
    """Module -> the project modules it imports (at the top or inside functions), for every module."""
    root = Path(root)
    return {m: _imports(root, m, _module_file(root, m)) - {m} for m in module_names(root)}


def import_closure(entries: tuple[str, ...], root: Path) -> list[Path]:
    """The files of every project module that ``entries`` import, directly or not, sorted."""
    seen: dict[str, Path] = {}
    todo = list(entries)
    while todo:
        name = todo.pop()
        if name in seen:
            continue
        f = _module_file(root, name)
        if f is None:
            raise FileNotFoundError(f"module {name} is not under {root}")
        seen[name] = f
        todo.extend(m for m in _imports(root, name, f) if m not in seen)
    return sorted(set(seen.values()))


def content_hash(files: list[Path], root: Path) -> str:
    """SHA-256 (16 hex digits) of the files' paths relative to ``root`` and their bytes."""
    h = hashlib.sha256()
    for f in sorted(files):
        h.update(str(Path(f).resolve().relative_to(root.resolve())).encode())
        h.update(b"\0")
        h.update(Path(f).read_bytes())
        h.update(b"\0")
    return h.hexdigest()[:16]


def git_commit(root: Path | None = None) -> str:
    """The commit of the package's checkout ("+dirty" with local changes to tracked files outside the
    outputs, ``results/`` and ``runs/``, which a benchmark rewrites as it runs), or "unknown" (an installed
    copy without git)."""
    root = Path(__file__).resolve().parents[2] if root is None else Path(root)
    try:
        c = subprocess.run(["git", "-C", str(root), "rev-parse", "--short=10", "HEAD"], capture_output=True,
                           text=True, timeout=10).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--untracked-files=no", "--", ".",
                                ":(exclude)results", ":(exclude)runs"],
                               capture_output=True, text=True, timeout=10).stdout.strip()
        return (c + ("+dirty" if dirty else "")) if c else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"
