#!/usr/bin/env python3
"""Regenerate the PR2's sampled self-collision pairs (``lfd-collision-pairs``).

The code is in ``pipeline.cli.collision_pairs``; ``--help`` lists the options."""
import sys

from pipeline.cli.collision_pairs import main

if __name__ == "__main__":
    sys.exit(main())
