"""Regenerate a built-in robot's sampled self-collision pairs (robots/data/<robot>_self_collision_pairs.json)."""
from __future__ import annotations

import argparse
import json

import logging

from mocap_io.atomic import atomic_write_text
from robots.robot_file import ROBOT_NAMES, get_robot
from robots.self_collision import pairs_data_file, self_collision_pairs


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog='lfd-collision-pairs', description=__doc__)
    ap.add_argument("robots", nargs="*", default=list(ROBOT_NAMES), help=f"robots (default: {' '.join(ROBOT_NAMES)})")
    ap.add_argument("--samples", type=int, default=3000, help="random arm configurations (default 3000)")
    ap.add_argument("--seed", type=int, default=0)
    a = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    for name in a.robots:
        spec = get_robot(name)
        d = self_collision_pairs(spec, n_samples=a.samples, seed=a.seed, recompute=True)
        f = pairs_data_file(spec.name)
        atomic_write_text(f, json.dumps(d, indent=1))
        print(f"{f}: {len(d['check'])} pairs checked, " +
              ", ".join(f"{len(v)} {k}" for k, v in d["disabled"].items())
              + f"; {len(d['confirm_on_meshes'])} falsely overlapping pairs confirmed on the real meshes")
    return 0
