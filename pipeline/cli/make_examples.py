"""Write the two example user tasks into ``tasks/examples/`` (their generator is
:mod:`tasks.generators.examples`). Needs ``manifold3d`` for the meshes' boolean operations."""
from __future__ import annotations

import argparse
from pathlib import Path

from tasks.generators.examples import EXAMPLE_NAMES, EXAMPLES, write_example

__all__ = ["main"]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="make_example_tasks", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=EXAMPLES, help=f"folder of the examples (default {EXAMPLES})")
    a = ap.parse_args(argv)
    for name in EXAMPLE_NAMES:
        print(f"wrote {write_example(name, a.out / name)}")
    return 0

