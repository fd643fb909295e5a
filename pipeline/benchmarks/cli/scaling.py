"""How planning cost grows as the passage narrows: remove_nut with its nut made for 0.5, 1, 2 and 4 mm of
radial clearance (generated variants, each with its own demonstration), learned, then planned by the
paper's method and by CBiRRT (planner 1) through the planning benchmark. Writes DIR/clearance.md,
DIR/clearance.png and the benchmark's folders DIR/method and DIR/baseline."""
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
from pipeline.benchmarks.scaling import CLEARANCES_MM, nut_variant, variant_name
from pipeline.paths import user_cache_dir
from pipeline.planning.api import DEFAULT_METHOD
from pipeline.sources import git_commit

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend)


def _table(rows: list[dict]) -> str:
    lines = ["| radial clearance | method | solved | median s | mean s | max s |", "|---|---|---|---|---|---|"]
    for r in rows:
        t = r["times"]
        stats = (f"{np.median(t):.2f} | {np.mean(t):.2f} | {np.max(t):.2f}" if len(t) else "- | - | -")
        lines.append(f"| {r['clearance_mm']:g} mm | {r['method']} | {len(t)}/{r['trials']} | {stats} |")
    return "\n".join(lines) + "\n"


def _plot(rows: list[dict], path: Path) -> None:
    fig, ax = plt.subplots(figsize=(6, 4))
    for method in dict.fromkeys(r["method"] for r in rows):
        rs = [r for r in rows if r["method"] == method and len(r["times"])]
        ax.plot([r["clearance_mm"] for r in rs], [np.median(r["times"]) for r in rs], "o-", label=f"{method}, median")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xticks(CLEARANCES_MM, [f"{c:g}" for c in CLEARANCES_MM])
    ax.set_xlabel("radial clearance of the nut on its stud (mm)")
    ax.set_ylabel("planning time of the solved trials (s)")
    ax.set_title("remove_nut: planning time against clearance")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=120)
    plt.close(fig)
    atomic_write_bytes(path, buf.getvalue())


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
    files = {c: nut_variant(work, c) for c in CLEARANCES_MM}
    tasks = ",".join(str(f) for f in files.values())
    runs = [(DEFAULT_METHOD, a.trials, a.out / "method")]
    if a.baseline_trials:
        runs.append(("cbirrt", a.baseline_trials, a.out / "baseline"))
    rows = []
    for method, n, out in runs:
        code = benchmark.main(["--tasks", tasks, "--methods", method, "--trials", str(n),
                               "--timeout-s", str(a.timeout_s), "--out", str(out)])
        if code != 0:
            return code
        df = read_trials(out)
        for c in CLEARANCES_MM:
            d = df[(df.task == variant_name(c)) & (df.method == method)]
            ok = d[d.status == "success"]
            rows.append({"clearance_mm": c, "method": method, "trials": len(d), "times": ok.time_s.to_numpy()})
    _plot(rows, a.out / "clearance.png")
    m = machine_info()
    atomic_write_text(a.out / "clearance.md", (
        "# Planning time against the clearance of the passage\n\n"
        f"remove_nut with the nut's bore made for each radial clearance (and as much room to the hub's face at "
        f"the start), {a.timeout_s:g} s per trial, commit {git_commit()}, {m['cpu']} ({m['cores']} cores).\n\n"
        + _table(rows) + "\n![planning time against clearance](clearance.png)\n"))
    print(_table(rows))
    return 0
