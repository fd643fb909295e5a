"""Regenerate the committed demonstrations tasks/<task>/demo.csv and demo_truth.json (seeded), and the
second demonstrations of unhang_tire, hang_tire and retrieve_cup in another style (demo_spun.csv,
demo_next_stud.csv, demo_other_side.csv)."""
from __future__ import annotations

import argparse
from pathlib import Path


from tasks import PAPER_TASKS
from tasks.generators import DEMO_SEEDS, SECOND_DEMOS, write_demo, write_second_demo


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='lfd-make-demos', description=__doc__)
    ap.add_argument("tasks", nargs="*", default=list(PAPER_TASKS), help=f"paper tasks (default: all of {', '.join(PAPER_TASKS)})")
    ap.add_argument("--out", type=Path, default=Path(__file__).resolve().parents[2] / "tasks",
                    help="folder that receives <task>/demo.csv (default: the package's tasks/)")
    a = ap.parse_args(argv)
    for t in a.tasks:
        if t not in DEMO_SEEDS:
            ap.error(f"{t!r} is not a paper task; choose from {', '.join(PAPER_TASKS)}")
        csv, truth = write_demo(t, a.out / t, DEMO_SEEDS[t])
        print(f"{t}: {csv} ({csv.stat().st_size // 1024} KiB), {truth.name}, seed {DEMO_SEEDS[t]}")
        if t in SECOND_DEMOS:
            csv2 = write_second_demo(t, a.out / t)
            print(f"{t}: {csv2} ({csv2.stat().st_size // 1024} KiB), seed {SECOND_DEMOS[t][1]}: {SECOND_DEMOS[t][2]}")
    return 0

