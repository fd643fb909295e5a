#!/usr/bin/env python3
"""The paper's Tables 1-2 and Section 5.3 on Dask (``lfd-benchmark``).

The code is in ``pipeline.benchmarks.cli.benchmark``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.benchmark import main

if __name__ == "__main__":
    sys.exit(main())
