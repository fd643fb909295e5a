"""Measure how narrow each passage is: the fraction of random perturbations of the seated object that
collide (nut on its stud and tire on the studs: 1 cm / 5 deg; cup in its compartment: 2 cm / 10 deg)."""
from __future__ import annotations

import argparse
import json
from pathlib import Path

from mocap_io.atomic import atomic_write_text
from pipeline.benchmarks.passages import passage_report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--samples", type=int, default=2000, help="perturbations per passage (default 2000)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None, help="write the report as JSON here")
    a = ap.parse_args(argv)
    rep = passage_report(a.samples, a.seed)
    for r in rep:
        print(f"{r['task']:13s} {r['collision_rate']:6.1%} of {r['samples']} perturbations up to "
              f"{r['max_translation_m'] * 100:.0f} cm / {r['max_rotation_deg']:.0f} deg collide "
              f"(required > {r['required']:.0%}; clearance {r['clearance_m'] * 1000:.1f} mm)")
    if a.out:
        atomic_write_text(a.out, json.dumps({"seed": a.seed, "passages": rep}, indent=1))
        print(f"wrote {a.out}")
    return 0 if all(r["collision_rate"] > r["required"] for r in rep) else 1

