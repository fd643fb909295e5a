#!/usr/bin/env python3
"""Learning: segments against the true passage time, learning time, throughput.

The code is in ``pipeline.benchmarks.cli.learning``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.learning import main

if __name__ == "__main__":
    sys.exit(main())
