#!/usr/bin/env python3
"""Planning trials on a process pool into a resumable CSV.

The code is in ``pipeline.benchmarks.cli.planning``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.planning import main

if __name__ == "__main__":
    sys.exit(main())
