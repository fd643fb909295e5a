#!/usr/bin/env python3
"""IK success and time per call on random reachable targets, against PyBullet's IK.

The code is in ``pipeline.benchmarks.cli.ik``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.ik import main

if __name__ == "__main__":
    sys.exit(main())
