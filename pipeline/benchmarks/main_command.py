"""The README's main command, timed as a new user runs it: ``python scripts/run_task.py TASK`` in a new
process, its wall clock from start to exit. A cold run has an empty user cache (``XDG_CACHE_HOME``: no
learned constraints, frozen URDFs or collision pairs, as on a fresh machine); a warm run reuses the cache
the cold run before it filled. Cold and warm runs alternate."""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

__all__ = ["run_once", "main_command_runs"]

SCRIPT = Path(__file__).resolve().parents[2] / "scripts" / "run_task.py"


def run_once(task: str, cache_dir: Path, out_dir: Path, extra: tuple = ()) -> dict:
    """One run of the main command with the user cache in ``cache_dir``: its wall clock (s), the run's own
    stage times from ``report.json`` and whether it succeeded."""
    env = dict(os.environ, XDG_CACHE_HOME=str(cache_dir))
    cmd = [sys.executable, str(SCRIPT), task, "--out", str(out_dir), *extra]
    t0 = time.perf_counter()
    p = subprocess.run(cmd, env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    rep = out_dir / "report.json"
    r = json.loads(rep.read_text()) if rep.is_file() else {}
    return {"wall_s": round(wall, 2), "exit_code": p.returncode, "success": bool(r.get("success")),
            "timings_s": r.get("timings_s", {}), "stderr_tail": p.stderr[-300:] if p.returncode else ""}


def main_command_runs(task: str, pairs: int, progress=None) -> list[dict]:
    """``pairs`` times: a cold run on a new empty cache, then a warm run on the cache it filled."""
    rows = []
    with tempfile.TemporaryDirectory(prefix="main-command-") as tmp:
        for k in range(pairs):
            cache = Path(tmp) / f"cache{k}"
            cache.mkdir()
            for kind in ("cold", "warm"):
                r = run_once(task, cache, Path(tmp) / f"run{k}-{kind}")
                rows.append({"kind": kind, "pair": k, **r})
                if progress:
                    progress(rows[-1])
    return rows
