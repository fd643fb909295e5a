#!/usr/bin/env python3
"""Compare two runs of the same commands at two commits: the same behaviour, or where it differs.

The code is in ``pipeline.benchmarks.cli.behaviour``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.behaviour import main

if __name__ == "__main__":
    sys.exit(main())
