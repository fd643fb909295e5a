"""Regenerate robots/data/pr2_self_collision_pairs.json (the sampled right-arm self-collision pairs)."""
from __future__ import annotations

import argparse
import json

from pipeline.bullet import pb
from mocap_io.atomic import atomic_write_text
from robots import PR2
from robots.collision import _DATA, self_collision_pairs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='lfd-collision-pairs', description=__doc__)
    ap.add_argument("--samples", type=int, default=3000, help="random arm configurations (default 3000)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    c = pb.connect(pb.DIRECT)
    d = self_collision_pairs(PR2.load(c), n_samples=a.samples, seed=a.seed, recompute=True)
    atomic_write_text(_DATA, json.dumps(d, indent=1))
    print(f"{_DATA}: {len(d['check'])} pairs checked, " +
          ", ".join(f"{len(v)} {k}" for k, v in d["disabled"].items()))
    return 0

