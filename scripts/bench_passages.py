#!/usr/bin/env python3
"""How narrow each passage is: the share of small perturbations that collide.

The code is in ``pipeline.benchmarks.cli.passages``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.passages import main

if __name__ == "__main__":
    sys.exit(main())
