"""How planning cost grows as the passage narrows and the space fills.

Clearance: remove_nut with its nut made for 0.5, 1, 2 and 4 mm of radial clearance (generated variants,
each with its own demonstration), learned, then planned by the paper's method and by CBiRRT (planner 1).
Obstacles: the transfer task remove_nut_obstacle with 0, 2, 4 and 8 posts added beside the path, planned by
the paper's method. Both through the planning benchmark. Writes DIR/README.md, DIR/clearance.png,
DIR/obstacles.png and the benchmark's folders DIR/clearance_method, DIR/clearance_baseline and
DIR/obstacles."""
from __future__ import annotations

import argparse
import io
from pathlib import Path

import matplotlib
import numpy as np

from mocap_io.atomic import atomic_write_bytes, atomic_write_text
from pipeline.benchmarks.cli import benchmark
from pipeline.benchmarks.machine import machine_info
from pipeline.benchmarks.paper import read_trials
from pipeline.benchmarks.scaling import CLEARANCES_MM, OBSTACLE_COUNTS, nut_variant, obstacle_variants
from pipeline.core.paths import user_cache_dir
from pipeline.planning.api import DEFAULT_METHOD
from pipeline.core.sources import git_commit

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend)
from matplotlib.ticker import NullFormatter  # noqa: E402


def _table(rows: list[dict], what: str) -> str:
    lines = [f"| {what} | method | solved | median s | mean s | max s |", "|---|---|---|---|---|---|"]
    for r in rows:
        t = r["times"]
        stats = (f"{np.median(t):.2f} | {np.mean(t):.2f} | {np.max(t):.2f}" if len(t) else "- | - | -")
        lines.append(f"| {r['label']} | {r['method']} | {len(t)}/{r['trials']} | {stats} |")
    return "\n".join(lines) + "\n"


def _plot(rows: list[dict], path: Path, xlabel: str, title: str, log_x: bool) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for method in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == method and len(r["times"])]
        xs = [r["x"] for r in rs]
        ax.plot(xs, [np.median(r["times"]) for r in rs], "o-", label=f"{method}, median")
        ax.fill_between(xs, [np.percentile(r["times"], 25) for r in rs], [np.percentile(r["times"], 75) for r in rs],
                        alpha=0.2)
    if log_x:
        ax.set_xscale("log")
        ax.xaxis.set_minor_formatter(NullFormatter())
    xs = sorted({r["x"] for r in rows})
    ax.set_xticks(xs, [f"{x:g}" for x in xs])
    unsolved = [f"{r['method']}: 0/{r['trials']} at {r['label']}" for r in rows if not len(r["times"])]
    if unsolved:
        ax.text(0.02, 0.02, "none solved: " + "; ".join(unsolved), transform=ax.transAxes, fontsize=7, va="bottom")
    meds = [np.median(r["times"]) for r in rows if len(r["times"])]
    if meds and max(meds) > 10 * min(meds):  # a log scale only where the times span a decade
        ax.set_yscale("log")
        ax.yaxis.set_minor_formatter(NullFormatter())
    else:
        ax.set_ylim(bottom=0)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("planning time of the solved trials (s)")
    ax.set_title(title)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


def _bench(files: dict, method: str, n: int, timeout_s: float, out: Path, label) -> list[dict] | int:
    """Run the planning benchmark on the task files; one row per file."""
    code = benchmark.main(["--tasks", ",".join(str(f) for f in files.values()), "--methods", method,
                           "--trials", str(n), "--timeout-s", str(timeout_s), "--out", str(out)])
    if code != 0:
        return code
    df = read_trials(out)
    rows = []
    for x, f in files.items():
        d = df[(df.task == Path(f).parent.name) & (df.method == method)]
        rows.append({"x": x, "label": label(x), "method": method, "trials": len(d),
                     "times": d[d.status == "success"].time_s.to_numpy(), "commits": set(d.commit)})
    return rows


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--trials", type=int, default=20, help="trials of the paper's method per variant (default 20)")
    ap.add_argument("--baseline-trials", type=int, default=5, help="trials of CBiRRT per variant (default 5; 0: none)")
    ap.add_argument("--timeout-s", type=float, default=60.0, help="planning time limit per trial (default 60)")
    ap.add_argument("--out", type=Path, default=Path("results/scaling"), metavar="DIR")
    ap.add_argument("--tasks-dir", type=Path, default=None, metavar="DIR",
                    help="where the variants are generated (default: the user cache)")
    a = ap.parse_args(argv)
    if a.trials < 1 or a.baseline_trials < 0 or a.timeout_s <= 0:
        ap.error("--trials takes a positive number, --baseline-trials zero or more, --timeout-s a positive time")
    work = a.tasks_dir or user_cache_dir("scaling_tasks")
    nuts = {c: nut_variant(work, c) for c in CLEARANCES_MM}
    clear = []
    for method, n, sub in [(DEFAULT_METHOD, a.trials, "clearance_method"), ("cbirrt", a.baseline_trials, "clearance_baseline")]:
        if n:
            rows = _bench(nuts, method, n, a.timeout_s, a.out / sub, lambda c: f"{c:g} mm")
            if isinstance(rows, int):
                return rows
            clear += rows
    posts = obstacle_variants(work, OBSTACLE_COUNTS)
    obst = _bench(posts, DEFAULT_METHOD, a.trials, a.timeout_s, a.out / "obstacles", lambda k: f"{k} posts")
    if isinstance(obst, int):
        return obst
    _plot(clear, a.out / "clearance.png", "radial clearance of the nut on its stud (mm)",
          "remove_nut: planning time against clearance", True)
    _plot(obst, a.out / "obstacles.png", "posts added beside the path", "remove_nut_obstacle: planning time "
          "against obstacles", False)
    m = machine_info()
    text = ("# How planning cost grows\n\n"
            f"```text\npython scripts/bench_scaling.py --trials {a.trials} --baseline-trials {a.baseline_trials} "
            f"--timeout-s {a.timeout_s:g}\n```\n\n"
            f"Trials at commit {', '.join(sorted(set().union(*(r['commits'] for r in clear + obst))))} (this page at "
            f"{git_commit()}), {m['cpu']} ({m['cores']} cores), {a.timeout_s:g} s per trial, planner seeds "
            f"0-{a.trials - 1}.\n\n"
            "## Clearance\n\nremove_nut with the nut's bore made for each radial clearance over the same stud, and as "
            "much room to the hub's face at the start; each variant has its own demonstration (the same script "
            "and seed) and learns its own constraints.\n\n" + _table(clear, "radial clearance")
            + "\n![planning time against clearance](clearance.png)\n\n"
            "## Obstacles\n\nremove_nut_obstacle with posts (4 x 4 cm, 0.7-1.1 m tall) added at random around the hub "
            "and the goal, each at least 5 cm beside the arm's and the nut's sweep along a path planned without "
            "them: every variant keeps a solution, and the posts crowd the space around it.\n\n"
            + _table(obst, "obstacles") + "\n![planning time against obstacles](obstacles.png)\n")
    atomic_write_text(a.out / "README.md", text)
    print(text)
    return 0
