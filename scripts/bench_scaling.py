#!/usr/bin/env python3
"""How planning cost grows as the passage narrows (results/scaling/).

The code is in ``pipeline.benchmarks.cli.scaling``; ``--help`` lists the options."""
import sys

from pipeline.benchmarks.cli.scaling import main

if __name__ == "__main__":
    sys.exit(main())
